"""The ``lidartune`` command and the entry points of the ROS executables."""

import argparse
import importlib
import json
import logging
import sys
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING

from lidartune_ros.cli_parser import BUNDLED_NODES, build_parser
from lidartune_ros.config.schema import AugmentConfig
from lidartune_ros.errors import LidartuneError, one_line

if TYPE_CHECKING:  # annotations only
    from lidartune_ros.config.schema import ObjectiveConfig
    from lidartune_ros.ros.tuner_node import TunerNode

LOG = logging.getLogger('lidartune')


def _simulate(args: argparse.Namespace) -> int:
    from lidartune_ros.data.bag_writer import write_sequence
    from lidartune_ros.data.conversions import mount_pose
    from lidartune_ros.heap import keep_freed_memory
    from lidartune_ros.simulate import FROM_REST_S, simulate
    if args.trajectory and not Path(args.trajectory).is_file():
        raise LidartuneError(f'--trajectory {args.trajectory}: no such file')
    keep_freed_memory()
    try:
        seq = simulate(args.sensor, args.scene, args.frames, trajectory=args.trajectory,
                       start=args.start, seed=args.seed, name=Path(args.out).name,
                       lazy=True,  # ray-cast as written: constant memory
                       motion=args.motion,
                       from_rest_s=FROM_REST_S if args.from_rest_s is None else args.from_rest_s,
                       imu_rate=args.imu_rate, imu_model=args.imu_model,
                       imu_mount=None if args.imu_mount is None else mount_pose(args.imu_mount))
    except ValueError as err:
        raise LidartuneError(str(err)) from None
    write_sequence(args.out, seq, storage=args.storage, version=args.bag_version)
    LOG.info('wrote %s: %d scans, %.1f m path', args.out, len(seq), float(_path_length(seq)))
    return 0


def _path_length(seq) -> float:
    from lidartune_ros.data.trajectory import path_distances
    return path_distances(seq.gt.poses)[-1] if seq.gt is not None else 0.0


def _import_kitti(args: argparse.Namespace) -> int:
    from lidartune_ros.data.bag_writer import write_sequence
    from lidartune_ros.data.kitti import read_kitti_sequence
    seq = read_kitti_sequence(Path(args.seq_dir), Path(args.poses) if args.poses else None,
                              timestamps=args.timestamps)
    write_sequence(args.out, seq, storage=args.storage, version=args.bag_version)
    LOG.info('wrote %s: %d scans', args.out, len(seq))
    return 0


