"""What every bundled node promises, run over each of them through real ROS services."""

from dataclasses import dataclass, replace

import numpy as np
import numpy.lib.recfunctions as rfn
import pytest

from lidartune_ros.config import ObjectiveConfig, ReplayConfig, TargetConfig, TunerConfig
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import NodeError
from lidartune_ros.pipelines import pipeline_for
from lidartune_ros.pipelines.target import InProcessTarget
from lidartune_ros.ros.environment import ros_environment
from lidartune_ros.ros.replay import LockstepPlayer
from lidartune_ros.ros.target import Target
from lidartune_ros.tuning.evaluator import Evaluator
from lidartune_ros.tuning.space import infer_space


@dataclass(frozen=True)
class Bundled:
    """A bundled node, and the names it gives the parameters the contract exercises."""

    command: list[str]
    odom_topic: str
    knob: str = 'mapping.voxel_size'  # set to values[0] twice, then values[1]
    options: tuple[str, ...] = ('-p', 'data.deskew:=true', '-p',
                                'registration.max_num_threads:=1')
    deskew: str = 'data.deskew'  # '' for a node that always deskews, or never
    inertial: bool = False       # fed the IMU of ``imu_seq``
    values: tuple = (1.0, 0.4)
    node: str = ''               # its ROS name when not the key's
    rate: float = 2.0            # of the paced replay: the node must keep up (queue depth 10)
    resets: bool = True          # a reset gives a fresh pipeline (GenZ-ICP: not in-process)
    pipeline: str = ''           # its pipeline for target.mode inprocess
    dense: bool = False          # fed every point (LOAM's and FORM's features: a sparse
    #                              sweep kills them), else every 8th (conftest.sparse)


# paced at real time: evalio's pipelines fell behind 2x with both cores busy
def _evalio(pipeline: str, knob: str, values: tuple, *options: str,
            rate: float = 1.0, inertial: bool = False, dense: bool = False) -> Bundled:
    return Bundled(['lidartune', 'evalio-node'], '/evalio/odometry', knob,
                   ('-p', f'pipeline:={pipeline}', '-r', 'imu_topic:=/imu', *options), '',
                   inertial, values, '/evalio_node', rate, resets=pipeline != 'genz',
                   pipeline=f'evalio:{pipeline}', dense=dense)


NODES = {
    'kiss_icp_node': Bundled(['lidartune', 'kiss-icp-node'], '/kiss/odometry',
                             pipeline='kiss'),
    'genz_icp_node': Bundled(['lidartune', 'genz-icp-node'], '/genz/odometry',
                             options=('-p', 'data.deskew:=true'), resets=False,
                             pipeline='genz'),
    'rko_lio_node': Bundled(['lidartune', 'rko-lio-node'], '/rko_lio/odometry', 'voxel_size',
                            ('-p', 'deskew:=true', '-p', 'max_num_threads:=1',
                             '-r', 'imu_topic:=/imu'), 'deskew', True, pipeline='rko_lio'),
    'genz_lio_node': Bundled(['lidartune', 'genz-lio-node'], '/genz_lio/odometry',
                             options=('-r', 'imu_topic:=/imu'), deskew='', inertial=True,
                             pipeline='genz_lio'),
    'evalio kiss': _evalio('kiss', 'voxel_size', (1.0, 0.4), '-p', 'max_num_threads:=1'),
    'evalio loam': _evalio('loam', 'max_planar_feats_per_sector', (50, 10), dense=True),
    'evalio mad': _evalio('mad', 'b_max', (0.2, 0.4), '-p', 'num_threads:=1',
                          '-p', 'realtime:=false'),  # else it cuts work by the wall clock
    'evalio ct': _evalio('ct', 'init_voxel_size', (0.2, 0.5),  # the first 20 scans' voxel
                         '-p', 'ls_num_threads:=1',  # Ceres with more: not reproducible
                         rate=0.2),  # ~0.6 s a scan on one thread, 2 s beside other tests
    'evalio genz': _evalio('genz', 'voxel_size', (1.0, 0.4)),
    'evalio form': _evalio('form', 'max_dist_matching', (1.0, 0.4), '-p', 'num_threads:=1',
                           rate=1.0, dense=True),
    'evalio liosam': _evalio('liosam', 'odometrySurfLeafSize', (0.4, 0.8),
                             '-p', 'numberOfCores:=1', inertial=True),
    'evalio dlio': _evalio('dlio', 'vf_res', (0.25, 0.6), '-p', 'imu_calibrate:=false',
                           '-p', 'calibrate_accel:=false', '-p', 'calibrate_gyro:=false',
                           inertial=True),  # its calibration wants 3 s at rest first
}


