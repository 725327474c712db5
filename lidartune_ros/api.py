"""The study from Python, beside the ``lidartune tune`` command::

    import lidartune_ros
    result = lidartune_ros.tune(lidartune_ros.load_config('config/demo.yaml'), out='out')
    print(result.best_params, result.improvement('test'))
"""

import logging
import shutil
import signal
import threading
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager, nullcontext
from pathlib import Path

from lidartune_ros.config.parser import load_config
from lidartune_ros.config.schema import TunerConfig
from lidartune_ros.errors import ConfigError, StudyError
from lidartune_ros.outdir import LOCK, locked, output_dir
from lidartune_ros.pipelines import pipeline_for
from lidartune_ros.pipelines.target import InProcessTarget
from lidartune_ros.ports import PlayerPort, TargetPort
from lidartune_ros.storage_url import mask_url, sqlite_url, storage_file
from lidartune_ros.tuning.dataset import load_data
from lidartune_ros.tuning.evaluator import Evaluator
from lidartune_ros.tuning.result import StudyResult
from lidartune_ros.tuning.storage import check_storage
from lidartune_ros.tuning.study import Control, Tuner

LOG = logging.getLogger('lidartune')
RESUME = ('check', 'new', 'force')


def tune(run: TunerConfig, target: TargetPort | None = None, player: PlayerPort | None = None,
         control: Control | None = None, *, out: Path | str = 'out', resume: str = 'check',
         pool_worker: bool = False) -> StudyResult:
    """Tune ``run`` (a loaded config, overrides applied) and write the outputs into ``out``.

    ``target`` and ``player`` default to the config's: the in-process pipeline
    (``target.mode: inprocess``), or its ROS node and a player on the network it names.
    ``control`` watches and steers the study (the tuner node's services). ``resume``:
    ``check`` (resume a study of the same definition, refuse another), ``new`` (a study of
    a new name) or ``force``. A ``pool_worker`` runs trials of a study that another process
    owns and writes no outputs. Ctrl-C FAILs the running trial and returns what the trials
    so far found (``interrupted``); ``study.timeout_min`` returns early the same way."""
    if resume not in RESUME:
        raise ConfigError(f'resume: must be one of {", ".join(RESUME)}, got {resume!r}')
    out = Path(out).resolve()
    created = not out.exists()
    output_dir(out)
    storage = run.study.storage or sqlite_url(out / 'study.db')
    try:
        return _tune(run, target, player, control, out, storage, resume, pool_worker)
    except BaseException:
        if created:  # refused before it wrote anything: no folder left behind
            _remove_if_unused(out)
        raise


def _tune(run: TunerConfig, target: TargetPort | None, player: PlayerPort | None,
          control: Control | None, out: Path, storage: str, resume: str,
          pool_worker: bool) -> StudyResult:
    with ExitStack() as stack:
        if not pool_worker:  # a pool's workers share the --out of the tune that started them
            stack.enter_context(locked(out))
        if storage_file(storage) is None:  # a database server: reachable before a node starts
            check_storage(storage)
        ports = _ports(run, out) if target is None or player is None else \
            nullcontext((target, player))
        data = load_data(run, out / 'cache')
        LOG.info('study %s on %s: %d training runs (%d with augmentation), %d test sequences',
                 run.study.name, mask_url(storage), len(data.train),
                 len(data.train) - len(data.train_raw), len(data.test))
        target, player = stack.enter_context(ports)
        evaluator = Evaluator(run, target, player)
        evaluator.begin()
        tuner = Tuner(run, evaluator, data, out, storage, run.study.name, control=control,
                      resume=resume, writes_outputs=not pool_worker)
        return _run(tuner, pool_worker)


def _run(tuner: Tuner, pool_worker: bool) -> StudyResult:
    """The trials, then the outputs: evaluated when the study is complete. Ctrl-C or
    SIGTERM in any phase: the outputs of the trials so far, from their own scores."""
    finished = interrupted = False
    try:
        with sigterm_as_interrupt():
            tuner.control.started(tuner)
            try:
                tuner.run(tuner.cfg.study.n_trials, tuner.cfg.study.timeout_min)
                finished = True
            finally:
                tuner.control.stopped(finished)
            if pool_worker:
                return StudyResult(tuner.study_name, tuner.out, complete=tuner.complete())
            if tuner.complete():
                return tuner.finish()
    except KeyboardInterrupt:
        interrupted = True
        LOG.warning('interrupted%s: the outputs from the trials so far (Ctrl-C again to skip '
                    'them)', ' in the final evaluation' if finished else
                    ': the running trial is marked FAIL')
        if pool_worker:
            return StudyResult(tuner.study_name, tuner.out, interrupted=True)
    with sigterm_deferred() as terminated:  # timed out or interrupted: no replay
        try:
            result = tuner.finish(evaluate=False)
        except StudyError:  # no trial completed: trials.csv is written, nothing else to say
            result = StudyResult(tuner.study_name, tuner.out)
    return StudyResult(**{**vars(result), 'interrupted': interrupted or bool(terminated)})


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt as Ctrl-C does: both stop the study cleanly."""
    def handler(_sig, _frame):
        raise KeyboardInterrupt
    with _on_sigterm(handler):
        yield


@contextmanager
def sigterm_deferred() -> Iterator[list[int]]:
    """A SIGTERM in the block (writing the outputs) is kept in the list it yields, not
    acted on: the outputs are written whole; Ctrl-C still skips them."""
    received: list[int] = []
    with _on_sigterm(lambda sig, _frame: received.append(sig)):
        yield received


@contextmanager
def _on_sigterm(handler) -> Iterator[None]:
    """``handler`` for SIGTERM in the block; only the main thread can set one (a study run
    from another thread keeps the process's)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _remove_if_unused(out: Path) -> None:
    """``out`` removed when it holds nothing but the lock, decoded scans (``cache/``, made
    again when needed) and empty folders: a log the error names stays, and so does ``out``."""
    shutil.rmtree(out / 'cache', ignore_errors=True)
    for path in sorted(out.rglob('*'), reverse=True):
        if path.is_dir() and not any(path.iterdir()):
            path.rmdir()
    if [p.name for p in out.iterdir()] in ([], [LOCK]):
        (out / LOCK).unlink(missing_ok=True)
        out.rmdir()


def _ports(run: TunerConfig, out: Path):
    """The config's target and player: in this process (the pipeline imported now), or a ROS
    node when entered (rclpy imported only then)."""
    if run.target.mode == 'inprocess':
        try:
            target = InProcessTarget(pipeline_for(run.target.pipeline, run.base_dir))
        except ConfigError as err:
            raise ConfigError(f'target.pipeline: {err}') from None
        return nullcontext((target, target))
    from lidartune_ros.ros.session import ros_ports  # noqa: PLC0415 - ROS only for a node
    return ros_ports(run, out)


__all__ = ['StudyResult', 'load_config', 'tune']
