"""Issue 8: storage overhead per trial with 8 workers, and 2 workers vs 1 on real odometry.

    python benchmarks/workers.py [--skip-odometry] [--skip-storage] [--trials 16]

A. 8 worker processes sharing one study through ``run_shared`` (the tuner's own loop: stale
   check, lock, count, ask, heartbeat, tell) with the random sampler, so that only the storage
   is measured (TPE's own cost is the sampler's, printed apart). The storage time per trial is
   what each worker spends between the end of one trial's work and the start of the next,
   with trials of 1 s (workers waiting on their nodes, as real ones do; far below the
   storage's throughput limit). With instant trials the eight processes only hammer the
   storage: wall time / trials is the study's throughput limit. SQLite (file lock),
   JournalFileBackend, PostgreSQL.
B. ``lidartune tune`` on the README demo's training sequence with 1 and 2 workers (each node on
   one ICP thread), the same parameter sets enqueued for both: trials per hour from the
   trials' own start/end times, over the whole run and per worker from its first trial on
   (what an overnight run sees); beside it, what two bare KissICP processes get from the
   two cores.
"""

import argparse
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import optuna
import yaml

from lidartune_ros.config import SamplerConfig, StudyConfig
from lidartune_ros.study_attrs import WORKER
from lidartune_ros.tuning.storage import make_storage, open_study
from lidartune_ros.tuning.workers import TrialGate, heartbeat, run_shared

POSTGRES = 'postgresql+psycopg2://postgres@127.0.0.1:5432/test'


def _study_config(name: str, sampler: str) -> StudyConfig:
    return StudyConfig(name=name, sampler=SamplerConfig(type=sampler))


def _worker(url: str, name: str, n_trials: int, sampler: str, work_s: float, ready,
            gaps) -> None:
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = open_study(url, name, _study_config(name, sampler))
    ready.wait()  # imports and connections are not the storage's cost per trial
    spans: list[tuple[float, float]] = []

    def run_trial(trial: optuna.Trial) -> None:
        with heartbeat(study._storage, trial):  # noqa: SLF001
            start = time.perf_counter()
            time.sleep(work_s)  # the trial's work: waiting on its node
            spans.append((start, time.perf_counter()))
            study.tell(trial, trial.suggest_float('x', -1, 1) ** 2)

    run_shared(study, TrialGate(url, name), n_trials, run_trial)
    # from the end of one trial's work to the start of the next: tell, stale check, lock,
    # count, ask, heartbeat, all of it the storage's (the last trial has no next one)
    gaps.put([nxt[0] - end for (_, end), nxt in zip(spans, spans[1:])])


def storage_overhead(url: str, workers: int = 8, n_trials: int = 320, sampler: str = 'random',
                     work_s: float = 0.0) -> tuple[float, list[float]]:
    """Wall time of the study [s] for ``n_trials`` trials of ``work_s`` each, and every
    worker's storage time between two of its trials [s]."""
    name = f'bench_{uuid.uuid4().hex[:8]}'
    open_study(url, name, _study_config(name, sampler))
    ctx = multiprocessing.get_context('spawn')
    ready, gaps = ctx.Barrier(workers + 1), ctx.Queue()
    procs = [ctx.Process(target=_worker,
                         args=(url, name, n_trials, sampler, work_s, ready, gaps))
             for _ in range(workers)]
    for p in procs:
        p.start()
    ready.wait()
    start = time.perf_counter()
    between = [gap for _ in procs for gap in gaps.get()]
    for p in procs:
        p.join()
    wall = time.perf_counter() - start
    study = optuna.load_study(study_name=name, storage=make_storage(url))
    assert len(study.trials) == n_trials, len(study.trials)
    return wall, between


def trials_per_hour(workers: int, bag: Path, tmp: Path, n_trials: int = 16) -> tuple[float, float]:
    """Trials/hour from the first start to the last end, and summed over the workers from each
    one's first trial start to its last trial end (steady state, without start-up).

    Both runs evaluate the same ``n_trials`` parameter sets, enqueued before the tuner starts,
    so that they do the same work whatever the workers' samplers would draw.
    """
    name = f'speed{workers}'
    cfg = {'study': {'name': name, 'n_trials': n_trials, 'workers': workers,
                     'sampler': {'type': 'random', 'seed': 0}},
           'target': {'node': '/kiss_icp_node',
                      'command': ['lidartune', 'kiss-icp-node', '--ros-args', '-r',
                                  'pointcloud_topic:=/points', '-p',
                                  'registration.max_num_threads:=1']},
           'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.8, 'high': 1.5}},
           'data': {'train': [str(bag)]}, 'objective': {'metric': 'rpe'}}
    config = tmp / f'{name}.yaml'
    config.write_text(yaml.safe_dump(cfg))
    out = tmp / f'out{workers}'
    out.mkdir()
    url = f'sqlite:///{out / "study.db"}'
    study = open_study(url, name, _study_config(name, 'random'))
    for k in range(n_trials):  # the same voxel sizes in the same order for every run
        study.enqueue_trial({'mapping.voxel_size': 0.8 + 0.7 * k / n_trials})
    exe = str(Path(sys.executable).parent / 'lidartune')
    subprocess.run([exe, 'tune', str(config), '--out', str(out)], check=True,
                   capture_output=True)
    trials = optuna.load_study(study_name=name, storage=url).trials
    window = (max(t.datetime_complete for t in trials)
              - min(t.datetime_start for t in trials)).total_seconds()
    steady = 0.0
    for worker in {t.user_attrs[WORKER] for t in trials}:
        own = [t for t in trials if t.user_attrs[WORKER] == worker]
        span = (max(t.datetime_complete for t in own)
                - min(t.datetime_start for t in own)).total_seconds()
        steady += len(own) / span * 3600
    return len(trials) / window * 3600, steady


