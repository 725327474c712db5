"""The tuner config's sections: typed, with their defaults and their choices."""

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lidartune_ros.config.param_kinds import KINDS, ParamSpec
from lidartune_ros.errors import ConfigError


@dataclass(frozen=True)
class SamplerConfig:
    type: str = 'tpe'               # tpe | random | gp (needs PyTorch) | auto
    seed: int = 0
    n_startup_trials: int = 16


@dataclass(frozen=True)
class PrunerConfig:
    """``study.pruner``: a type, or a mapping with its options (``{type: patience,
    factor: 1.5}``)."""

    type: str = 'none'   # none | median | wilcoxon | successive_halving | hyperband | patience
    factor: float = 1.5  # patience: prune above factor x the best trial's value at the step
    warmup_steps: int = 0  # no pruning before this step (0: each pruner's own): a run's
    # index, or with objective.report_every the scans replayed (a run's first scans say little)


@dataclass(frozen=True)
class StudyConfig:
    name: str = 'lidartune'
    storage: str = ''               # default: sqlite:///<out>/study.db
    storage_file: str = ''          # or the URL in this file (a password kept out of configs)
    n_trials: int = 128
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    pruner: PrunerConfig = field(default_factory=PrunerConfig)
    workers: int = 1
    timeout_min: float = 0.0        # no new trial starts after this many minutes, 0 = none
    max_consecutive_fails: int = 5  # stop after this many FAILs in a row alike, 0 = never
    warm_start: list[Any] = field(default_factory=list)  # earlier studies: OUT_DIR or
    warm_start_k: int = 3           # {storage: URL, study: NAME}; their best k trials first
    reuse_interrupted_runs: bool = False  # a trial drawn again after a signal cut it short
    #                                 takes the runs it had finished (their scores, not replayed)

# The choices of the schema (metrics/, tuning/search.py and ros/network.py implement them).
KITTI_LENGTHS = (100, 200, 300, 400, 500, 600, 700, 800)  # the devkit's segment lengths [m]
ALIGNMENTS = ('none', 'origin', 'se3', 'sim3')
DELTA_UNITS = ('frames', 'm')
NETWORK_MODES = ('auto', 'loopback', 'inherit')
BAG_STORAGES = ('sqlite3', 'mcap')     # rosbag2 storage plug-ins we write and read
BAG_VERSIONS = (8, 9)                  # rosbag2 metadata versions we write
DEFAULT_BAG_VERSION = 8                # the newest Humble's and Iron's rosbag2 open


AUGMENT_MODELS = ('paper', 'smooth', 'domain', 'degenerate')


def _knob(default: Any, help: str) -> Any:
    """A dataclass field with the help text of its ``lidartune augment`` flag."""
    return field(default=default, metadata={'help': help})


@dataclass(frozen=True)
class AugmentConfig:
    """Augmentation knobs; defaults are the paper's, extras off. Each is also a flag of
    ``lidartune augment`` (``range_noise``: ``--range-noise``)."""

    copies: int = _knob(4, 'augmented copies of each bag')
    seed: int = _knob(0, 'seed of the copies\' noise')
    range_noise: float = _knob(0.025, 'm, sigma of the noise along each ray')
    trans_noise: float = _knob(0.05, 'm, sigma of the per-frame translation norm')
    rot_noise_deg: float = _knob(0.25, 'deg, sigma of the per-frame rotation angle')
    reverse_fraction: float = _knob(0.5, 'share of the copies replayed backwards')
    dropout: float = _knob(0.0, 'fraction of the points removed at random')
    erase_sectors: int = _knob(0, 'azimuth sectors erased per frame')
    erase_sector_deg: float = _knob(30.0, 'deg, width of an erased sector')
    keep_every_ring: int = _knob(1, 'beam decimation: keep the rings with ring %% k == 0')
    max_range: float = _knob(0.0, 'm, range cap, 0 = off')
    crop_along_m: float = _knob(0.0, 'keep points with |x| <= this in the LiDAR frame '
                                     '(x forward), 0 = off')
    crop_lateral_m: float = _knob(0.0, 'keep points with |y| <= this in the LiDAR frame, '
                                       '0 = off')
    imu_noise_scale: float = _knob(0.0, 'IMU white noise added, x the consumer-MEMS '
                                        'densities')
    model: str = _knob('paper', 'paper: a rigid jitter per frame; smooth: a smooth '
                                'perturbation applied at each point\'s time; domain: another '
                                'sensor per copy; degenerate: a corridor or an open road '
                                'cropped out of the scene')
    smooth_period_s: float = _knob(1.0, 'smooth: knot spacing of the perturbation [s]')

    def __post_init__(self) -> None:
        if self.model not in AUGMENT_MODELS:
            raise ConfigError(f'augmentation.model: must be one of {", ".join(AUGMENT_MODELS)}, '
                              f'got {self.model!r}')
        checks = {'copies': self.copies >= 0, 'range_noise': self.range_noise >= 0,
                  'trans_noise': self.trans_noise >= 0, 'rot_noise_deg': self.rot_noise_deg >= 0,
                  'reverse_fraction': 0 <= self.reverse_fraction <= 1,
                  'dropout': 0 <= self.dropout < 1, 'erase_sectors': self.erase_sectors >= 0,
                  'erase_sector_deg': 0 < self.erase_sector_deg <= 360,
                  'keep_every_ring': self.keep_every_ring >= 1, 'max_range': self.max_range >= 0,
                  'crop_along_m': self.crop_along_m >= 0,
                  'crop_lateral_m': self.crop_lateral_m >= 0,
                  'imu_noise_scale': self.imu_noise_scale >= 0,
                  'smooth_period_s': self.smooth_period_s > 0}
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ConfigError(f'augmentation.{bad[0]}: invalid value {getattr(self, bad[0])!r}')

    def is_reversed(self, copy: int) -> bool:
        """Copies ``0..copies-1``; the last ``round(copies * reverse_fraction)`` are reversed."""
        return copy >= self.copies - round(self.copies * self.reverse_fraction)