def _without_usable_times(seq: Sequence, how: str) -> Sequence:
    """The first scans of ``seq`` with no, constant, NaN or zero per-point time."""
    clouds = []
    for cloud in seq.clouds[:6]:
        if how == 'no field':
            cloud = rfn.drop_fields(cloud, ['t'], usemask=False)
        else:
            cloud = cloud.copy()
            cloud['t'] = {'constant': -0.05, 'NaN': np.nan, 'zero': 0.0}[how]
        clouds.append(cloud)
    return replace(seq, name=f'{seq.name}_{how}', stamps_ns=seq.stamps_ns[:6],
                   clouds=tuple(clouds), gt=None)


FAST = ('kiss_icp_node', 'rko_lio_node', 'evalio kiss')  # the others in the full suite


@pytest.fixture(params=[name if name in FAST else pytest.param(name, marks=pytest.mark.slow)
                        for name in sorted(NODES)], scope='module')
def node(request, ros_node, tmp_path_factory, seq_of):
    """A bundled node (deskewing where it can choose), its work directory (node.log) and
    its spec."""
    spec = NODES[request.param]
    work = tmp_path_factory.mktemp(request.param.replace(' ', '_'))
    target = Target(ros_node, TargetConfig(
        node=spec.node or f'/{request.param}', odom_topic=spec.odom_topic,
        command=[*spec.command, '--ros-args', '-r', 'pointcloud_topic:=/points',
                 *spec.options]), ros_environment(), work)
    target.start()
    player = LockstepPlayer(ros_node, '/points', spec.odom_topic, scan_timeout_s=10.0)
    # until the node's odometry publisher has discovered us (an answer sent before is lost)
    player.play(_first(seq_of(spec), 2), alive=target.alive)
    target.reset()
    yield target, player, work, spec
    target.stop()


@pytest.fixture(scope='module')
def seq_of(small_seq, dense_seq, imu_seq):
    return lambda spec: imu_seq if spec.inertial else dense_seq if spec.dense else small_seq


def test_clouds_without_usable_time_are_registered_without_deskew(node, seq_of):
    target, player, work, spec = node
    if spec.deskew:
        assert target.get([spec.deskew])[spec.deskew] is True
    for how in ('no field', 'constant', 'NaN', 'zero'):
        seq = _without_usable_times(seq_of(spec), how)
        target.reset()
        result = player.play(seq, alive=target.alive, window=2)
        assert target.alive(), f'{how}: the node died'
        assert result.n_missing == 0, how
        assert np.array_equal(result.trajectory.stamps_ns, seq.stamps_ns), how
        assert np.isfinite(result.trajectory.poses).all(), how
    log = (work / 'node.log').read_text()
    assert log.count('registering without deskew') == 1, log  # one warning per node


def _first(seq: Sequence, n: int) -> Sequence:
    return replace(seq, name=f'{seq.name}_{n}', stamps_ns=seq.stamps_ns[:n],
                   clouds=tuple(seq.clouds[:n]),
                   gt=Trajectory(seq.gt.stamps_ns[:n], seq.gt.poses[:n]))


REPLAYS = {'lockstep window 1': ReplayConfig(window=1),
           'lockstep window 2': ReplayConfig(window=2),
           'rate': ReplayConfig(mode='rate', rate=2.0)}


@pytest.mark.slow
@pytest.mark.parametrize('mode', ['live', 'respawn'])
def test_every_mode_and_player_applies_the_values_on_a_clean_node(node, mode, seq_of,
                                                                 request):
    """Each bundled node x target mode x player: the values are the node's, the players agree;
    and with the first player, the same values again give the same poses (the map was
    cleared: a reset or a respawn, whatever the player), another value differs."""
    target, player, _, spec = node
    if not spec.resets and mode == 'live':
        request.applymarker(pytest.mark.xfail(strict=True, reason=(
            'GenZ-ICP (its wheel, and evalio\'s build of it) keeps state across pipeline '
            'instances in one process: a reset gives other poses for the same values '
            '(deterministically); tune GenZ-ICP in respawn mode')))
    seq = _first(seq_of(spec), 12)
    base = TunerConfig(target=replace(target.cfg, mode=mode),
                       objective=ObjectiveConfig(metric='rpe'))
    runs = {}
    for name, replay_cfg in REPLAYS.items():
        if replay_cfg.mode == 'rate':
            replay_cfg = replace(replay_cfg, rate=spec.rate)
        evaluator = Evaluator(replace(base, replay=replay_cfg), target, player)
        again_and_other = spec.values if name == 'lockstep window 1' else ()
        for value in (spec.values[0], *again_and_other):
            evaluator.prepare({spec.knob: value})
            assert target.get([spec.knob])[spec.knob] == value, name
            played = evaluator.replay(seq)
            assert played.n_missing == 0 and target.alive(), name
            runs.setdefault(name, []).append(played.trajectory.poses)
    first, again, other = runs['lockstep window 1']
    np.testing.assert_allclose(again, first, atol=1e-6, err_msg='not reset')
    assert np.abs(other - first).max() > 1e-4, f'{spec.knob} not applied'
    for name in REPLAYS:  # lockstep with 1 or 2 in flight and paced replay: the same poses
        np.testing.assert_allclose(runs[name][0], runs['lockstep window 1'][0], atol=1e-6,
                                   err_msg=name)