def _icp_loop(seq, ready, done) -> None:
    from testbed import run
    ready.wait()
    run(seq, {'mapping.voxel_size': 1.0, 'registration.max_num_threads': 1})
    done.put(time.perf_counter())


def machine_ceiling(seq, repeats: int = 3) -> float:
    """How much faster two in-process KissICP loops finish the same frames than one, each
    alone on a core (no ROS, no storage): what the machine itself allows two workers."""
    ctx = multiprocessing.get_context('spawn')

    def wall(n: int) -> float:
        ready, done = ctx.Barrier(n + 1), ctx.Queue()
        procs = [ctx.Process(target=_icp_loop, args=(seq, ready, done)) for _ in range(n)]
        for p in procs:
            p.start()
        ready.wait()
        start = time.perf_counter()
        end = max(done.get() for _ in procs)
        for p in procs:
            p.join()
        return end - start

    return statistics.median(2 * wall(1) / wall(2) for _ in range(repeats))


def storage_figures(tmp: Path) -> None:
    """Part A: every storage's time per trial with 8 workers, and its throughput limit."""
    urls = {'sqlite (file lock)': f'sqlite:///{tmp / "bench.db"}',
            'journal file': f'journal:///{tmp / "bench.log"}', 'postgresql': POSTGRES}
    n_trials, workers = 320, 8
    for label, url in urls.items():
        try:
            wall, _ = storage_overhead(url, workers, n_trials)
            _, gaps = storage_overhead(url, workers, n_trials // 2, work_s=1.0)
        except Exception as err:  # noqa: BLE001 - e.g. no PostgreSQL server here
            print(f'A. {label}: not measured ({type(err).__name__}: {err})')
            continue
        print(f'A. {label}, {workers} workers: storage time per trial, in each worker between '
              f'two trials of 1 s: median {1e3 * statistics.median(gaps):.1f} ms, '
              f'mean {1e3 * statistics.mean(gaps):.1f} ms'
              + ('  (goal <= 50 ms)' if label == 'postgresql' else ''))
        print(f'   instant trials, {n_trials}: study throughput {1e3 * wall / n_trials:.1f} ms '
              f'per trial; wall x workers / trials {1e3 * wall * workers / n_trials:.1f} ms '
              f'(8 busy processes and the server on {os.cpu_count()} cores)')
    _, gaps = storage_overhead(urls['postgresql'], 1, n_trials // 4)
    print(f'A. for comparison, one PostgreSQL worker alone: median '
          f'{1e3 * statistics.median(gaps):.1f} ms between two instant trials')
    _, gaps = storage_overhead(urls['postgresql'], workers, n_trials // 2, 'tpe', work_s=1.0)
    print(f'A. for comparison, PostgreSQL with TPE (constant liar) sampling: median '
          f'{1e3 * statistics.median(gaps):.1f} ms between two trials of 1 s')


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--skip-odometry', action='store_true')
    parser.add_argument('--skip-storage', action='store_true')
    parser.add_argument('--trials', type=int, default=16, help='trials of each run of B')
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp())
    if not args.skip_storage:
        storage_figures(tmp)
    if args.skip_odometry:
        return
    from lidartune_ros.data.bag_writer import write_sequence
    from lidartune_ros.ros.environment import apply_ros_environment
    from lidartune_ros.simulate import simulate
    apply_ros_environment(61)
    # the README demo's training sequence
    seq = simulate('vlp16', 'urban', 80, seed=11)
    bag = write_sequence(tmp / 'bag', seq)
    (one, one_steady), (two, two_steady) = (trials_per_hour(n, bag, tmp, args.trials)
                                              for n in (1, 2))
    print(f'B. trials/hour, first start to last end: 1 worker {one:.0f}, 2 workers {two:.0f} '
          f'-> {two / one:.2f}x; steady state (each worker from its first trial): '
          f'{one_steady:.0f} vs {two_steady:.0f} -> {two_steady / one_steady:.2f}x '
          f'(goal >= 1.8x on 2 cores)')
    print(f'   the machine\'s own ceiling, two in-process KissICP loops vs one on the same '
          f'frames: {machine_ceiling(seq):.2f}x')


if __name__ == '__main__':
    main()
