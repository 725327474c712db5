"""What every bundled node promises, run over each of them through real ROS services."""

import numpy as np
import numpy.lib.recfunctions as rfn
import pytest

from lidartune_ros.config import TargetConfig
from lidartune_ros.replay import LockstepPlayer
from lidartune_ros.rosenv import ros_environment
from lidartune_ros.sequence import Sequence
from lidartune_ros.target import Target

NODES = {
    'kiss_icp_node': (['lidartune', 'kiss-icp-node'], '/kiss/odometry'),
    'genz_icp_node': (['lidartune', 'genz-icp-node'], '/genz/odometry'),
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
    return Sequence(f'{seq.name}_{how}', seq.stamps_ns[:6], clouds, seq.frame_id, None)


@pytest.fixture(params=sorted(NODES), scope='module')
def node(request, ros_node, tmp_path_factory):
    """A bundled node with ``data.deskew: true``, and its work directory (node.log)."""
    command, odom_topic = NODES[request.param]
    work = tmp_path_factory.mktemp(request.param)
    target = Target(ros_node, TargetConfig(
        node=f'/{request.param}', odom_topic=odom_topic,
        command=[*command, '--ros-args', '-r', 'pointcloud_topic:=/points',
                 '-p', 'data.deskew:=true']), ros_environment(), work)
    target.start()
    yield target, LockstepPlayer(ros_node, '/points', odom_topic, scan_timeout_s=10.0), work
    target.stop()


def test_clouds_without_usable_time_are_registered_without_deskew(node, small_seq):
    target, player, work = node
    assert target.get(['data.deskew'])['data.deskew'] is True
    for how in ('no field', 'constant', 'NaN', 'zero'):
        seq = _without_usable_times(small_seq, how)
        target.reset()
        result = player.play(seq, alive=target.alive, window=2)
        assert target.alive(), f'{how}: the node died'
        assert result.n_missing == 0, how
        assert np.array_equal(result.trajectory.stamps_ns, seq.stamps_ns), how
        assert np.isfinite(result.trajectory.poses).all(), how
    log = (work / 'node.log').read_text()
    assert log.count('registering without deskew') == 1, log  # one warning per node
