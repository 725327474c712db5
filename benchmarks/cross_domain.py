"""Issue 26: a cross-domain suite where tuning over-fits, and the augmentation models.

Train: a VLP-16 through the urban scene along the real KITTI trajectories 00-05 (frames
``--start`` .. + ``--scans``, ``../shared/data/kitti_trajectories``). Test domains, each along
the test trajectories 06-10: the same sensor and scene (the trajectory shift alone), the
forest, highway and corridor scenes (VLP-16), and the HDL-64 and OS1-128 (urban). Per seed,
one study per configuration: tuned without augmentation (``none``), and tuned with the
``paper``, ``smooth``, ``domain`` and ``degenerate`` models (``--copies`` copies of each
training sequence, half reversed). The tuner's own study loop (TPE, trial 0 = the defaults)
over the in-process KISS-ICP (``target.mode: inprocess``); the chosen set is the study's best
(training objective, copies included), then scored on the raw training sequences and on every
test domain.

    python benchmarks/cross_domain.py --out DIR [--seeds 0 1 2]
        [--models none paper smooth domain degenerate] [--trials 20] [--scans 40]
        [--copies 2] [--jobs 2] [--aggregate mean|max|gmean]

``--aggregate``: the studies' ``objective.aggregate`` over the training runs (copies
included); ``max`` scores a set by its worst run, labelled ``MODEL, max``.

Bags, studies and scores stay in DIR; a run that is interrupted resumes where it stopped.
"""

import argparse
import hashlib
import json
import logging
import multiprocessing
import sys
from pathlib import Path

import numpy as np
import optuna
from reproduction import KITTI, TEST, TRAIN, change, lidartune

from lidartune_ros.config import AugmentConfig, parse_config
from lidartune_ros.data.augment import augmented_copies
from lidartune_ros.data.bag import read_sequence
from lidartune_ros.data.ground_truth import GroundTruthSource
from lidartune_ros.errors import LidartuneError
from lidartune_ros.pipelines.kiss_icp import PIPELINE, TUNABLES
from lidartune_ros.pipelines.target import InProcessTarget
from lidartune_ros.tuning.dataset import Data
from lidartune_ros.tuning.evaluator import Evaluator
from lidartune_ros.tuning.study import Tuner

TRAIN_DOMAIN = ('vlp16', 'urban')
DOMAINS = {'trajectories 06-10': ('vlp16', 'urban'), 'forest': ('vlp16', 'forest'),
           'highway': ('vlp16', 'highway'), 'corridor': ('vlp16', 'corridor'),
           'HDL-64': ('hdl64', 'urban'), 'OS1-128': ('os1-128', 'urban')}
SPACE = {'mapping.voxel_size': {'type': 'float', 'low': 0.3, 'high': 3.0, 'log': True},
         'adaptive_threshold.initial_threshold': {'type': 'float', 'low': 0.3, 'high': 8.0,
                                                  'log': True},
         'mapping.max_points_per_voxel': {'type': 'int', 'low': 5, 'high': 60},
         'data.max_range': {'type': 'float', 'low': 20.0, 'high': 100.0},
         'data.deskew': {'type': 'bool'}}
FIXED = {'registration.max_num_threads': 1}
MODELS = ('none', 'paper', 'smooth', 'domain', 'degenerate')


def bag_path(out: Path, sensor: str, scene: str, trajectory: str) -> Path:
    return out / 'bags' / f'{sensor}_{scene}_{trajectory}'


def make_bag(out: Path, sensor: str, scene: str, trajectory: str, start: int,
             scans: int) -> Path:
    bag = bag_path(out, sensor, scene, trajectory)
    if not bag.exists():  # lidartune simulate writes into a temporary sibling first
        lidartune('simulate', str(bag), '--sensor', sensor, '--scene', scene, '--frames',
                  str(scans), '--trajectory', str(KITTI / f'{trajectory}.txt'), '--start',
                  str(start), '--seed', str(int(trajectory)))
    return bag


