"""The ``lidartune`` command line: a parser per command (their bodies are in :mod:`.cli`)."""

import argparse
from dataclasses import fields

from lidartune_ros import __version__
from lidartune_ros.config.schema import (
    AUGMENT_MODELS,
    BAG_STORAGES,
    BAG_VERSIONS,
    CHOICES,
    DEFAULT_BAG_VERSION,
    NETWORK_MODES,
    AugmentConfig,
)


def _bag_output_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of a command that writes bags: storage plug-in and metadata version."""
    p.add_argument('--storage', choices=BAG_STORAGES, default='sqlite3',
                   help='rosbag2 storage plug-in')
    p.add_argument('--bag-version', type=int, choices=BAG_VERSIONS, default=DEFAULT_BAG_VERSION,
                   help='rosbag2 metadata version: 8 opens in Humble, Iron and Jazzy; 9 only '
                        'in Jazzy and newer')


def _lengths(text: str) -> list[float]:
    """``--lengths 100,200,300``: segment lengths [m]."""
    try:
        return [float(v) for v in text.split(',')]
    except ValueError:
        raise argparse.ArgumentTypeError(f'segment lengths in metres, comma-separated '
                                         f'(100,200,300), got {text!r}') from None


def _mount(text: str) -> list[float]:
    """``--imu-mount 0.1,0,0.05,0,0,90``: offset [m] and roll, pitch, yaw [deg]."""
    try:
        values = [float(v) for v in text.split(',')]
    except ValueError:
        values = []
    if len(values) != 6:
        raise argparse.ArgumentTypeError(f'six numbers X,Y,Z,ROLL,PITCH,YAW (m, deg), got '
                                         f'{text!r}')
    return values


class _Help(argparse.HelpFormatter):
    """Each flag's default after its help, unless the help tells it or there is none
    (argparse's ArgumentDefaultsHelpFormatter prints None and False too)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ''
        if action.option_strings and action.default not in (None, False, [], argparse.SUPPRESS) \
                and 'default' not in text:
            text += ' (default: %(default)s)'
        return text


def _command(sub: argparse._SubParsersAction, name: str, what: str) -> argparse.ArgumentParser:
    return sub.add_parser(name, help=what, description=what, formatter_class=_Help)


BUNDLED_NODES = {  # command: (module under lidartune_ros.ros.nodes, what it runs)
    'kiss-icp-node': ('kiss_icp', 'KISS-ICP'), 'genz-icp-node': ('genz_icp', 'GenZ-ICP'),
    'rko-lio-node': ('rko_lio', 'RKO-LIO (LiDAR-inertial)'),
    'genz-lio-node': ('genz_lio', 'GenZ-LIO (LiDAR-inertial)'),
    'evalio-node': ('evalio', 'evalio (any of its pipelines: -p pipeline:=NAME)'),
}



def _simulate_parser(sub: argparse._SubParsersAction) -> None:
    p = _command(sub, 'simulate', 'write a synthetic LiDAR sequence as a rosbag2')
    p.add_argument('out', help='the bag folder to write (must not exist)')
    p.add_argument('--sensor', choices=['vlp16', 'hdl64', 'os1-128'], default='vlp16',
                   help='the spinning LiDAR simulated')
    p.add_argument('--scene', choices=['urban', 'forest', 'highway', 'corridor'],
                   default='urban', help='the world it drives through')
    p.add_argument('--frames', type=int, default=100, help='sweeps, at 10 Hz')
    p.add_argument('--trajectory', help='KITTI poses file to drive along')
    p.add_argument('--start', type=int, default=0, help='first KITTI frame')
    p.add_argument('--seed', type=int, default=0, help='the scene\'s and the noise\'s')
    _bag_output_arguments(p)
    p.add_argument('--motion', choices=['car', 'handheld'], default='car',
                   help='a car on the terrain, or a walker\'s 6-DoF gait')
    p.add_argument('--from-rest-s', type=float, metavar='S',
                   help='the car starts standing and reaches its speed in S seconds; 0: at '
                        'speed from the first sweep (default: 2)')
    p.add_argument('--imu-rate', type=float, default=0.0, metavar='HZ',
                   help='also write /imu at this rate (angular velocity and specific force '
                        'of the motion, noise of --imu-model) and the LiDAR-IMU mount on '
                        '/tf_static; 0 = no IMU (default)')
    p.add_argument('--imu-mount', type=_mount, metavar='X,Y,Z,ROLL,PITCH,YAW',
                   help='the IMU\'s pose on the LiDAR: offset [m] and rotation [deg, '
                        'extrinsic x-y-z], on /tf_static as lidar <- imu (default: '
                        '0,0,0,0,0,0)')
    p.add_argument('--imu-model', choices=['consumer-mems', 'industrial-mems'],
                   default='consumer-mems', help='IMU noise densities')


def _import_kitti_parser(sub: argparse._SubParsersAction) -> None:
    p = _command(sub, 'import-kitti', 'KITTI odometry sequence -> rosbag2')
    p.add_argument('seq_dir', help='a sequence\'s folder of the KITTI odometry set (velodyne/, '
                                   'times.txt)')
    p.add_argument('out', help='the bag folder to write (must not exist)')
    p.add_argument('--poses', help='KITTI poses file (camera frame)')
    p.add_argument('--timestamps', choices=['none', 'azimuth'], default='none',
                   help='per-point time: none (the scans as shipped; nodes register them '
                        'without deskew) or azimuth (t from each point\'s azimuth over the '
                        '0.1 s HDL-64E sweep, so data.deskew can be tuned; default: none)')
    _bag_output_arguments(p)


def _augment_parser(sub: argparse._SubParsersAction) -> None:
    p = _command(sub, 'augment', 'write augmented copies of a bag')
    p.add_argument('in_bag', help='the bag to copy (scans and ground truth)')
    p.add_argument('out_dir', help='the folder the copies are written into')
    for knob in fields(AugmentConfig):  # the config's knobs, its defaults and help
        p.add_argument('--' + knob.name.replace('_', '-'), type=type(knob.default),
                       default=knob.default, help=knob.metadata['help'],
                       **({'choices': AUGMENT_MODELS} if knob.name == 'model' else {}))
    p.add_argument('--cloud-topic', default='/points', help='the scans\' topic in IN_BAG')
    p.add_argument('--gt-topic', default='/ground_truth',
                   help='the ground truth\'s topic in IN_BAG')
    _bag_output_arguments(p)


def _evaluate_parser(sub: argparse._SubParsersAction) -> None:
    p = _command(sub, 'evaluate', 'score an estimated trajectory against ground truth')
    p.add_argument('--gt', required=True,
                   help='the ground truth: a bag (its --gt-topic), a TUM or a KITTI file')
    p.add_argument('--est', required=True,
                   help='the estimate: a bag (its --est-topic), a TUM or a KITTI file')
    p.add_argument('--metric', choices=CHOICES['objective.metric'], default='kitti',
                   help='drift: --gt is the bag of a closed loop (first and last scans)')
    p.add_argument('--cloud-topic', default='/points', help='drift: the scans in --gt')
    p.add_argument('--lengths', type=_lengths,
                   help='KITTI segment lengths, e.g. 100,200,300 (default: the devkit\'s, '
                        '100..800 m)')
    p.add_argument('--json', action='store_true', help='print the result as JSON')
    p.add_argument('--gt-topic', default='/ground_truth',
                   help='the ground truth\'s topic when --gt is a bag')
    p.add_argument('--est-topic', default='/kiss/odometry',
                   help='the odometry\'s topic when --est is a bag (default: '
                        '/kiss/odometry, the bundled KISS-ICP node\'s)')
    p.add_argument('--gt-times', help='a KITTI --gt file\'s times.txt (KITTI poses carry none)')
    p.add_argument('--est-times', help='a KITTI --est file\'s times.txt')
    p.add_argument('--max-diff-ms', type=float, default=1.0,
                   help='poses of --gt and --est this close in time are matched')
    p.add_argument('--align', nargs='?', const='se3', choices=['none', 'origin', 'se3', 'sim3'],
                   help='rpe/ape: align the estimate first: none, origin (first poses equal; '
                        'the APE default), se3 or sim3 (Umeyama); --align alone: se3')
    p.add_argument('--correct-scale', action='store_true', help='rpe/ape: --align sim3')
    p.add_argument('--delta', type=float, default=1.0, help='rpe: poses this far apart')
    p.add_argument('--delta-unit', choices=['frames', 'm'], default='frames',
                   help='rpe: the unit of --delta')


def _tune_parser(sub: argparse._SubParsersAction) -> None:
    p = _command(sub, 'tune', 'tune an odometry node (see README: config)')
    p.add_argument('config', nargs='?', help='the study\'s YAML (docs/config.md); none with '
                                             '--auto')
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
    p.add_argument('--input-topic', default='/points',
                   help='--auto: the topic the node takes its scans on')
    p.add_argument('--odom-topic', default='/kiss/odometry',
                   help='--auto: the topic the node publishes its odometry on')
    p.add_argument('--n-trials', type=int,
                   help='trials the study holds when done (study.n_trials)')
    p.add_argument('--timeout-min', type=float, metavar='M',
                   help='start no new trial after M minutes; the running one finishes, the '
                        'outputs are written, exit 0; rerun to resume (study.timeout_min)')
    p.add_argument('--storage', help='study storage URL (also: $LIDARTUNE_STORAGE, '
                                      'study.storage_file)')
    p.add_argument('--study', help='the study\'s name (study.name)')
    p.add_argument('--out', default='out', help='the outputs\' folder (study.db, report.html, '
                                                '...)')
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


def _report_parser(sub: argparse._SubParsersAction) -> None:
    p = _command(sub, 'report', 'write the report of a study in OUT_DIR')
    p.add_argument('out_dir', help='the --out of the tune')
    p.add_argument('--storage', help='the study storage URL, when not OUT_DIR/study.db (also: '
                                     '$LIDARTUNE_STORAGE)')
    p.add_argument('--study', help='study name (default: from OUT_DIR/summary.json)')


def build_parser() -> argparse.ArgumentParser:
    """``lidartune``'s parser: ``args.command`` names the command."""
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
    for command, (_, what) in BUNDLED_NODES.items():
        _command(sub, command, f'run the bundled {what} odometry node')
    return parser
