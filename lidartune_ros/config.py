"""The tuner config: typed sections with defaults, loaded strictly from YAML.

Every error names the offending key (``objective.metric``) and the file.
"""

import dataclasses
import importlib.util
import re
import types
import typing
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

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

# The choices of the schema (metrics/, tuning/search.py and ros/network.py implement them).
KITTI_LENGTHS = (100, 200, 300, 400, 500, 600, 700, 800)  # the devkit's segment lengths [m]
ALIGNMENTS = ('none', 'origin', 'se3', 'sim3')
DELTA_UNITS = ('frames', 'm')
NETWORK_MODES = ('auto', 'loopback', 'inherit')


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
class TargetConfig:
    node: str = '/kiss_icp_node'
    mode: str = 'live'              # live | respawn | inprocess (target.pipeline, no ROS node)
    pipeline: str = ''              # inprocess: kiss | genz | genz_lio | rko_lio | evalio:NAME
    #                                 | module:attribute (a lidartune_ros.pipelines.Pipeline)
    command: list[str] = field(default_factory=list)
    reset_service: str = ''
    input_topic: str = '/points'
    odom_topic: str = '/kiss/odometry'
    startup_timeout_s: float = 30.0
    network: str = 'auto'           # auto | loopback | inherit (see network.py)


@dataclass(frozen=True)
class ParamSpec:
    type: str                       # float | int | bool | categorical
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = None
    choices: list[Any] = field(default_factory=list)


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
        """A path from the config, relative to the config file's directory."""
        return (self.base_dir / Path(path).expanduser()).resolve()


CHOICES = {'study.sampler.type': ('tpe', 'random', 'gp', 'auto'),
           'target.mode': ('live', 'respawn', 'inprocess'),
           'target.network': NETWORK_MODES,
           'data.ground_truth.format': ('tum', 'kitti'),
           'objective.metric': ('kitti', 'rpe', 'ape', 'drift'),
           'study.pruner.type': ('none', 'median', 'wilcoxon', 'successive_halving',
                                 'hyperband', 'patience'),
           'replay.mode': ('lockstep', 'rate'), 'objective.align': ALIGNMENTS,
           'objective.delta_unit': DELTA_UNITS}
PARAM_TYPES = ('float', 'int', 'bool', 'categorical')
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


def _convert(value: Any, hint: Any, key: str) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [h for h in typing.get_args(hint) if h is not type(None)]
        return None if value is None else _convert(value, options[0], key)
    if dataclasses.is_dataclass(hint):
        if isinstance(value, str) and 'type' in hint.__dataclass_fields__:
            value = {'type': value}  # `pruner: median` for `pruner: {type: median}`
        return _build(hint, value, key)
    if origin is list:
        if not isinstance(value, list):
            raise ConfigError(f'{key}: expected a list, got {value!r}')
        (item,) = typing.get_args(hint)
        return [_convert(v, item, f'{key}[{i}]') for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f'{key}: expected a mapping, got {value!r}')
        _, item = typing.get_args(hint)
        return {str(k): _convert(v, item, f'{key}.{k}') for k, v in value.items()}
    if hint is Any:
        return value
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if hint is bool and not isinstance(value, bool) or \
            hint in (int, str) and (not isinstance(value, hint) or isinstance(value, bool)):
        raise ConfigError(f'{key}: expected {hint.__name__}, got {value!r}')
    if hint is float:
        raise ConfigError(f'{key}: expected a number, got {value!r}')
    return value


def _build(cls: type, data: Any, prefix: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f'{prefix or "config"}: expected a mapping, got {data!r}')
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.name != 'base_dir'}
    unknown = sorted(set(data) - names)
    if unknown:
        where = f'{prefix}.' if prefix else ''
        raise ConfigError(f'{where}{unknown[0]}: unknown key (known: {", ".join(sorted(names))})')
    kwargs = {}
    for name, value in data.items():
        key = f'{prefix}.{name}' if prefix else name
        kwargs[name] = _convert(value, hints[name], key)
        if key in CHOICES and kwargs[name] not in CHOICES[key]:
            raise ConfigError(f'{key}: must be one of {", ".join(CHOICES[key])}, '
                              f'got {kwargs[name]!r}')
    try:
        return cls(**kwargs)
    except ConfigError as err:
        raise ConfigError(f'{prefix}: {err}' if prefix and not str(err).startswith(prefix)
                          else str(err)) from None
    except TypeError as err:
        raise ConfigError(f'{prefix or "config"}: {err}') from None


# ROS 2 names: tokens of letters, digits and underscores, not starting with a digit
_TOKEN = r'[A-Za-z_][A-Za-z0-9_]*'
ROS_NAME = re.compile(rf'(/|~/)?{_TOKEN}(/{_TOKEN})*')
NAMES = ('target.node', 'target.input_topic', 'target.odom_topic', 'target.reset_service',
         'data.cloud_topic', 'data.ground_truth.topic')