def read(out: Path, sensor: str, scene: str, trajectory: str):
    return read_sequence(bag_path(out, sensor, scene, trajectory), '/points',
                         GroundTruthSource(topic='/ground_truth'), cache=out / 'cache')


def config(name: str, seed: int, n_trials: int, lengths: list[float],
           aggregate: str = 'mean'):
    return parse_config({
        'study': {'name': name, 'n_trials': n_trials,
                  'sampler': {'type': 'tpe', 'seed': seed, 'n_startup_trials': 8}},
        'target': {'mode': 'inprocess', 'pipeline': 'kiss'}, 'parameters': SPACE,
        'fixed': FIXED,
        'data': {'train': ['simulated']},
        'objective': {'metric': 'kitti', 'lengths': lengths, 'aggregate': aggregate}})


def tune(out: Path, model: str, seed: int, args: argparse.Namespace) -> dict:
    """The study of one configuration and seed (resumed if it was interrupted): its best
    parameters, and its wall time."""
    name = f'{label(model, args).replace(", ", "_")}_s{seed}'  # paper_s0, paper_max_s0
    done = out / 'studies' / f'{name}.json'
    if done.is_file():
        return json.loads(done.read_text())
    logging.getLogger('lidartune').setLevel(logging.WARNING)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    train = [read(out, *TRAIN_DOMAIN, t) for t in TRAIN]
    runs = list(train)
    if model != 'none':
        augment = AugmentConfig(copies=args.copies, seed=seed, model=model)
        for seq in train:
            runs += augmented_copies(seq, augment)
    cfg = config(name, seed, args.trials, args.lengths, args.aggregate)
    node = InProcessTarget(PIPELINE)
    work = out / 'studies' / name
    work.mkdir(parents=True, exist_ok=True)
    tuner = Tuner(cfg, Evaluator(cfg, node, node), Data(runs, train, []), work,
                  f'sqlite:///{work / "study.db"}', name)
    tuner.run(args.trials)
    trials = tuner.study.trials
    result = {'model': label(model, args), 'seed': seed, 'params': tuner.study.best_params,
              'trials': len(trials),
              'complete': sum(t.state.name == 'COMPLETE' for t in trials),
              'wall_s': sum((t.datetime_complete - t.datetime_start).total_seconds()
                            for t in trials if t.datetime_complete)}  # over every sitting
    done.write_text(json.dumps(result, indent=1))
    return result


def score(out: Path, params: dict, where: tuple[str, str], trajectories: list[str],
          lengths: list[float]) -> dict:
    """KITTI error [%] per sequence of one domain with ``params`` (kept in OUT/scores)."""
    key = hashlib.sha1(json.dumps([params, where, trajectories, lengths],
                                  sort_keys=True).encode())
    cached = out / 'scores' / f'{key.hexdigest()[:16]}.json'
    if cached.is_file():
        return json.loads(cached.read_text())
    cfg = config('score', 0, 1, lengths)
    node = InProcessTarget(PIPELINE)
    evaluator = Evaluator(cfg, node, node)
    values = {}
    for trajectory in trajectories:
        try:
            values[trajectory] = evaluator.score(read(out, *where, trajectory), params).value
        except LidartuneError:  # lost track: diverged, or no pose
            values[trajectory] = float('inf')
    cached.parent.mkdir(parents=True, exist_ok=True)
    cached.write_text(json.dumps(values))
    return values


def evaluate(out: Path, params: dict, lengths: list[float]) -> dict[str, float]:
    """Mean KITTI error [%] on the raw training sequences and on each test domain."""
    errors = {'train': np.mean(list(score(out, params, TRAIN_DOMAIN, TRAIN, lengths).values()))}
    for domain, where in DOMAINS.items():
        errors[domain] = float(np.mean(list(score(out, params, where, TEST, lengths).values())))
    return errors


def label(model: str, args: argparse.Namespace) -> str:
    return model if args.aggregate == 'mean' else f'{model}, {args.aggregate}'


def one(job: tuple) -> tuple:
    out, model, seed, args = job
    result = tune(out, model, seed, args)
    return label(model, args), seed, result, evaluate(out, result['params'], args.lengths)


