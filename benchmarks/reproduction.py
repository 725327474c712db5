"""Issue 11: the paper's Table I/II on simulated sequences along the real KITTI trajectories.

Sequences: a VLP-16 driven along KITTI 00-10 (``../shared/data/kitti_trajectories``), frames
``--start`` .. + ``--frames``, all through the urban scene (``--scene-01 highway`` puts 01 on
the highway, where a VLP-16 KISS-ICP loses track; use its own ``--out``). Train 00-05,
test 06-10. Configurations: baseline (the node's defaults, trial 0 of every study), tuned,
tuned with the paper's augmentation (4 copies); one study per configuration and seed, each run
by the real tuner (``lidartune tune``) against the bundled node.

    python benchmarks/reproduction.py [--out repro_out] [--seeds 0 1 2] [--trials 32]

At the paper's scale (issue 23): ``--start 0 --frames 1200 --lengths 100 200 300 400 500 600
700 800 --trials 64 --copies 0 4 --pruner median`` (sequences shorter than 1,200 poses are
taken whole).

Finished runs are kept in OUT and skipped when the script runs again. ``--reselect gmean``
also shows, per study, the trial another aggregate would have chosen from the same trials
(training scores only) and its test error (KissICP in-process, as deterministic as the node).
"""

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import yaml

KITTI = Path(__file__).resolve().parents[2] / 'shared' / 'data' / 'kitti_trajectories'
TRAIN = [f'{i:02d}' for i in range(6)]
TEST = [f'{i:02d}' for i in range(6, 11)]
SPACE = {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0},
         'adaptive_threshold.initial_threshold': {'type': 'float', 'low': 0.5, 'high': 4.0,
                                                  'log': True},
         'mapping.max_points_per_voxel': {'type': 'int', 'low': 5, 'high': 40},
         'data.deskew': {'type': 'bool'}}
LENGTHS = [10, 20, 30, 40]


def lidartune(*args: str) -> None:
    subprocess.run([str(Path(sys.executable).parent / 'lidartune'), *args], check=True,
                   stdout=subprocess.DEVNULL)


def make_bags(out: Path, start: int, frames: int, scene_01: str) -> dict[str, Path]:
    """One bag per sequence: ``frames`` from ``start``, or to the trajectory's end when it
    is shorter (KITTI 04 has 271 poses, 03 801, 01, 06 and 07 1,101)."""
    bags = {}
    for seq in TRAIN + TEST:
        bag = out / 'bags' / f'kitti{seq}'
        if not bag.exists():
            poses = len((KITTI / f'{seq}.txt').read_text().splitlines())
            lidartune('simulate', str(bag), '--sensor', 'vlp16',
                      '--scene', scene_01 if seq == '01' else 'urban',
                      '--frames', str(min(frames, poses - start - 1)),
                      '--trajectory', str(KITTI / f'{seq}.txt'), '--start', str(start),
                      '--seed', str(int(seq)))
        bags[seq] = bag
    return bags


def study_config(bags: dict[str, Path], seed: int, copies: int, n_trials: int,
                 how: str = 'mean', lengths: list[float] = LENGTHS,
                 pruner: str = 'none') -> dict:
    suffix = '' if how == 'mean' else f'_{how}'
    return {'study': {'name': f'repro_c{copies}_s{seed}{suffix}', 'n_trials': n_trials,
                      'sampler': {'type': 'tpe', 'seed': seed, 'n_startup_trials': 8},
                      'pruner': {'type': pruner}},
            'target': {'node': '/kiss_icp_node', 'mode': 'live',
                       'command': ['lidartune', 'kiss-icp-node', '--ros-args', '-r',
                                   'pointcloud_topic:=/points', '-p',
                                   'registration.max_num_threads:=1']},
            'parameters': SPACE, 'fixed': {'data.max_range': 100.0},
            'data': {'train': [str(bags[s]) for s in TRAIN],
                     'test': [str(bags[s]) for s in TEST]},
            'augmentation': {'copies': copies, 'seed': seed},
            'objective': {'metric': 'kitti', 'lengths': lengths, 'aggregate': how}}