@dataclass(frozen=True)
class LaunchConfig:
    """The node as a launch file starts it: ``ros2 launch FILE NAME:=VALUE ...``, each
    respawned run's parameters handed over as ``params_argument:=PARAMS_FILE``."""

    file: str = ''                  # PKG/FILE.launch.py, or a path (relative: to the config)
    arguments: dict[str, Any] = field(default_factory=dict)  # scalars, as NAME:=VALUE
    params_argument: str = 'config_file'  # kiss-icp's and rko_lio's odometry.launch.py


@dataclass(frozen=True)
class TargetConfig:
    node: str = '/kiss_icp_node'
    mode: str = 'auto'              # auto (live with ~/reset, else respawn) | live | respawn
    #                                 | inprocess (target.pipeline, no ROS node)
    pipeline: str = ''              # inprocess: kiss | genz | genz_lio | rko_lio | evalio:NAME
    #                                 | module:attribute (a lidartune_ros.pipelines.Pipeline)
    command: list[str] = field(default_factory=list)
    launch: LaunchConfig = field(default_factory=LaunchConfig)  # instead of command
    reset_service: str = ''
    input_topic: str = '/points'
    odom_topic: str = '/kiss/odometry'
    startup_timeout_s: float = 30.0
    network: str = 'auto'           # auto | loopback | inherit (see network.py)


@dataclass(frozen=True)
class TfConfig:
    """Ground truth as the transform ``parent <- child`` in the bag's /tf (and /tf_static)."""

    parent: str = 'map'
    child: str = 'base_link'


@dataclass(frozen=True)
class LidarToBodyConfig:
    """body <- lidar: fixed (URDF-style ``xyz`` [m], ``rpy`` [rad]) or read from /tf_static."""

    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    tf_static: bool = False
    body_frame: str = ''            # tf_static: default the ground truth's child frame


@dataclass(frozen=True)
class GroundTruthConfig:
    topic: str = '/ground_truth'
    file: str = ''
    format: str = 'tum'             # tum | kitti
    times: str = ''
    tf: TfConfig | None = None      # instead of topic: {parent: map, child: base_link}
    lidar_to_body: LidarToBodyConfig | None = None  # ground truth of the body, not the LiDAR


@dataclass(frozen=True)
class DataConfig:
    train: list[str] = field(default_factory=list)
    test: list[str] = field(default_factory=list)
    cloud_topic: str = '/points'
    ground_truth: GroundTruthConfig = field(default_factory=GroundTruthConfig)
    cache_dir: str = ''             # scans decoded once, read as replayed; '' = OUT/cache


