"""Issue 27: time to quality, per pruning set-up, over seeds.

The tuner's own study loop (``Tuner``: TPE, the pruners, the in-run reports) over the
in-process KISS-ICP (``target.mode: inprocess``: no DDS, so set-ups x seeds fit in one sitting),
on one simulated VLP-16 urban sequence and its augmented copies (the paper's augmentation),
KITTI error over 10/20 m. Per seed, the unpruned study of ``--trials`` trials sets the target,
its best training value + 2 %; each set-up then runs up to ``--trials`` trials (same sampler
seed) and is timed and counted (scans replayed, every trial's ``scans``) until its first
complete trial reaches the target.

    python benchmarks/time_to_quality.py [--seeds 0 1 2] [--trials 64] [--scans 80]
        [--report-every 20] [--copies 3] [--jobs 2] [--space small|wide|curated]
        [--max-trials N] [--unpruned-from DIR ...]

``--max-trials``: a set-up may run more trials than the unpruned study (pruned trials are
cheap: more of them is what pruning buys), up to N, and stops once it has replayed as many
scans as the whole unpruned study (past that it cannot beat it). ``--unpruned-from``: per
seed, the work directory an earlier run printed, whose unpruned study is reused (the same
seeds and options: it is seeded, so a rerun gives the same trials).

``--space``: ``small`` (3 parameters, voxel from 0.5 m); ``wide`` (6: ``small`` with the
motion threshold, deskew and the max range), where TPE needs more trials to come near its
best and more trials are hopeless, at ``small``'s cost per trial; ``curated`` (the bundled
node's shipped space, voxels from 0.25 m: a trial takes up to 6x longer).
"""

import argparse
import logging
import multiprocessing
import tempfile
import time
from pathlib import Path

import numpy as np
import optuna

from lidartune_ros.config import parse_config
from lidartune_ros.data.augment import augmented_copies
from lidartune_ros.pipelines.kiss_icp import PIPELINE
from lidartune_ros.pipelines.target import InProcessTarget
from lidartune_ros.share import shipped_space
from lidartune_ros.simulate import simulate
from lidartune_ros.study_attrs import SCANS
from lidartune_ros.tuning.dataset import Data
from lidartune_ros.tuning.evaluator import Evaluator
from lidartune_ros.tuning.study import NoControl, Tuner

SMALL = {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 3.0, 'log': True},
         'adaptive_threshold.initial_threshold': {'type': 'float', 'low': 0.3, 'high': 8.0,
                                                  'log': True},
         'mapping.max_points_per_voxel': {'type': 'int', 'low': 5, 'high': 60}}
SPACES = {'small': SMALL,
          'wide': SMALL | {  # more dimensions at the small space's cost per trial
              'adaptive_threshold.min_motion_th': {'type': 'float', 'low': 0.01, 'high': 1.0,
                                                   'log': True},
              'data.deskew': {'type': 'bool'},
              'data.max_range': {'type': 'float', 'low': 20.0, 'high': 100.0, 'log': True}},
          'curated': shipped_space('kiss_icp_node')}
FIXED = {'data.max_range': 100.0, 'registration.max_num_threads': 1, 'data.deskew': False}
# (what the space searches is taken out of FIXED: run_study)
SETUPS = {  # name: (study.pruner, in-run reports)
    'median, in-run': ('median', True), 'wilcoxon (per run)': ('wilcoxon', False),
    'successive halving, in-run': ('successive_halving', True),
    'patience 1.5, in-run': ({'type': 'patience', 'factor': 1.5}, True),
    'median (per run)': ('median', False), 'hyperband, in-run': ('hyperband', True),
    'median, in-run, warm-up 30': ({'type': 'median', 'warmup_steps': 30}, True),
    'patience 1.5, in-run, warm-up 30': ({'type': 'patience', 'factor': 1.5,
                                          'warmup_steps': 30}, True),
    'successive halving, in-run, warm-up 30': ({'type': 'successive_halving',
                                                'warmup_steps': 30}, True),
    'hyperband, in-run, warm-up 30': ({'type': 'hyperband', 'warmup_steps': 30}, True),
    'patience 1.1 (per run)': ({'type': 'patience', 'factor': 1.1}, False),
    'patience 1.25 (per run)': ({'type': 'patience', 'factor': 1.25}, False)}
