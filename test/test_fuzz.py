"""Property-based fuzzing: the config loader and PointCloud2 decoding end in our error or in
success, never in another exception. ``benchmarks/fuzz.py`` runs the same tests for longer."""

import os
from collections import Counter
from types import SimpleNamespace

import numpy as np
from driver_layouts import LAYOUTS, driver_message
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lidartune_ros.config import TunerConfig, parse_config
from lidartune_ros.data import point_time, pointcloud
from lidartune_ros.errors import LidartuneError

TRIED: Counter = Counter()  # inputs tried per target, for the benchmark's closing line
FUZZ = settings(max_examples=int(os.environ.get('LIDARTUNE_FUZZ_EXAMPLES', '150')),
                deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# -- the config loader: YAML trees drawn from the schema, with wrong types and names -----
SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
ANY = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12)
KEYS = {
    'study': ['name', 'storage', 'storage_file', 'n_trials', 'sampler', 'pruner', 'workers',
              'max_consecutive_fails'],
    'target': ['node', 'mode', 'command', 'reset_service', 'input_topic', 'odom_topic',
               'startup_timeout_s'],
    'data': ['train', 'test', 'cloud_topic', 'ground_truth'],
    'objective': ['metric', 'lengths', 'aggregate', 'k', 'max_diff_ms', 'align', 'delta',
                  'delta_unit', 'multi_objective', 'min_scans_per_s', 'loop_min_overlap',
                  'loop_max_gap_m'],
    'replay': ['mode', 'rate', 'scan_timeout_s', 'window', 'max_missing_fraction',
               'max_step_m'],
    'augmentation': ['copies', 'seed', 'range_noise', 'trans_noise', 'rot_noise_deg',
                     'reverse_fraction', 'dropout'],
}
EDGES = [0, -1, 1, 2.5, 0.0, -0.5, float('inf'), -float('inf'), float('nan'), 1e300, True]
CHOICE_VALUES = st.sampled_from(['tpe', 'random', 'live', 'respawn', 'kitti', 'rpe', 'ape',
                                 'drift', 'mean', 'max', 'gmean', 'mean+k*std', 'none',
                                 'origin', 'se3', 'sim3', 'frames', 'm', 'lockstep', 'rate',
                                 '/kiss_icp_node', 'kiss icp', '/points', '', 'bags/a'])
VALUES = st.one_of(SCALARS, CHOICE_VALUES, st.lists(st.one_of(SCALARS, CHOICE_VALUES),
                                                    max_size=3), ANY)
SPEC = st.fixed_dictionaries({}, optional={
    'type': st.one_of(st.sampled_from(['float', 'int', 'bool', 'categorical']), SCALARS),
    'low': SCALARS, 'high': SCALARS, 'log': SCALARS, 'step': SCALARS,
    'choices': st.one_of(st.lists(SCALARS, max_size=3), SCALARS), 'oops': SCALARS})


@st.composite
def configs(draw) -> dict:
    """A config near the schema: known sections and keys, any values, some unknown keys."""
    data = {}
    for section, keys in KEYS.items():
        if draw(st.booleans()):
            chosen = draw(st.lists(st.sampled_from(keys), max_size=4, unique=True))
            data[section] = {k: draw(VALUES) for k in chosen}
    if draw(st.booleans()):
        data['parameters'] = draw(st.one_of(
            st.dictionaries(st.sampled_from(['a', 'mapping.voxel_size', '']), SPEC, max_size=3),
            st.just('auto'), SCALARS))
    if draw(st.booleans()):
        data[draw(st.text(max_size=6))] = draw(VALUES)  # an unknown section, most of the time
    if draw(st.booleans()):
        data.setdefault('data', {})['train'] = ['bag']  # let more inputs reach the deep checks
    return draw(st.one_of(st.just(data), ANY)) if draw(st.integers(0, 9)) == 0 else data