def run_study(out: Path, cfg: dict, workers: int, run_missing: bool = True) -> dict | None:
    run = out / cfg['study']['name']
    if not (run / 'summary.json').exists():
        if not run_missing:
            return None
        run.mkdir(parents=True, exist_ok=True)
        (run / 'config.yaml').write_text(yaml.safe_dump(cfg))
        start = time.monotonic()
        lidartune('tune', str(run / 'config.yaml'), '--out', str(run),
                  '--workers', str(workers))
        (run / 'wall_s.txt').write_text(f'{time.monotonic() - start:.0f}\n')
    summary = json.loads((run / 'summary.json').read_text())
    summary['rows'] = [[name, split, *(math.nan if v is None else v for v in values)]
                       for name, split, *values in summary['rows']]  # None: the run failed
    summary['wall_s'] = float((run / 'wall_s.txt').read_text())
    return summary


def mean(values: list[float]) -> float:
    return sum(values) / len(values)


def change(base: float, value: float) -> float:
    return 100.0 * (value - base) / base


def tables(results: dict[str, list[dict]]) -> str:
    """Per-sequence Table I/II layout (mean over seeds), then the split means and the gap."""
    first = next(iter(results.values()))[0]
    names = [(name, split) for name, split, _, _ in first['rows']]
    baseline = {name: base for name, _, base, _ in first['rows']}
    lines = ['| sequence | split | baseline [%] | '
             + ' | '.join(f'{label} [%]' for label in results) + ' |',
             '|---|---|---:|' + '---:|' * len(results)]
    per_config = {label: {name: mean([next(r[3] for r in s['rows'] if r[0] == name)
                                      for s in runs]) for name, _ in names}
                  for label, runs in results.items()}
    for name, split in names:
        lines.append(f'| {name} | {split} | {baseline[name]:.2f} | '
                     + ' | '.join(f'{per_config[label][name]:.2f}' for label in results) + ' |')
    lines += ['', '| configuration | train mean [%] | test mean [%] | train change | '
                  'test change | gap (test - train change) | wall per study |',
              '|---|---:|---:|---:|---:|---:|---:|']
    base_train = mean([baseline[n] for n, s in names if s == 'train'])
    base_test = mean([baseline[n] for n, s in names if s == 'test'])
    lines.append(f'| baseline | {base_train:.2f} | {base_test:.2f} | | | | |')
    for label, runs in results.items():
        train = mean([per_config[label][n] for n, s in names if s == 'train'])
        test = mean([per_config[label][n] for n, s in names if s == 'test'])
        seed_test = ', '.join(
            f'{change(base_test, mean([r[3] for r in s["rows"] if r[1] == "test"])):+.0f} %'
            for s in runs)
        wall = sorted(s['wall_s'] for s in runs)[len(runs) // 2]
        lines.append(f'| {label} | {train:.2f} | {test:.2f} | '
                     f'{change(base_train, train):+.1f} % | {change(base_test, test):+.1f} % '
                     f'(seeds: {seed_test}) | '
                     f'{change(base_test, test) - change(base_train, train):+.1f} pp | '
                     f'{wall / 60:.0f} min |')
    return '\n'.join(lines) + '\n'


def reselect(out: Path, cfg: dict, how: str) -> tuple[int, float]:
    """The trial ``how`` prefers among a finished study's trials, and its test mean [%]."""
    import optuna
    from testbed import run

    from lidartune_ros.data.bag import read_sequence
    from lidartune_ros.data.ground_truth import GroundTruthSource
    from lidartune_ros.metrics import kitti_rte
    from lidartune_ros.tuning.objective import aggregate
    name = cfg['study']['name']
    study = optuna.load_study(study_name=name, storage=f'sqlite:///{out / name / "study.db"}')
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    chosen = min(done, key=lambda t: aggregate(
        [v for k, v in t.user_attrs.items() if k.startswith('seq.')], how))
    values = {**cfg['fixed'], **chosen.params, 'registration.max_num_threads': 1}
    errors = []
    for bag in cfg['data']['test']:
        seq = read_sequence(bag, ground_truth=GroundTruthSource(topic='/ground_truth'))
        errors.append(kitti_rte([(seq.gt, run(seq, values))],
                                cfg['objective']['lengths']).value)
    return chosen.number, mean(errors)


def _seeds(configs: dict[str, list[dict]]) -> dict[str, list[dict]]:
    return {label: [{'sampler_seed': c['study']['sampler']['seed']} for c in cfgs]
            for label, cfgs in configs.items() if cfgs}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--out', type=Path, default=Path('repro_out'))
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    parser.add_argument('--trials', type=int, default=32)
    parser.add_argument('--start', type=int, default=100)
    parser.add_argument('--frames', type=int, default=60,
                        help='scans per sequence (fewer where the trajectory is shorter)')
    parser.add_argument('--lengths', type=float, nargs='+', default=LENGTHS,
                        help='KITTI segment lengths [m] (the devkit: 100 200 ... 800)')
    parser.add_argument('--pruner', default='none', choices=['none', 'median', 'wilcoxon'],
                        help='study.pruner.type (between runs)')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--scene-01', default='urban', choices=['urban', 'highway'],
                        help='scene of sequence 01 (KITTI 01 is a highway)')
    parser.add_argument('--aggregate', default='mean', choices=['mean', 'gmean', 'max'],
                        help='objective.aggregate of the studies')
    parser.add_argument('--copies', type=int, nargs='+', default=[0, 4],
                        help='configurations: augmented copies (0 = tuned, 4 = tuned + aug)')
    parser.add_argument('--reselect', choices=['gmean', 'max'])
    parser.add_argument('--finished-only', action='store_true',
                        help='table the finished studies, run nothing')
    args = parser.parse_args()
    if not KITTI.is_dir():
        sys.exit(f'{KITTI}: KITTI trajectories not found')
    bags = make_bags(args.out, args.start, args.frames, args.scene_01)
    configs = {('tuned' if copies == 0 else f'tuned + aug x{copies}')
               + ('' if args.aggregate == 'mean' else f' ({args.aggregate})'):
               [study_config(bags, seed, copies, args.trials, args.aggregate,
                             args.lengths, args.pruner)
                for seed in args.seeds] for copies in args.copies}
    for label, cfgs in configs.items():
        done = [(cfg, run_study(args.out, cfg, args.workers, not args.finished_only))
                for cfg in cfgs]
        configs[label] = [cfg for cfg, summary in done if summary is not None]
    results = {label: [run_study(args.out, cfg, args.workers) for cfg in cfgs]
               for label, cfgs in configs.items() if cfgs}
    print(f'VLP-16, KITTI trajectories frames {args.start}..{args.start + args.frames}, '
          f'01 {args.scene_01}, '
          f'{args.trials} trials, pruner {args.pruner}, segments {args.lengths} m; seeds: '
          + ', '.join(f'{label} {[c["sampler_seed"] for c in cfgs]}'
                      for label, cfgs in _seeds(configs).items()) + '\n')
    print(tables(results))
    if args.reselect:
        base_test = mean([r[2] for r in next(iter(results.values()))[0]['rows']
                          if r[1] == 'test'])
        print(f'\nRe-selected with objective.aggregate = {args.reselect} among the same trials:')
        for label, summaries in results.items():
            for cfg, summary in zip(configs[label], summaries):
                number, test = reselect(args.out, cfg, args.reselect)
                tuned = mean([r[3] for r in summary['rows'] if r[1] == 'test'])
                print(f'  {cfg["study"]["name"]} ({label}): trial {number}, test '
                      f'{test:.3f} % ({change(base_test, test):+.1f} %; the mean\'s choice '
                      f'{change(base_test, tuned):+.1f} %)')


if __name__ == '__main__':
    main()