POSITIVE = ('replay.rate', 'replay.scan_timeout_s', 'replay.max_step_m',
            'target.startup_timeout_s', 'objective.max_diff_ms')


def _value(cfg: 'TunerConfig', key: str) -> Any:
    value: Any = cfg
    for part in key.split('.'):
        value = getattr(value, part)
    return value


def check_values(cfg: 'TunerConfig') -> None:
    """Names that ROS accepts, numbers in their ranges: one ConfigError naming the key."""
    for key in NAMES:
        name = _value(cfg, key)
        if name and not ROS_NAME.fullmatch(name):
            raise ConfigError(f'{key}: {name!r} is not a valid ROS name (letters, digits and '
                              f'_ between slashes, not starting with a digit)')
    for key in POSITIVE:
        if not _value(cfg, key) > 0:  # NaN fails too
            raise ConfigError(f'{key}: must be > 0, got {_value(cfg, key):g}')
    carry = cfg.replay.carry
    if carry not in ('all', 'none') and not (
            isinstance(carry, list) and all(isinstance(t, str) and ROS_NAME.fullmatch(t)
                                            and t.startswith('/') for t in carry)):
        raise ConfigError(f'replay.carry: must be all, none or a list of topics '
                          f'(/imu, /tf_static, ...), got {carry!r}')
    if not 0 <= cfg.replay.max_missing_fraction <= 1:
        raise ConfigError(f'replay.max_missing_fraction: must be in [0, 1], got '
                          f'{cfg.replay.max_missing_fraction:g}')
    lengths = cfg.objective.lengths
    if not lengths:
        raise ConfigError('objective.lengths: at least one segment length [m] is needed')
    if not all(length > 0 for length in lengths):
        raise ConfigError(f'objective.lengths: segment lengths must be > 0 m, got {lengths}')


def check_space(parameters: dict[str, ParamSpec]) -> None:
    """Validate the search space declaration itself (types, bounds)."""
    for name, spec in parameters.items():
        key = f'parameters.{name}'
        if spec.type not in PARAM_TYPES:
            raise ConfigError(f'{key}.type: must be one of {", ".join(PARAM_TYPES)}, '
                              f'got {spec.type!r}')
        if spec.type in ('float', 'int'):
            if spec.low is None or spec.high is None:
                raise ConfigError(f'{key}: {spec.type} parameters need low and high')
            if spec.low > spec.high:
                raise ConfigError(f'{key}: low {spec.low} > high {spec.high}')
            if spec.log and spec.low <= 0:
                raise ConfigError(f'{key}: log scale needs low > 0, got {spec.low}')
            if spec.step is not None and not spec.step > 0:
                raise ConfigError(f'{key}.step: must be > 0, got {spec.step:g}')
            if spec.step is not None and spec.log:
                raise ConfigError(f'{key}: log and step cannot be combined (Optuna samples '
                                  f'a log scale continuously); drop one')
        if spec.type == 'categorical' and not spec.choices:
            raise ConfigError(f'{key}.choices: categorical parameters need choices')


def _checked_objective(obj: ObjectiveConfig) -> ObjectiveConfig:
    """The objective with its alignment resolved (APE: origin, else none), checked."""
    if obj.metric in ('kitti', 'drift') and obj.align not in ('', 'none'):
        raise ConfigError(f'objective.align: {obj.metric} scores relative motion, alignment '
                          f'does not apply (use rpe or ape, or align: none)')
    if not 0 < obj.delta < float('inf') or (obj.delta_unit == 'frames'
                                              and not obj.delta.is_integer()):
        raise ConfigError(f'objective.delta: must be > 0 (a whole number of frames with '
                          f'delta_unit: frames), got {obj.delta:g}')
    default = 'origin' if obj.metric == 'ape' else 'none'
    return replace(obj, align=obj.align or default)


def _check_pipeline(target: TargetConfig) -> None:
    """``target.pipeline`` is given exactly when ``target.mode`` is ``inprocess`` (what it
    names is imported when the study starts: ``lidartune_ros.pipelines.pipeline_for``)."""
    if target.mode != 'inprocess' and target.pipeline:
        raise ConfigError(f'target.pipeline: only for target.mode: inprocess (got mode '
                          f'{target.mode}); drop it, or set target.mode: inprocess')
    if target.mode == 'inprocess' and not target.pipeline:
        raise ConfigError('target.pipeline: target.mode inprocess needs the pipeline to run: '
                          'kiss, genz, genz_lio, rko_lio, evalio:NAME or module:attribute')