def _parsed_or_our_error(data, target: str) -> None:
    TRIED[target] += 1
    try:
        cfg = parse_config(data)
    except LidartuneError:
        return
    assert isinstance(cfg, TunerConfig)


@FUZZ
@given(configs())
def test_config_loader_raises_only_config_errors(data):
    _parsed_or_our_error(data, 'config')


@st.composite
def one_key(draw) -> dict:
    """One known key with a value at the edges, the rest valid: each key's own check runs."""
    section = draw(st.sampled_from(sorted(KEYS)))
    edge = st.one_of(st.sampled_from(EDGES), st.floats(allow_nan=True, allow_infinity=True),
                     VALUES)
    data = {section: {draw(st.sampled_from(KEYS[section])): draw(edge)}}
    return {**data, 'data': {**data.get('data', {}), 'train': ['bag']}}


@FUZZ
@given(one_key())
def test_each_config_key_alone_raises_only_config_errors(data):
    _parsed_or_our_error(data, 'config key')


# -- PointCloud2 decoding: random fields, offsets, counts, steps, endianness, NaNs --------
FIELD = st.builds(SimpleNamespace, name=st.sampled_from(['x', 'y', 'z', 'intensity', 'ring',
                                                         'rgb', '', *point_time.TIME_FIELDS]),
                  offset=st.integers(-4, 40), datatype=st.integers(0, 10),
                  count=st.integers(0, 3))


@st.composite
def clouds(draw) -> SimpleNamespace:
    fields = draw(st.lists(FIELD, max_size=6))
    height, width = draw(st.integers(0, 3)), draw(st.integers(0, 20))
    point_step = draw(st.integers(0, 48))
    row_step = draw(st.one_of(st.just(point_step * width), st.integers(0, 1000)))
    size = draw(st.one_of(st.just(height * row_step), st.integers(0, 3000)))
    if draw(st.booleans()):  # floats with NaN and inf where the bytes fall
        values = draw(st.lists(st.floats(width=32, allow_nan=True, allow_infinity=True),
                               min_size=size // 4, max_size=size // 4))
        data = np.array(values, dtype='<f4').tobytes().ljust(size, b'\0')
    else:
        data = draw(st.binary(min_size=size, max_size=size))
    return SimpleNamespace(fields=fields, height=height, width=width, point_step=point_step,
                           row_step=row_step, data=data, is_bigendian=draw(st.booleans()))


@st.composite
def driver_clouds(draw) -> SimpleNamespace:
    """A cloud in one of the drivers' layouts (``driver_layouts``), its bytes drawn: any
    time values, any organisation, rows padded or not."""
    layout = LAYOUTS[draw(st.sampled_from(sorted(LAYOUTS)))]
    msg = driver_message(np.zeros((0,), layout.dtype), draw(st.integers(0, 2**62)))
    height, width = draw(st.integers(1, 4)), draw(st.integers(0, 30))
    row_step = layout.point_step * width + draw(st.sampled_from([0, 0, 4, 16]))
    msg.height, msg.width, msg.row_step = height, width, row_step
    msg.data = draw(st.binary(min_size=height * row_step, max_size=height * row_step))
    return msg


@FUZZ
@given(st.one_of(clouds(), driver_clouds()))
def test_pointcloud_decoding_raises_only_our_errors(msg):
    TRIED['pointcloud'] += 1
    try:
        points = pointcloud.cloud_to_array(msg)
        stamp = int(msg.header.stamp.sec) * 10**9 if hasattr(msg, 'header') else 0
        times, why = point_time.point_times(points, stamp)
        assert len(times) in (0, len(points)) and (why == '') == (len(times) > 0)
        assert not len(times) or np.ptp(times) <= point_time.MAX_SWEEP_S
        xyz = pointcloud.xyz(points)
    except LidartuneError:
        return
    assert xyz.shape == (len(points), 3) and np.isfinite(xyz).all()