DEFAULT = list(SETUPS)[:4]  # the issue's: median, Wilcoxon, successive halving, patience


class StopAt(NoControl):
    """The study's control: it stops after the first complete trial at or below ``target``."""

    def __init__(self, target: float | None, budget: float = np.inf) -> None:
        self.target, self.budget, self.reached, self.scans = target, budget, False, 0

    def trial_finished(self, study, trial, best) -> None:
        self.reached |= self.target is not None and trial.state.name == 'COMPLETE' and \
            trial.value <= self.target
        self.scans += trial.user_attrs.get(SCANS, 0)

    def hold(self) -> bool:
        return self.reached or self.scans >= self.budget


def run_study(out: Path, data: Data, seed: int, pruner, every: int, n_trials: int,
              space: dict, target: float | None = None,
              budget: float = np.inf) -> tuple[optuna.Study, float]:
    """The study, and its wall time [s]; it stops at the first trial at or below ``target``
    or once it has replayed ``budget`` scans."""
    cfg = parse_config({
        'study': {'name': 'ttq', 'n_trials': n_trials, 'pruner': pruner,
                  'sampler': {'type': 'tpe', 'seed': seed, 'n_startup_trials': 8}},
        'target': {'mode': 'inprocess', 'pipeline': 'kiss'}, 'parameters': space,
        'fixed': {k: v for k, v in FIXED.items() if k not in space},
        'data': {'train': ['simulated']},
        'objective': {'metric': 'kitti', 'lengths': [10, 20], 'report_every': every}})
    node = InProcessTarget(PIPELINE)
    out.mkdir(parents=True)
    tuner = Tuner(cfg, Evaluator(cfg, node, node), data, out, f'sqlite:///{out / "s.db"}',
                  'ttq', control=StopAt(target, budget))
    start = time.monotonic()
    tuner.run(n_trials)
    return tuner.study, time.monotonic() - start


def until(study: optuna.Study, target: float) -> tuple[int, int] | None:
    """(scans replayed, trials run) up to the first complete trial at or below ``target``."""
    scans = 0
    for trial in sorted(study.trials, key=lambda t: t.number):
        scans += trial.user_attrs.get(SCANS, 0)
        if trial.state.name == 'COMPLETE' and trial.value <= target:
            return scans, trial.number + 1
    return None


def wall_until(study: optuna.Study, trials: int) -> float:
    """Seconds from the first trial's start to the end of trial ``trials - 1``."""
    done = sorted(study.trials, key=lambda t: t.number)[:trials]
    return (done[-1].datetime_complete - done[0].datetime_start).total_seconds()


def load(work: Path, name: str) -> optuna.Study:
    return optuna.load_study(study_name='ttq', storage=f'sqlite:///{work / name / "s.db"}')


def summarize(work: Path, setups: list[str]) -> dict[str, tuple]:
    """One seed's rows from the studies it left in ``work`` (plain/, 0/, 1/, ...): each
    set-up as far as it got."""
    plain = load(work, 'plain')
    done = [t for t in plain.trials if t.state.name == 'COMPLETE']
    target = min(t.value for t in done) * 1.02
    base_scans, base_trials = until(plain, target)
    total = sum(t.user_attrs.get(SCANS, 0) for t in plain.trials)
    rows = {'none': ((base_scans, base_trials), wall_until(plain, base_trials), base_scans,
                     total)}
    for i, name in enumerate(setups):
        if (work / str(i) / 's.db').is_file():
            study = load(work, str(i))
            reached = until(study, target)
            rows[name] = (reached, wall_until(study, reached[1]) if reached else np.inf,
                          base_scans, total)
    print(f'{work}: unpruned best {target / 1.02:.4f} % in {len(plain.trials)} trials, '
          f'{total} scans; target reached by trial {base_trials} after {base_scans} scans; '
          + ', '.join(f'{n}: {r[0][0] if r[0] else "not"}' for n, r in rows.items()))
    return rows