def table(defaults: dict[str, float], rows: list[tuple]) -> str:
    """Per configuration and seed: the change of each test domain against the defaults,
    the worst, the mean, the training change and the gap (mean test - train change)."""
    head = ['configuration', 'seed', 'train', *DOMAINS, 'worst domain', 'mean test',
            'gap', 'wall']
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * 2 + '---:|' * (len(head) - 2)]
    for model, seed, result, errors in rows:
        train = change(defaults['train'], errors['train'])
        tests = [change(defaults[d], errors[d]) for d in DOMAINS]
        worst = int(np.argmax(tests))
        lines.append(' | '.join([f'| {model}', str(seed), f'{train:+.1f} %',
                                 *(f'{t:+.1f} %' for t in tests),
                                 f'{list(DOMAINS)[worst]} {tests[worst]:+.1f} %',
                                 f'{np.mean(tests):+.1f} %', f'{np.mean(tests) - train:+.1f} pp',
                                 f'{result["wall_s"] / 60:.0f} min |']))
    return '\n'.join(lines)


def summary(defaults: dict[str, float], rows: list[tuple]) -> str:
    lines = ['| configuration | seeds | train change | mean test change | worst domain '
             '(worst seed) | domains worse than the defaults on every seed | gap |',
             '|---|---:|---:|---:|---|---|---:|']
    for model in dict.fromkeys(r[0] for r in rows):
        mine = [r[3] for r in rows if r[0] == model]
        train = [change(defaults['train'], e['train']) for e in mine]
        tests = np.array([[change(defaults[d], e[d]) for d in DOMAINS] for e in mine])
        worst = np.unravel_index(np.argmax(tests), tests.shape)
        always = [d for i, d in enumerate(DOMAINS) if (tests[:, i] > 0).all()]
        lines.append(f'| {model} | {len(mine)} | {np.mean(train):+.1f} % | '
                     f'{tests.mean():+.1f} % | {list(DOMAINS)[worst[1]]} '
                     f'{tests[worst]:+.1f} % | {", ".join(always) or "none"} | '
                     f'{tests.mean() - np.mean(train):+.1f} pp |')
    return '\n'.join(lines)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--out', type=Path, required=True)
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    parser.add_argument('--models', nargs='+', default=list(MODELS), choices=MODELS)
    parser.add_argument('--trials', type=int, default=20)
    parser.add_argument('--scans', type=int, default=40)
    parser.add_argument('--start', type=int, default=100)
    parser.add_argument('--copies', type=int, default=2)
    parser.add_argument('--lengths', type=float, nargs='+', default=[10, 20],
                        help='KITTI segment lengths [m]')
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--aggregate', choices=['mean', 'max', 'gmean'], default='mean')
    args = parser.parse_args()
    if not KITTI.is_dir():
        sys.exit(f'cross_domain: {KITTI} (the KITTI trajectories) is missing')
    out = args.out.resolve()
    bags = [(TRAIN_DOMAIN, t) for t in TRAIN] + [(w, t) for w in DOMAINS.values() for t in TEST]
    with multiprocessing.Pool(args.jobs) as pool:
        pool.starmap(make_bag, [(out, *w, t, args.start, args.scans) for w, t in bags])
        defaults = pool.apply(evaluate, (out, {n: TUNABLES[n].default for n in SPACE},
                                             args.lengths))
        print('defaults, KITTI error [%]: ' + ', '.join(f'{k} {v:.2f}'
                                                         for k, v in defaults.items()),
              flush=True)
        rows = []
        jobs = [(out, m, s, args) for m in args.models for s in args.seeds]
        for row in pool.imap(one, jobs):
            rows.append(row)
            print(f'{row[0]} seed {row[1]}: {row[2]["trials"]} trials, best {row[2]["params"]}',
                  flush=True)
    print(f'\nchange of the KITTI error [%] against the defaults ({args.trials} TPE trials, '
          f'{args.scans} scans a sequence, {args.copies} copies)\n')
    print(table(defaults, rows))
    print()
    print(summary(defaults, rows))


if __name__ == '__main__':
    main()