def test_in_process_the_pipeline_gives_the_nodes_trajectory(node, seq_of, request):
    """``target.mode: inprocess`` runs what the node runs: its parameters under the same
    names, and the node's values on the same scans give the node's poses (measured: a gap of
    0 m for every pipeline but GenZ-ICP's two builds, FORM's 3e-15 m)."""
    target, player, _, spec = node
    if not spec.resets:
        request.applymarker(pytest.mark.xfail(strict=True, reason=(
            'GenZ-ICP keeps state across pipeline instances in one process: a fresh one '
            'in another process gives other poses (2-8 cm over 12 scans)')))
    seq = _first(seq_of(spec), 12)
    ours = InProcessTarget(pipeline_for(spec.pipeline))
    described = target.describe()
    assert set(ours.describe()) <= set(described)
    values = target.get(list(ours.describe()))
    target.reset()
    theirs = player.play(seq, alive=target.alive, window=1).trajectory
    ours.start(values)
    mine = ours.play(seq).trajectory
    assert np.array_equal(mine.stamps_ns, theirs.stamps_ns)
    gap = np.abs(mine.positions - theirs.positions).max()
    assert gap < 1e-9, gap


def test_the_knob_is_declared_ranged_and_a_value_outside_is_refused(node):
    target, _, _, spec = node
    info = target.describe()[spec.knob]
    assert info.low is not None and info.low < spec.values[0] <= info.high, info
    with pytest.raises(NodeError, match='rejected'):
        target.set({spec.knob: type(spec.values[0])(info.high * 2 + 1)})
    assert target.get([spec.knob])[spec.knob] == info.value  # unchanged


def test_every_parameter_is_described_and_auto_takes_the_curated_space(node):
    """Each parameter under its own name, the read-only ones too (``pipeline`` decides
    evalio_node's space), and ``--auto`` takes the space shipped for the node."""
    target, _, _, _ = node
    info = target.describe()
    listed = target._call(target.params.list_parameters(), 'list_parameters').result.names
    assert sorted(info) == sorted(listed)
    assert all(name == p.name for name, p in info.items())
    _, how = infer_space(info, node_name=target.name)
    assert how and all(h.startswith('curated (config/spaces/') for h in how.values()), how


EDGE_VALUES = {'double': [0.0, -1.0, float('nan'), float('inf'), -float('inf'), 1e308, 1e-308],
               'integer': [0, -1, 2**63 - 1, -2**63], 'bool': [True, False]}


def test_every_parameter_at_its_edges_is_refused_or_taken_and_the_node_lives(node, seq_of):
    """0, negative, NaN, inf and the type's extremes for each ranged parameter (what a space
    may search): refused with a reason, or taken; after each the node resets and registers
    scans."""
    target, player, _, spec = node
    info = {n: p for n, p in target.describe().items() if not p.read_only
            and p.type in EDGE_VALUES and p.low is not None}
    defaults = {n: p.value for n, p in info.items()}
    seq = _first(seq_of(spec), 2)
    try:
        for name, param in info.items():
            for value in EDGE_VALUES[param.type]:
                try:
                    target.set({name: value})
                except NodeError as err:
                    assert 'rejected' in str(err), err
                    continue
                target.reset()
                played = player.play(seq, alive=target.alive, window=1)
                assert target.alive(), f'{name} = {value}: the node died'
                assert len(played.trajectory) + played.n_missing == len(seq), (name, value)
                target.set({name: defaults[name]})
    finally:
        target.set(defaults)
        target.reset()
