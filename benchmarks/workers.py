"""Issue 8: storage overhead per trial with 8 workers, and 2 workers vs 1 on real odometry.

    python benchmarks/workers.py [--skip-odometry]

A. A trivial objective, 8 worker processes sharing one study through ``run_shared`` (the
   tuner's own loop: stale check, lock, count, ask, heartbeat, tell) with the random sampler,
   so that only the storage is measured (TPE's own cost is the sampler's, printed apart):
   wall time x workers / trials = what the storage costs each worker per trial, and wall
   time / trials = the study's throughput limit. SQLite (file lock), JournalFileBackend,
   PostgreSQL.
B. ``lidartune tune`` on a small simulated bag with 1 and 2 workers (each node on one ICP
   thread): trials per hour from the trials' own start/end times, over the whole run and
   per worker from its first trial on (what an overnight run sees).
"""

import argparse
import multiprocessing
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import optuna
import yaml

from lidartune_ros.config import SamplerConfig, StudyConfig
from lidartune_ros.storage import make_storage, open_study
from lidartune_ros.workers import TrialGate, heartbeat, run_shared

POSTGRES = 'postgresql+psycopg2://postgres@127.0.0.1:5432/test'


def _study_config(name: str, sampler: str) -> StudyConfig:
    return StudyConfig(name=name, sampler=SamplerConfig(type=sampler))


def _worker(url: str, name: str, n_trials: int, sampler: str, ready) -> None:
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = open_study(url, name, _study_config(name, sampler))
    ready.wait()  # imports and connections are not the storage's cost per trial

    def run_trial(trial: optuna.Trial) -> None:
        with heartbeat(study._storage, trial):  # noqa: SLF001
            study.tell(trial, trial.suggest_float('x', -1, 1) ** 2)

    run_shared(study, TrialGate(url, name), n_trials, run_trial)


def storage_overhead(url: str, workers: int = 8, n_trials: int = 320,
                     sampler: str = 'random') -> float:
    """Wall time of the study [s] for ``n_trials`` trivial trials."""
    name = f'bench_{uuid.uuid4().hex[:8]}'
    open_study(url, name, _study_config(name, sampler))
    ctx = multiprocessing.get_context('spawn')
    ready = ctx.Barrier(workers + 1)
    procs = [ctx.Process(target=_worker, args=(url, name, n_trials, sampler, ready))
             for _ in range(workers)]
    for p in procs:
        p.start()
    ready.wait()
    start = time.perf_counter()
    for p in procs:
        p.join()
    wall = time.perf_counter() - start
    study = optuna.load_study(study_name=name, storage=make_storage(url))
    assert len(study.trials) == n_trials, len(study.trials)
    return wall


def trials_per_hour(workers: int, bag: Path, tmp: Path, n_trials: int = 16) -> tuple[float, float]:
    """Trials/hour from the first start to the last end, and summed over the workers from each
    one's first trial start to its last trial end (steady state, without start-up)."""
    cfg = {'study': {'name': f'speed{workers}', 'n_trials': n_trials, 'workers': workers,
                     'sampler': {'type': 'random', 'seed': 0}},
           'target': {'node': '/kiss_icp_node',
                      'command': ['lidartune', 'kiss-icp-node', '--ros-args', '-r',
                                  'pointcloud_topic:=/points', '-p',
                                  'registration.max_num_threads:=1']},
           'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.8, 'high': 1.5}},
           'data': {'train': [str(bag)]}, 'objective': {'metric': 'rpe'}}
    config = tmp / f'speed{workers}.yaml'
    config.write_text(yaml.safe_dump(cfg))
    out = tmp / f'out{workers}'
    exe = str(Path(sys.executable).parent / 'lidartune')
    subprocess.run([exe, 'tune', str(config), '--out', str(out)], check=True,
                   capture_output=True)
    study = optuna.load_study(study_name=f'speed{workers}',
                              storage=f'sqlite:///{out / "study.db"}')
    window = (max(t.datetime_complete for t in study.trials)
              - min(t.datetime_start for t in study.trials)).total_seconds()
    steady = 0.0
    for worker in {t.user_attrs['worker'] for t in study.trials}:
        own = [t for t in study.trials if t.user_attrs['worker'] == worker]
        span = (max(t.datetime_complete for t in own)
                - min(t.datetime_start for t in own)).total_seconds()
        steady += len(own) / span * 3600
    return len(study.trials) / window * 3600, steady


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--skip-odometry', action='store_true')
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp())
    urls = {'sqlite (file lock)': f'sqlite:///{tmp / "bench.db"}',
            'journal file': f'journal:///{tmp / "bench.log"}', 'postgresql': POSTGRES}
    n_trials, workers = 320, 8
    for label, url in urls.items():
        try:
            wall = storage_overhead(url, workers, n_trials)
        except Exception as err:  # noqa: BLE001 - e.g. no PostgreSQL server here
            print(f'A. {label}: not measured ({type(err).__name__}: {err})')
            continue
        print(f'A. {label}, {workers} workers, {n_trials} trials: per trial and worker '
              f'{1e3 * wall * workers / n_trials:.1f} ms'
              + ('  (goal <= 50 ms)' if label == 'postgresql' else '')
              + f', study throughput {1e3 * wall / n_trials:.1f} ms per trial')
    wall = storage_overhead(urls['postgresql'], workers, n_trials, sampler='tpe')
    print(f'A. for comparison, the same on PostgreSQL with TPE (constant liar) sampling: '
          f'{1e3 * wall * workers / n_trials:.1f} ms per trial and worker')
    if args.skip_odometry:
        return
    from lidartune_ros.bag import write_sequence
    from lidartune_ros.rosenv import apply_ros_environment
    from lidartune_ros.simulate import simulate
    apply_ros_environment(61)
    bag = write_sequence(tmp / 'bag', simulate('vlp16', 'urban', 40, seed=4))
    (one, one_steady), (two, two_steady) = (trials_per_hour(n, bag, tmp) for n in (1, 2))
    print(f'B. trials/hour, first start to last end: 1 worker {one:.0f}, 2 workers {two:.0f} '
          f'-> {two / one:.2f}x; steady state (each worker from its first trial): '
          f'{one_steady:.0f} vs {two_steady:.0f} -> {two_steady / one_steady:.2f}x '
          f'(goal >= 1.8x on 2 cores)')


if __name__ == '__main__':
    main()
