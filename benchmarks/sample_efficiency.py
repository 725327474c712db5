"""P2 (issue 11): trials a sampler needs to reach random search's best-of-192, 5 seeds.

The objective is the tuner's (KITTI RTE on a simulated VLP-16 urban sequence), evaluated
in-process with KissICP so 1,900 trials fit in minutes. The reference is random search over
the README demo's space; the samplers are the tuner's own (``make_sampler``: TPE with the
constant liar, GP (needs PyTorch), random with another seed) over the demo space, and the
first of them over the other spaces (``--spaces``): ``curated``
(``config/spaces/kiss_icp_node.yaml``, what ``--auto`` takes for our node), ``narrowed`` and
``full`` (what ``--auto`` infers from the node's declared ranges for a foreign node, without
and with ``--full-range``). A trial with a scan slower than the replay's
``scan_timeout_s`` (5 s) FAILs, as it would in the tuner (``full``: voxels from 0.01 m).

    python benchmarks/sample_efficiency.py [--seeds 0 1 2 3 4] [--budget 192]
        [--samplers tpe gp random] [--spaces demo curated narrowed full]
"""

import argparse
import time

import numpy as np
import optuna
from testbed import run

from lidartune_ros.config import ParamSpec, ReplayConfig, SamplerConfig
from lidartune_ros.metrics import kitti_rte
from lidartune_ros.pipelines.kiss_icp import PIPELINE
from lidartune_ros.pipelines.target import InProcessTarget
from lidartune_ros.share import shipped_space
from lidartune_ros.simulate import simulate
from lidartune_ros.tuning.search import make_sampler
from lidartune_ros.tuning.space import infer_space, suggest

SPACE = {'mapping.voxel_size': ParamSpec('float', 0.2, 2.0),
         'adaptive_threshold.initial_threshold': ParamSpec('float', 0.5, 4.0, log=True),
         'mapping.max_points_per_voxel': ParamSpec('int', 5, 40),
         'data.deskew': ParamSpec('bool')}
LENGTHS = [5, 10, 15, 20]
SCAN_TIMEOUT_S = ReplayConfig().scan_timeout_s  # a slower scan FAILs the trial, as in the tuner


def spaces() -> dict[str, dict[str, ParamSpec]]:
    declared = InProcessTarget(PIPELINE).describe()
    return {'demo': SPACE,
            'curated': {k: ParamSpec(**v) for k, v in shipped_space('kiss_icp_node').items()},
            'narrowed': infer_space(declared)[0],
            'full': infer_space(declared, full_range=True)[0]}


def make_objective(seq, space: dict[str, ParamSpec]):
    def objective(trial: optuna.Trial) -> float:
        values = {'data.max_range': 100.0, **suggest(trial, space),
                  'registration.max_num_threads': 1}
        if values.get('data.min_range', 0.0) >= values['data.max_range']:
            return float('nan')  # the node refuses it: a FAIL
        try:
            return kitti_rte([(seq.gt, run(seq, values, SCAN_TIMEOUT_S))], LENGTHS).value
        except TimeoutError:  # the replay would FAIL the trial
            return float('nan')
    return objective


def study(sampler: str, seed: int, objective, n_trials: int,
          target: float | None = None) -> optuna.Study:
    """``sampler`` with ``seed`` (random: another seed than the reference's)."""
    seed += 100 if sampler == 'random' and target is not None else 0
    result = optuna.create_study(sampler=make_sampler(SamplerConfig(type=sampler, seed=seed)))

    def stop_at_target(s: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        if target is not None and trial.value is not None and trial.value <= target:
            s.stop()  # (a FAILed trial has no value)
    result.optimize(objective, n_trials=n_trials, callbacks=[stop_at_target])
    return result


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2, 3, 4])
    parser.add_argument('--budget', type=int, default=192)
    parser.add_argument('--frames', type=int, default=30)
    parser.add_argument('--samplers', nargs='+', default=['tpe'], choices=['tpe', 'gp', 'random'])
    parser.add_argument('--spaces', nargs='+', default=['demo'],
                        choices=['demo', 'curated', 'narrowed', 'full'])
    args = parser.parse_args()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    seq = simulate('vlp16', 'urban', args.frames, seed=11)
    searched = spaces()
    # each sampler over the demo space; the first over the other spaces too
    runs = [(sampler, 'demo') for sampler in args.samplers if 'demo' in args.spaces] + \
        [(args.samplers[0], space) for space in args.spaces if space != 'demo']
    needed: dict[tuple[str, str], list[float]] = {run: [] for run in runs}
    for seed in args.seeds:
        random = study('random', seed, make_objective(seq, SPACE), args.budget)
        print(f'seed {seed}: random best-of-{args.budget} (demo space) '
              f'{random.best_value:.4f} %', flush=True)
        for sampler, space in runs:
            start = time.monotonic()
            found = study(sampler, seed, make_objective(seq, searched[space]), args.budget,
                          target=random.best_value)
            done = [t for t in found.trials if t.value is not None]
            reached = bool(done) and min(t.value for t in done) <= random.best_value
            needed[sampler, space].append(len(found.trials) if reached else np.inf)
            print(f'  {sampler:6s} over {space:8s}: ' + (
                f'reached it after {len(found.trials)} trials' if reached else
                f'did not in {args.budget} (best {min(t.value for t in done):.4f} %)')
                + f' ({time.monotonic() - start:.0f} s)', flush=True)
    print(f'\nP2: median trials to reach random search\'s best-of-{args.budget}, seeds '
          f'{args.seeds} (inf: not within {args.budget}; goal <= 64, issue 27: <= 32)')
    for (sampler, space), counts in needed.items():
        print(f'| {sampler} | {space} | {np.median(counts):g} | '
              f'{", ".join(f"{c:g}" for c in counts)} |')


if __name__ == '__main__':
    main()
