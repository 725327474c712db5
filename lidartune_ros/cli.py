"""The ``lidartune`` command and the entry points of the ROS executables."""

import argparse
import importlib
import json
import logging
import sys
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING

from lidartune_ros import __version__
from lidartune_ros.config.schema import AUGMENT_MODELS, NETWORK_MODES, AugmentConfig
from lidartune_ros.errors import LidartuneError, one_line

if TYPE_CHECKING:  # annotations only
    from lidartune_ros.config.schema import ObjectiveConfig
    from lidartune_ros.ros.tuner_node import TunerNode

LOG = logging.getLogger('lidartune')


def _simulate(args: argparse.Namespace) -> int:
    from lidartune_ros.data.bag_writer import write_sequence
    from lidartune_ros.simulate import FROM_REST_S, simulate
    if args.trajectory and not Path(args.trajectory).is_file():
        raise LidartuneError(f'--trajectory {args.trajectory}: no such file')
    try:
        seq = simulate(args.sensor, args.scene, args.frames, trajectory=args.trajectory,
                       start=args.start, seed=args.seed, name=Path(args.out).name,
                       lazy=True,  # ray-cast as written: constant memory
                       motion=args.motion,
                       from_rest_s=FROM_REST_S if args.from_rest_s is None else args.from_rest_s,
                       imu_rate=args.imu_rate, imu_model=args.imu_model)
    except ValueError as err:
        raise LidartuneError(str(err)) from None
    write_sequence(args.out, seq, storage=args.storage)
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
    write_sequence(args.out, seq, storage=args.storage)
    LOG.info('wrote %s: %d scans', args.out, len(seq))
    return 0


def _augment(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from lidartune_ros.data.augment import augmented_copy
    from lidartune_ros.data.bag import read_sequence
    from lidartune_ros.data.bag_writer import write_sequence
    from lidartune_ros.data.ground_truth import GroundTruthSource
    cfg = AugmentConfig(**{f.name: getattr(args, f.name) for f in fields(AugmentConfig)})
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
                       storage=args.storage, carry_from=None if reversed_copy else args.in_bag)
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


