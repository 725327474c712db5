"""``tuner``: the tuning run as a ROS 2 node (``/lidartune_tuner``), at the ROS edge."""

import logging
import signal
import tempfile
from dataclasses import replace
from pathlib import Path

import optuna
import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from lidartune_ros import report
from lidartune_ros.config import TunerConfig, load_config
from lidartune_ros.errors import ConfigError
from lidartune_ros.objective import Evaluator
from lidartune_ros.replay import LockstepPlayer
from lidartune_ros.rosenv import apply_ros_environment, ros_environment
from lidartune_ros.storage import mask_url
from lidartune_ros.study import Tuner, load_data
from lidartune_ros.target import Target
from lidartune_ros.workers import spawn_workers

LOG = logging.getLogger('lidartune')
SETTINGS = {'config': '', 'n_trials': 0, 'storage': '', 'study': '', 'out': 'out', 'workers': 0,
            'pool_worker': False}


class TunerNode(Node):
    """Holds the tuner's settings as ROS parameters (``ros2 param get /lidartune_tuner ...``)."""

    def __init__(self, overrides: dict) -> None:
        super().__init__('lidartune_tuner')
        for name, default in SETTINGS.items():
            value = overrides.get(name) or default
            self.declare_parameter(name, value, ParameterDescriptor(read_only=True))

    def setting(self, name: str):
        return self.get_parameter(name).value


def effective_config(cfg: TunerConfig, node: TunerNode) -> TunerConfig:
    study = cfg.study
    if node.setting('n_trials'):
        study = replace(study, n_trials=node.setting('n_trials'))
    if node.setting('study'):
        study = replace(study, name=node.setting('study'))
    if node.setting('storage'):
        study = replace(study, storage=node.setting('storage'))
    if node.setting('workers'):
        study = replace(study, workers=node.setting('workers'))
    if study.workers > 1 and not cfg.target.command:
        raise ConfigError('study.workers: each worker starts its own node: set target.command')
    return replace(cfg, study=study)


def worker_argv(node: TunerNode, cfg: TunerConfig, storage: str, out: Path) -> list[str]:
    """``lidartune tune`` arguments that make a pool worker run this same study."""
    return [str(Path(node.setting('config')).resolve()), '--out', str(out),
            '--n-trials', str(cfg.study.n_trials), '--storage', storage,
            '--study', cfg.study.name]


def _check_out(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=out).close()
    except OSError as err:
        raise ConfigError(f'--out {out}: not writable: {err.strerror}') from None


def tune(args: list[str] | None = None, overrides: dict | None = None) -> int:
    """Run a study; ``overrides`` come from ``lidartune tune``, ``args`` may hold --ros-args."""
    apply_ros_environment()
    optuna.logging.set_verbosity(optuna.logging.ERROR)  # our own lines say what failed
    rclpy.init(args=args)
    node = TunerNode(overrides or {})
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    target = None
    try:
        if not node.setting('config'):
            raise ConfigError('no config given: lidartune tune FILE, or -p config:=FILE')
        cfg = effective_config(load_config(node.setting('config')), node)
        out = Path(node.setting('out')).resolve()
        _check_out(out)
        storage = cfg.study.storage or f'sqlite:///{out / "study.db"}'
        data = load_data(cfg)
        LOG.info('study %s on %s: %d training runs (%d with augmentation), %d test sequences',
                 cfg.study.name, mask_url(storage), len(data.train),
                 len(data.train) - len(data.train_raw), len(data.test))
        target = Target(node, cfg.target, ros_environment(), out)
        if cfg.target.mode == 'respawn':
            target.start()
        else:
            target.ensure_live()
        player = LockstepPlayer(node, cfg.target.input_topic, cfg.target.odom_topic,
                                cfg.replay.scan_timeout_s)
        tuner = Tuner(cfg, Evaluator(cfg, target, player), data, out, storage, cfg.study.name)
        pool = [] if node.setting('pool_worker') else spawn_workers(
            cfg.study.workers, worker_argv(node, cfg, storage, out), out)
        interrupted = False
        try:
            tuner.run(cfg.study.n_trials)
        except KeyboardInterrupt:
            interrupted = True
            LOG.warning('interrupted: the running trial is marked FAIL; writing outputs')
        finally:
            for proc in pool:  # the workers stop by themselves once n_trials is reached
                if interrupted:
                    proc.send_signal(signal.SIGINT)
                proc.wait()
        if node.setting('pool_worker'):
            return 130 if interrupted else 0
        if interrupted:
            report.write_trials_csv(out / 'trials.csv', tuner.study)
            return 130
        table = tuner.finish()
        if table:
            print(table)
        LOG.info('outputs in %s', out)
        return 0
    finally:
        if target is not None:
            target.stop()
        node.destroy_node()
        rclpy.try_shutdown()