def one_seed(seed: int, args: argparse.Namespace) -> dict[str, tuple]:
    """Per set-up: ((scans, trials) to the target or None, wall [s], the unpruned study's
    scans to the target, its scans in all)."""
    logging.getLogger('lidartune').setLevel(logging.WARNING)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    seq = simulate('vlp16', 'urban', args.scans, seed=9, name='urban')
    cfg = parse_config({'data': {'train': ['x']},
                        'augmentation': {'copies': args.copies, 'seed': 0}})
    data = Data([seq, *augmented_copies(seq, cfg.augmentation)], [seq], [])
    tmp = Path(tempfile.mkdtemp())
    space = SPACES[args.space]
    if args.unpruned_from:
        earlier = args.unpruned_from[args.seeds.index(seed)]
        plain = load(earlier, 'plain')
        plain_s = wall_until(plain, len(plain.trials))
    else:
        plain, plain_s = run_study(tmp / 'plain', data, seed, 'none', 0, args.trials, space)
    target = plain.best_value * 1.02
    base_scans, base_trials = until(plain, target)
    total = sum(t.user_attrs.get(SCANS, 0) for t in plain.trials)
    lines = [f'seed {seed} ({tmp}): unpruned best {plain.best_value:.4f} % in '
             f'{len(plain.trials)} trials ({plain_s:.0f} s, {total} scans); target '
             f'{target:.4f} %, reached by trial {base_trials} after {base_scans} scans']
    rows = {'none': ((base_scans, base_trials), wall_until(plain, base_trials), base_scans,
                     total)}
    for i, name in enumerate(args.setups):
        pruner, in_run = SETUPS[name]
        study, wall = run_study(tmp / str(i), data, seed, pruner,
                                args.report_every if in_run else 0,
                                args.max_trials or args.trials, space, target,
                                total if args.max_trials else np.inf)
        reached = until(study, target)
        n_pruned = sum(t.state.name == 'PRUNED' for t in study.trials)
        rows[name] = (reached, wall, base_scans, total)
        lines.append(f'  {name:28s} ' + (
            f'{reached[0]:6d} scans ({reached[0] / base_scans:4.0%} of unpruned to the '
            f'target, {reached[0] / total:4.0%} of its study), trial {reached[1]}, '
            if reached else 'never reached, ') + f'{wall:.0f} s, {n_pruned} pruned')
    print('\n'.join(lines), flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    parser.add_argument('--trials', type=int, default=64)
    parser.add_argument('--scans', type=int, default=80)
    parser.add_argument('--report-every', type=int, default=20)
    parser.add_argument('--copies', type=int, default=3, help='augmented copies of the run')
    parser.add_argument('--setups', nargs='+', default=DEFAULT, choices=list(SETUPS))
    parser.add_argument('--jobs', type=int, default=1, help='seeds run side by side')
    parser.add_argument('--space', choices=sorted(SPACES), default='small')
    parser.add_argument('--max-trials', type=int,
                        help='a set-up\'s trials at most, within the unpruned study\'s scans')
    parser.add_argument('--unpruned-from', type=Path, nargs='+',
                        help='per seed, an earlier run\'s work directory: its unpruned study')
    parser.add_argument('--summarize', type=Path, nargs='+',
                        help='only the table, from the studies of earlier runs (one per seed)')
    args = parser.parse_args()
    if args.unpruned_from and len(args.unpruned_from) != len(args.seeds):
        parser.error('--unpruned-from takes one directory per seed')
    if args.summarize:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        per_seed = [summarize(work, args.setups) for work in args.summarize]
    else:
        with multiprocessing.Pool(args.jobs) as pool:
            per_seed = pool.starmap(one_seed, [(seed, args) for seed in args.seeds])
    print(f'\nmedian over {len(per_seed)} seeds (not reached: inf)')
    print('| set-up | seeds | scans to the target ÷ unpruned to it | ÷ the unpruned study\'s | '
          'wall to the target [s] |')
    print('|---|---:|---:|---:|---:|')
    for name in per_seed[0]:
        results = [rows[name] for rows in per_seed if name in rows]
        to_target = [r[0][0] / r[2] if r[0] else np.inf for r in results]
        of_total = [r[0][0] / r[3] if r[0] else np.inf for r in results]
        walls = [r[1] if r[0] else np.inf for r in results]
        print(f'| {name} | {len(results)} | {np.median(to_target):.0%} | '
              f'{np.median(of_total):.0%} | {np.median(walls):.0f} |')


if __name__ == '__main__':
    main()