def _lengths(text: str) -> list[float]:
    """``--lengths 100,200,300``: segment lengths [m]."""
    try:
        return [float(v) for v in text.split(',')]
    except ValueError:
        raise argparse.ArgumentTypeError(f'segment lengths in metres, comma-separated '
                                         f'(100,200,300), got {text!r}') from None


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
           'target': {'node': args.node, 'mode': 'live', 'input_topic': args.input_topic,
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
    from lidartune_ros.ros.tuner_node import serve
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
    from lidartune_ros.report.html import write_report
    from lidartune_ros.report.outputs import load_recorded_study, write_trials_csv
    from lidartune_ros.storage_url import STORAGE_ENV
    out = Path(args.out_dir)
    study = load_recorded_study(out, args.study, args.storage or os.environ.get(STORAGE_ENV))
    output_dir(out)
    write_trials_csv(out / 'trials.csv', study)
    LOG.info('wrote %s', write_report(out, study))
    return 0


BUNDLED_NODES = {  # command: (module under lidartune_ros.ros.nodes, what it runs)
    'kiss-icp-node': ('kiss_icp', 'KISS-ICP'), 'genz-icp-node': ('genz_icp', 'GenZ-ICP'),
    'rko-lio-node': ('rko_lio', 'RKO-LIO (LiDAR-inertial)'),
    'genz-lio-node': ('genz_lio', 'GenZ-LIO (LiDAR-inertial)'),
    'evalio-node': ('evalio', 'evalio (any of its pipelines: -p pipeline:=NAME)'),
}


def _bundled_node(args: argparse.Namespace) -> int:
    module = importlib.import_module(f'lidartune_ros.ros.nodes.{args.node_module}')
    return module.main([f'{args.node_module}_node', *args.ros_args])


def _simulate_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('simulate', help='write a synthetic LiDAR sequence as a rosbag2')
    p.add_argument('out')
    p.add_argument('--sensor', choices=['vlp16', 'hdl64', 'os1-128'], default='vlp16')
    p.add_argument('--scene', choices=['urban', 'forest', 'highway', 'corridor'],
                   default='urban')
    p.add_argument('--frames', type=int, default=100)
    p.add_argument('--trajectory', help='KITTI poses file to drive along')
    p.add_argument('--start', type=int, default=0, help='first KITTI frame')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--storage', choices=['sqlite3', 'mcap'], default='sqlite3')
    p.add_argument('--motion', choices=['car', 'handheld'], default='car',
                   help='a car on the terrain, or a walker\'s 6-DoF gait (default: car)')
    p.add_argument('--from-rest-s', type=float, metavar='S',
                   help='the car starts standing and reaches its speed in S seconds; 0: at '
                        'speed from the first sweep (default: 2)')
    p.add_argument('--imu-rate', type=float, default=0.0, metavar='HZ',
                   help='also write /imu at this rate (angular velocity and specific force '
                        'of the motion, noise of --imu-model) and the LiDAR-IMU mount on '
                        '/tf_static; 0 = no IMU (default)')
    p.add_argument('--imu-model', choices=['consumer-mems', 'industrial-mems'],
                   default='consumer-mems', help='IMU noise densities (default: consumer-mems)')
    p.set_defaults(func=_simulate)


def _import_kitti_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('import-kitti', help='KITTI odometry sequence -> rosbag2')
    p.add_argument('seq_dir')
    p.add_argument('out')
    p.add_argument('--poses', help='KITTI poses file (camera frame)')
    p.add_argument('--timestamps', choices=['none', 'azimuth'], default='none',
                   help='per-point time: none (the scans as shipped; nodes register them '
                        'without deskew) or azimuth (t from each point\'s azimuth over the '
                        '0.1 s HDL-64E sweep, so data.deskew can be tuned)')
    p.add_argument('--storage', choices=['sqlite3', 'mcap'], default='sqlite3')
    p.set_defaults(func=_import_kitti)


def _augment_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('augment', help='write augmented copies of a bag')
    p.add_argument('in_bag')
    p.add_argument('out_dir')
    for knob in fields(AugmentConfig):  # the config's knobs, its defaults and help
        p.add_argument('--' + knob.name.replace('_', '-'), type=type(knob.default),
                       default=knob.default, help=f'{knob.metadata["help"]} (default: '
                       f'{knob.default})', **({'choices': AUGMENT_MODELS}
                                              if knob.name == 'model' else {}))
    p.add_argument('--cloud-topic', default='/points')
    p.add_argument('--gt-topic', default='/ground_truth')
    p.add_argument('--storage', choices=['sqlite3', 'mcap'], default='sqlite3')
    p.set_defaults(func=_augment)


def _evaluate_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('evaluate', help='score an estimated trajectory against ground truth')
    p.add_argument('--gt', required=True)
    p.add_argument('--est', required=True)
    p.add_argument('--metric', choices=['kitti', 'rpe', 'ape', 'drift'], default='kitti',
                   help='drift: --gt is the bag of a closed loop (first and last scans)')
    p.add_argument('--cloud-topic', default='/points', help='drift: the scans in --gt')
    p.add_argument('--lengths', type=_lengths, help='KITTI segment lengths, e.g. 100,200,300')
    p.add_argument('--json', action='store_true')
    p.add_argument('--gt-topic', default='/ground_truth')
    p.add_argument('--est-topic', default='/kiss/odometry')
    p.add_argument('--gt-times')
    p.add_argument('--est-times')
    p.add_argument('--max-diff-ms', type=float, default=1.0)
    p.add_argument('--align', nargs='?', const='se3', choices=['none', 'origin', 'se3', 'sim3'],
                   help='rpe/ape: align the estimate first: none, origin (first poses equal; '
                        'the APE default), se3 or sim3 (Umeyama); --align alone: se3')
    p.add_argument('--correct-scale', action='store_true', help='rpe/ape: --align sim3')
    p.add_argument('--delta', type=float, default=1.0, help='rpe: poses this far apart')
    p.add_argument('--delta-unit', choices=['frames', 'm'], default='frames')
    p.set_defaults(func=_evaluate)


def _tune_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('tune', help='tune an odometry node (see README: config)')
    p.add_argument('config', nargs='?')
    p.add_argument('--auto', action='store_true',
                   help='infer the search space from the running node (--node, --bag)')
    p.add_argument('--node', help='--auto: the running odometry node, e.g. /kiss_icp_node')
    p.add_argument('--bag', help='--auto: the bag to tune on (ground truth on /ground_truth)')
    p.add_argument('--only', action='append', default=[], metavar='GLOB',
                   help='--auto: tune only parameters matching GLOB (repeatable)')
    p.add_argument('--exclude', action='append', default=[], metavar='GLOB',
                   help='--auto: never tune parameters matching GLOB (repeatable)')
    p.add_argument('--full-range', action='store_true',
                   help='--auto: search a foreign node\'s declared ranges whole (default: '
                        'x0.25..x4 around its values; our nodes use their curated spaces)')
    p.add_argument('--input-topic', default='/points')
    p.add_argument('--odom-topic', default='/kiss/odometry')
    p.add_argument('--n-trials', type=int,
                   help='trials the study holds when done (study.n_trials)')
    p.add_argument('--timeout-min', type=float, metavar='M',
                   help='start no new trial after M minutes; the running one finishes, the '
                        'outputs are written, exit 0; rerun to resume (study.timeout_min)')
    p.add_argument('--storage', help='study storage URL (also: $LIDARTUNE_STORAGE, '
                                      'study.storage_file)')
    p.add_argument('--study')
    p.add_argument('--out', default='out')
    p.add_argument('--workers', type=int, help='parallel workers on this host (study.workers)')
    p.add_argument('--new-study', action='store_true',
                   help='the study exists with another definition (space, objective, data): '
                        'start a fresh one beside it, named NAME-2, NAME-3, ...')
    p.add_argument('--force-resume', action='store_true',
                   help='resume the study even though its definition differs')
    p.add_argument('--network', choices=NETWORK_MODES,
                   help='target.network: loopback keeps a node the tuner starts on a private '
                        'ROS domain on this host; inherit joins your ROS environment')
    p.add_argument('--worker-of-pool', action='store_true', help=argparse.SUPPRESS)
    p.set_defaults(func=_tune)


def _report_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('report', help='write the report of a study in OUT_DIR')
    p.add_argument('out_dir')
    p.add_argument('--storage')
    p.add_argument('--study', help='study name (default: from OUT_DIR/summary.json)')
    p.set_defaults(func=_report)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='lidartune', description=(
        'Black-box hyper-parameter tuning of ROS 2 LiDAR odometry nodes.'))
    parser.add_argument('--version', action='version', version=f'lidartune {__version__}')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    _simulate_parser(sub)
    _import_kitti_parser(sub)
    _augment_parser(sub)
    _evaluate_parser(sub)
    _tune_parser(sub)
    _report_parser(sub)
    for command, (module, what) in BUNDLED_NODES.items():
        p = sub.add_parser(command, help=f'run the bundled {what} odometry node')
        p.set_defaults(func=_bundled_node, node_module=module)
    return parser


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
        return args.func(args)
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