def parse_config(data: Any, base_dir: Path = Path('.')) -> TunerConfig:
    if isinstance(data, dict) and data.get('parameters') == 'auto':
        data = {k: v for k, v in data.items() if k != 'parameters'}
        data['auto_space'] = {**(data.get('auto_space') or {}), 'enabled': True}
    cfg = _build(TunerConfig, data, '')
    check_space(cfg.parameters)
    check_values(cfg)
    if cfg.study.n_trials < 1:
        raise ConfigError(f'study.n_trials: must be >= 1, got {cfg.study.n_trials}')
    if cfg.study.max_consecutive_fails < 0:
        raise ConfigError(f'study.max_consecutive_fails: must be >= 0 (0 = never stop), '
                          f'got {cfg.study.max_consecutive_fails}')
    if not cfg.study.timeout_min >= 0 or cfg.study.timeout_min == float('inf'):
        raise ConfigError(f'study.timeout_min: must be a number of minutes >= 0 (0: no '
                          f'timeout), got {cfg.study.timeout_min}')
    if cfg.study.workers < 1:
        raise ConfigError(f'study.workers: must be >= 1, got {cfg.study.workers}')
    if cfg.objective.report_every < 0:
        raise ConfigError(f'objective.report_every: must be >= 0 scans (0 = once per run), '
                          f'got {cfg.objective.report_every}')
    if not cfg.study.pruner.factor >= 1:
        raise ConfigError(f'study.pruner.factor: must be >= 1 (prune above this many times '
                          f'the best trial at the same step), got {cfg.study.pruner.factor:g}')
    if cfg.study.pruner.warmup_steps < 0:
        raise ConfigError(f'study.pruner.warmup_steps: must be >= 0 (0 = prune from the first '
                          f'step), got {cfg.study.pruner.warmup_steps}')
    if cfg.study.warm_start_k < 1:
        raise ConfigError(f'study.warm_start_k: must be >= 1, got {cfg.study.warm_start_k}')
    for i, source in enumerate(cfg.study.warm_start):
        if not (isinstance(source, str) and source or isinstance(source, dict)
                and sorted(source) == ['storage', 'study']
                and all(isinstance(v, str) and v for v in source.values())):
            raise ConfigError(f'study.warm_start[{i}]: an earlier run\'s output directory or '
                              f'{{storage: URL, study: NAME}}, got {source!r}')
    if cfg.study.sampler.type == 'gp' and importlib.util.find_spec('torch') is None:
        raise ConfigError("study.sampler.type: gp (Optuna's GPSampler) needs PyTorch: "
                          "pip install 'lidartune_ros[gp]' (or torch), or use tpe or auto")
    if cfg.replay.window < 1:
        raise ConfigError(f'replay.window: must be >= 1, got {cfg.replay.window}')
    if cfg.target.mode == 'respawn' and not cfg.target.command:
        raise ConfigError('target.command: respawn mode needs the command that starts the node')
    _check_pipeline(cfg.target)
    if not cfg.data.train:
        raise ConfigError('data.train: at least one training sequence is needed')
    aggregate_rule(cfg.objective.aggregate)
    cfg = replace(cfg, objective=_checked_objective(cfg.objective))
    mount = cfg.data.ground_truth.lidar_to_body
    if mount is not None and (len(mount.xyz) != 3 or len(mount.rpy) != 3):
        raise ConfigError('data.ground_truth.lidar_to_body: xyz and rpy need 3 numbers each')
    if cfg.objective.multi_objective and cfg.study.pruner.type != 'none':
        raise ConfigError('study.pruner: Optuna cannot prune multi-objective studies; '
                          'set study.pruner: none or objective.multi_objective: false')
    return dataclasses.replace(cfg, base_dir=base_dir)


def load_config(path: Path | str) -> TunerConfig:
    """Read and validate a tuner config file."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as err:
        raise ConfigError(f'{path}: {err.strerror}') from None
    except UnicodeDecodeError as err:
        raise ConfigError(f'{path}: not UTF-8 text (byte 0x{err.object[err.start]:02x} at '
                          f'offset {err.start}): save the file as UTF-8') from None
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' line {mark.line + 1}' if mark else ''
        raise ConfigError(f'{path}:{where} YAML syntax error: '
                          f'{getattr(err, "problem", None) or err}') from None
    try:
        _check_size(data)
        return parse_config(data, path.parent.resolve())
    except ConfigError as err:
        raise ConfigError(f'{path}: {err}') from None


MAX_VALUES = 100_000  # a config's values once YAML aliases are expanded (configs are small)


def _check_size(data: Any) -> None:
    """Refuse a document whose aliases expand to more than ``MAX_VALUES`` values (a YAML
    "billion laughs"): the study definition and the report would expand them in memory."""
    budget, todo = MAX_VALUES, [data]
    while todo:
        value = todo.pop()
        budget -= 1
        if budget < 0:
            raise ConfigError(f'more than {MAX_VALUES} values once its YAML aliases are '
                              f'expanded: write the values out, or use fewer nested aliases')
        if isinstance(value, dict):
            todo += [*value.keys(), *value.values()]
        elif isinstance(value, list):
            todo += value
