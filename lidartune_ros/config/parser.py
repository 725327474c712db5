"""A tuner config from YAML: built strictly into the schema's sections and checked.

Every error names the offending key (``objective.metric``) and the file.
"""

import dataclasses
import importlib.util
import re
import types
import typing
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from lidartune_ros.config.schema import (
    CHOICES,
    PARAM_TYPES,
    ObjectiveConfig,
    ParamSpec,
    TargetConfig,
    TunerConfig,
    aggregate_rule,
    resolve_path,
)
from lidartune_ros.errors import ConfigError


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
        problem = spec.kind.problem(key, spec)
        if problem:
            raise ConfigError(problem)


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
    if cfg.target.launch.file:
        cfg = replace(cfg, target=_launched(cfg.target, base_dir))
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


def _launched(target: TargetConfig, base_dir: Path) -> TargetConfig:
    """``target.launch`` as the command that starts the node: ``ros2 launch ...``."""
    launch = target.launch
    if target.command:
        raise ConfigError('target.launch: give target.launch or target.command, not both')
    if not launch.params_argument:
        raise ConfigError('target.launch.params_argument: the launch argument that takes a '
                          'params file (kiss-icp, rko_lio: config_file)')
    path = resolve_path(base_dir, launch.file)
    if path.is_file():
        where = [str(path)]
    elif launch.file.count('/') == 1 and not launch.file.startswith(('.', '~')):
        where = launch.file.split('/')  # PKG/FILE, found by ros2 launch
    else:
        raise ConfigError(f'target.launch.file: no file {path}, and {launch.file!r} is not '
                          f'PKG/FILE.launch.py')
    arguments = []
    for name, value in launch.arguments.items():
        if not isinstance(value, (str, int, float, bool)):
            raise ConfigError(f'target.launch.arguments.{name}: a launch argument is a string '
                              f'or a number, got {value!r}')
        arguments.append(f'{name}:={str(value).lower() if isinstance(value, bool) else value}')
    return replace(target, command=['ros2', 'launch', *where, *arguments])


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