@dataclass(frozen=True)
class ObjectiveConfig:
    metric: str = 'kitti'           # kitti | rpe | ape | drift (no ground truth needed)
    lengths: list[float] = field(default_factory=lambda: list(KITTI_LENGTHS))
    aggregate: str = 'mean'         # mean | max | mean+k*std (k from objective.k, or mean+2*std)
    k: float = 1.0
    max_diff_ms: float = 1.0        # stamp association tolerance
    align: str = ''                 # none | origin | se3 | sim3 (''= ape: origin, rpe: none)
    delta: float = 1.0              # rpe: poses this far apart ...
    delta_unit: str = 'frames'      # ... in frames | m
    loop_min_overlap: float = 0.5   # drift: the last scan must overlap the first this much
    loop_max_gap_m: float = 5.0     # drift: ... and end this close to it (with ground truth)
    multi_objective: bool = False   # minimise (error, processing time per scan): Pareto front
    min_scans_per_s: float = 0.0    # constraint: the node must keep up with this rate, 0 = off
    report_every: int = 0           # scans between the pruner's looks inside a run, 0 = per run


@dataclass(frozen=True)
class ReplayConfig:
    mode: str = 'lockstep'          # lockstep | rate (wall-clock pacing x rate)
    rate: float = 1.0
    scan_timeout_s: float = 5.0
    window: int = 2                 # scans in flight in lockstep; 1 = strictly one at a time
    max_missing_fraction: float = 0.1
    max_step_m: float = 20.0        # a larger jump between scans is divergence
    carry: Any = 'all'              # the bag's other topics replayed too: all | none | [topics]
    clock: bool = False             # publish /clock (for nodes with use_sim_time)


@dataclass(frozen=True)
class AutoSpaceConfig:
    """``parameters: auto``: infer the space from the node, adjusted by globs."""

    enabled: bool = False
    only: list[str] = field(default_factory=list)
    exclude: list[str] = field(default_factory=list)
    full_range: bool = False        # a foreign node's declared ranges as they are, not narrowed


@dataclass(frozen=True)
class TunerConfig:
    study: StudyConfig = field(default_factory=StudyConfig)
    target: TargetConfig = field(default_factory=TargetConfig)
    parameters: dict[str, ParamSpec] = field(default_factory=dict)
    fixed: dict[str, Any] = field(default_factory=dict)
    data: DataConfig = field(default_factory=DataConfig)
    augmentation: AugmentConfig = field(default_factory=lambda: AugmentConfig(copies=0))
    objective: ObjectiveConfig = field(default_factory=ObjectiveConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    auto_space: AutoSpaceConfig = field(default_factory=lambda: AutoSpaceConfig())
    base_dir: Path = Path('.')

    def resolve(self, path: str) -> Path:
        """A path from the config (see :func:`resolve_path`)."""
        return resolve_path(self.base_dir, path)


def resolve_path(base_dir: Path, path: str) -> Path:
    """``path`` relative to the config file's directory ``base_dir``; where nothing is there
    but something is in the working directory (a config used from its installed ``share/``),
    relative to the working directory."""
    given = Path(path).expanduser()
    beside = (base_dir / given).resolve()
    if given.is_absolute() or beside.exists() or not given.exists():
        return beside
    return given.resolve()


CHOICES = {'study.sampler.type': ('tpe', 'random', 'gp', 'auto'),
           'target.mode': ('auto', 'live', 'respawn', 'inprocess'),
           'target.network': NETWORK_MODES,
           'data.ground_truth.format': ('tum', 'kitti'),
           'objective.metric': ('kitti', 'rpe', 'ape', 'drift'),
           'study.pruner.type': ('none', 'median', 'wilcoxon', 'successive_halving',
                                 'hyperband', 'patience'),
           'replay.mode': ('lockstep', 'rate'), 'objective.align': ALIGNMENTS,
           'objective.delta_unit': DELTA_UNITS}
PARAM_TYPES = tuple(KINDS)
AGGREGATE = re.compile(r'mean|max|gmean|mean\+(?P<factor>k|\d+(\.\d*)?)\*std')


def aggregate_rule(text: str, k: float = 1.0) -> tuple[str, float]:
    """``objective.aggregate`` as (``mean`` | ``max`` | ``gmean`` | ``mean+std``, the std
    factor: a number, or ``k`` for ``objective.k``)."""
    match = AGGREGATE.fullmatch(text)
    if match is None:
        raise ConfigError(f'objective.aggregate: must be mean, max, gmean or mean+k*std '
                          f'(k a number), got {text!r}')
    factor = match['factor']
    if factor is None:
        return text, 0.0
    return 'mean+std', k if factor == 'k' else float(factor)