def _augment(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from lidartune_ros.data.augment import augmented_copy
    from lidartune_ros.data.bag import read_sequence
    from lidartune_ros.data.bag_writer import write_sequence
    from lidartune_ros.data.ground_truth import GroundTruthSource
    from lidartune_ros.heap import keep_freed_memory
    cfg = AugmentConfig(**{f.name: getattr(args, f.name) for f in fields(AugmentConfig)})
    keep_freed_memory()
    seq = read_sequence(args.in_bag, args.cloud_topic, GroundTruthSource(topic=args.gt_topic),
                        carry='all')
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for i in range(cfg.copies):
        copy = augmented_copy(seq, cfg, i)
        path = out_dir / copy.name
        # forward copies take the other topics as recorded; reversed ones the IMU and
        # /tf_static only (nothing else can be played backwards)
        reversed_copy = cfg.is_reversed(i)
        write_sequence(path, replace(copy, name=path.name,
                                     carried=copy.carried if reversed_copy else ()),
                       cloud_topic=args.cloud_topic, gt_topic=args.gt_topic,
                       storage=args.storage, version=args.bag_version,
                       carry_from=None if reversed_copy else args.in_bag)
        LOG.info('wrote %s', path)
    return 0


def _read_traj(path: str, topic: str, times: str | None):
    from lidartune_ros.data.bag import read_trajectory
    from lidartune_ros.data.ground_truth import read_trajectory_file
    if Path(path).is_dir() or Path(path).suffix in ('.bag', '.mcap', '.db3'):
        return read_trajectory(path, topic)
    return read_trajectory_file(path, times)


def _evaluate(args: argparse.Namespace) -> int:
    from lidartune_ros.metrics import Reference, metric_for
    metric = metric_for(_objective(args))
    est = _read_traj(args.est, args.est_topic, args.est_times)
    if metric.needs_ground_truth:
        ref = Reference(gt=_read_traj(args.gt, args.gt_topic, args.gt_times))
    else:  # drift: --gt is the bag whose first and last scans close the loop
        from lidartune_ros.data.bag import read_sequence
        ref = Reference.of(read_sequence(args.gt, args.cloud_topic))
    result = metric.score(ref, est)
    if args.json:
        print(json.dumps(result.as_dict(), indent=2))
    else:
        print(f'{result.metric}: {result.value:.4f} {result.unit}  '
              f'(matched {result.n_matched}, missing {result.n_missing}, '
              f'unmatched {result.n_unmatched}, segments {result.n_segments})')
        for key, value in result.extra.items():
            print(f'  {key}: {value:.6g}')
    return 0


def _objective(args: argparse.Namespace) -> 'ObjectiveConfig':
    """``evaluate``'s flags as an objective, checked as a config's (errors name the flag)."""
    from lidartune_ros.config.parser import parse_config
    from lidartune_ros.errors import ConfigError
    objective = {'metric': args.metric, 'max_diff_ms': args.max_diff_ms, 'delta': args.delta,
                 'delta_unit': args.delta_unit}
    if args.correct_scale or args.align:
        objective['align'] = 'sim3' if args.correct_scale else args.align
    if args.lengths:
        objective['lengths'] = args.lengths
    try:
        return parse_config({'objective': objective, 'data': {'train': ['-']}}).objective
    except ConfigError as err:
        key, _, why = str(err).partition(': ')
        flag = '--' + key.removeprefix('objective.').split('[')[0].replace('_', '-')
        raise ConfigError(f'{flag}: {why}') from None


def _auto_config(args: argparse.Namespace) -> Path:
    """``tune --auto``: a config that tunes what the running node declares, on one bag."""
    import yaml

    from lidartune_ros.atomic import write_atomic
    if not args.node or not args.bag:
        raise LidartuneError('tune --auto needs --node NAME and --bag BAG')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = args.node.strip('/').replace('/', '_')
    cfg = {'study': {'name': f'auto_{name}', 'n_trials': args.n_trials or 32},
           'target': {'node': args.node, 'mode': 'auto', 'input_topic': args.input_topic,
                      'odom_topic': args.odom_topic},
           'parameters': 'auto', 'auto_space': {'only': args.only, 'exclude': args.exclude,
                                                   'full_range': args.full_range},
           'data': {'train': [str(Path(args.bag).resolve())], 'cloud_topic': args.input_topic},
           'objective': {'metric': 'rpe'}}
    path = out / 'auto_config.yaml'
    write_atomic(path, yaml.safe_dump(cfg, sort_keys=False))
    return path


def _study(node: 'TunerNode') -> int:
    """The study of the tuner node's settings; the summary printed, the exit code."""
    from lidartune_ros import api
    cfg, resume = node.run_config()
    pool_worker = node.setting('pool_worker')
    result = api.tune(cfg, control=node, out=node.out, resume=resume, pool_worker=pool_worker)
    if pool_worker:
        return 130 if result.interrupted else 0
    if result.summary:
        print(result.summary)
    if result.interrupted:
        if result.summary:
            LOG.info('outputs for the trials so far in %s; rerun the same command to resume',
                     node.out)
        return 130
    if not result.complete:  # study.timeout_min
        LOG.info('timed out after %g min: outputs for the trials so far in %s; rerun the same '
                 'command to resume', cfg.study.timeout_min, node.out)
        return 0
    LOG.info('outputs in %s', node.out)
    return 0


def _tune(args: argparse.Namespace) -> int:
    from lidartune_ros.config.parser import load_config
    for flag, value in (('--n-trials', args.n_trials), ('--workers', args.workers)):
        if value is not None and value < 1:
            raise LidartuneError(f'{flag}: must be >= 1, got {value}')
    if args.timeout_min is not None and not 0 < args.timeout_min < float('inf'):
        raise LidartuneError(f'--timeout-min: must be a number of minutes > 0, got '
                             f'{args.timeout_min}')
    if args.auto:
        args.config = _auto_config(args)
    elif not args.config:
        raise LidartuneError('tune needs a config FILE (or --auto --node NAME --bag BAG)')
    load_config(args.config)  # a bad file: its one line before ROS is up (2 s sooner)
    from lidartune_ros.ros.tuner_node import serve
    settings = {'config': str(args.config), 'n_trials': args.n_trials or 0,
                'storage': args.storage or '', 'study': args.study or '', 'out': args.out,
                'workers': args.workers or 0, 'new_study': args.new_study,
                'force_resume': args.force_resume, 'pool_worker': args.worker_of_pool,
                'network': args.network or '', 'timeout_min': args.timeout_min or 0.0}
    return serve(_study, args.ros_args, settings)


def _report(args: argparse.Namespace) -> int:
    """Rewrite the report of the study a tune wrote to OUT_DIR, finished or not."""
    import os

    from lidartune_ros.outdir import output_dir
    from lidartune_ros.report.outputs import load_recorded_study, write_trials_csv
    from lidartune_ros.storage_url import STORAGE_ENV
    out = Path(args.out_dir)
    study = load_recorded_study(out, args.study, args.storage or os.environ.get(STORAGE_ENV))
    from lidartune_ros.report.html import write_report  # matplotlib: once there is a study
    output_dir(out)
    write_trials_csv(out / 'trials.csv', study)
    LOG.info('wrote %s', write_report(out, study))
    return 0


def _bundled_node(args: argparse.Namespace) -> int:
    module, _ = BUNDLED_NODES[args.command]
    return importlib.import_module(f'lidartune_ros.ros.nodes.{module}').main(
        [f'{module}_node', *args.ros_args])


COMMANDS = {'simulate': _simulate, 'import-kitti': _import_kitti, 'augment': _augment,
            'evaluate': _evaluate, 'tune': _tune, 'report': _report}


def _split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        return argv[:i], argv[i:]
    return argv, []


def main(argv: list[str] | None = None) -> int:
    """``lidartune``: one clear line and exit code 2 for every error we expect."""
    logging.basicConfig(level=logging.INFO, format='%(message)s')
    own, ros_args = _split_ros_args(list(sys.argv[1:] if argv is None else argv))
    args = build_parser().parse_args(own)
    args.ros_args = ros_args
    try:
        if args.command in BUNDLED_NODES:
            return _bundled_node(args)
        return COMMANDS[args.command](args)
    except LidartuneError as err:
        print(f'lidartune: error: {one_line(err)}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def tuner_main(argv: list[str] | None = None) -> int:
    """``ros2 run lidartune_ros tuner --ros-args -p config:=FILE [-p n_trials:=N]``."""
    logging.basicConfig(level=logging.INFO, format='%(message)s')
    argv = list(sys.argv if argv is None else argv)
    if '--help' in argv or '-h' in argv:
        print(tuner_main.__doc__ + '\n\nROS parameters: config, n_trials, storage, study, out, '
              'new_study, force_resume, '
              'workers, network, timeout_min. See docs/configuration.md.')
        return 0
    from lidartune_ros.ros.tuner_node import serve
    try:
        return serve(_study, argv)
    except LidartuneError as err:
        print(f'tuner: error: {one_line(err)}', file=sys.stderr)
        return 2
