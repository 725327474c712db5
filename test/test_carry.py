"""Carried topics: read from a bag beside the scans, and sent in lockstep with them."""

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lidartune_ros.config import TargetConfig
from lidartune_ros.data.bag import read_sequence
from lidartune_ros.data.bag_writer import ROSBAGS_MSGS, odometry_message, write_sequence
from lidartune_ros.data.carried import RawTopic, due_counts
from lidartune_ros.data.ground_truth import GroundTruthSource
from lidartune_ros.data.typestore import ODOMETRY_TYPE, TYPESTORE
from lidartune_ros.errors import SequenceError
from lidartune_ros.ros.environment import ros_environment
from lidartune_ros.ros.replay import LockstepPlayer
from lidartune_ros.ros.target import Target

CHECKER = Path(__file__).with_name('order_check_node.py')
pytestmark = pytest.mark.xdist_group('order_check_node')  # one worker starts it once


def test_a_message_is_due_before_the_first_scan_stamped_at_or_after_it():
    scans = np.array([100, 200, 300])
    due = due_counts(np.array([50, 100, 101, 200, 250, 301, 400]), scans)
    assert due.tolist() == [2, 4, 5]  # 50, 100 | 101, 200 | 250 ; 301 and 400 never


def _wheel(seq, rate_hz: float = 50.0) -> RawTopic:
    """Wheel odometry (nav_msgs/Odometry) at ``rate_hz`` over the sequence."""
    stamps = np.arange(int(seq.stamps_ns[0]) - 90_000_000, int(seq.stamps_ns[-1]) + 50_000_000,
                       int(1e9 / rate_hz))
    payloads = tuple(bytes(TYPESTORE.serialize_cdr(odometry_message(
        np.eye(4), int(s), 'odom', 'base', ROSBAGS_MSGS), ODOMETRY_TYPE)) for s in stamps)
    return RawTopic('/wheel', ODOMETRY_TYPE, stamps, payloads)


def test_a_bag_carries_its_imu_and_other_topics_but_never_the_ground_truth(tmp_path, imu_seq):
    seq = replace(imu_seq, carried=(*imu_seq.carried, _wheel(imu_seq)))
    bag = write_sequence(tmp_path / 'walk', seq)
    gt = GroundTruthSource(topic='/ground_truth')
    read = read_sequence(bag, ground_truth=gt, carry='all')
    np.testing.assert_array_equal(read.imu.stamps_ns, seq.imu.stamps_ns)
    np.testing.assert_allclose(read.imu.angular_velocity, seq.imu.angular_velocity)
    np.testing.assert_allclose(read.imu.linear_acceleration, seq.imu.linear_acceleration)
    assert read.imu.topic == '/imu' and read.imu.frame_id == 'imu'
    assert sorted(t.topic for t in read.carried) == ['/tf_static', '/wheel']
    wheel = next(t for t in read.carried if t.topic == '/wheel')
    np.testing.assert_array_equal(wheel.stamps_ns, seq.carried[-1].stamps_ns)  # header stamps
    assert read_sequence(bag, carry='none').imu is None
    only = read_sequence(bag, ground_truth=gt, carry=['/wheel'])
    assert only.imu is None and [t.topic for t in only.carried] == ['/wheel']
    with pytest.raises(SequenceError, match="replay.carry names '/odom'.*topics: /imu"):
        read_sequence(bag, ground_truth=gt, carry=['/odom'])


@pytest.fixture(scope='module')
def checker(ros_node, tmp_path_factory, imu_seq):
    """The order-checking node, and the file it writes a line to per scan."""
    work = tmp_path_factory.mktemp('checker')
    log = work / 'order.jsonl'
    target = Target(ros_node, TargetConfig(node='/order_check_node', odom_topic='/check/odometry',
                                           command=[sys.executable, str(CHECKER), str(log)]),
                    ros_environment(), work)
    target.start()
    # until its odometry publisher has discovered us (an answer sent before is lost)
    warm_up = replace(imu_seq, stamps_ns=imu_seq.stamps_ns[:2], clouds=imu_seq.clouds[:2],
                      gt=None)
    LockstepPlayer(ros_node, '/points', '/check/odometry', 2.0).play(warm_up,
                                                                   alive=target.alive)
    yield target, log
    target.stop()


@pytest.mark.parametrize('window', [1, 2])
def test_each_carried_message_is_sent_before_its_scan_and_after_the_last(
        checker, ros_node, imu_seq, window):
    """Every IMU and /wheel message stamped in (previous scan, scan] goes out between the two
    scans, none later; of the IMU also the first one past the scan, with it (the one a
    LiDAR-inertial node waits for); /clock ticks to the scan's stamp just before it."""
    target, log = checker
    seq = replace(imu_seq, carried=(*imu_seq.carried, _wheel(imu_seq)))
    log.write_text('')
    player = LockstepPlayer(ros_node, '/points', '/check/odometry', 10.0, clock=True)
    result = player.play(seq, alive=target.alive, window=window)
    assert result.n_missing == 0
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert [line['stamp'] for line in lines] == seq.stamps_ns.tolist()
    previous = np.concatenate([[-1], seq.stamps_ns[:-1]])
    imu_in = [int(((seq.imu.stamps_ns > a) & (seq.imu.stamps_ns <= b)).sum())
              for a, b in zip(previous, seq.stamps_ns)]
    wheel = seq.carried[-1].stamps_ns
    wheel_in = [int(((wheel > a) & (wheel <= b)).sum())
                for a, b in zip(previous, seq.stamps_ns)]
    assert imu_in[0] == 16 and set(imu_in[1:]) == {20} and set(wheel_in[1:]) == {5}
    assert [line['late'] for line in lines] == [0] * len(seq)
    assert [line['ahead'] for line in lines] == [1] * (len(seq) - 1) + [0]  # the IMU ends
    # each window's first IMU message went out with the previous scan, closing its interval
    assert [line['imu'] for line in lines] == [imu_in[0]] + [n - 1 for n in imu_in[1:]]
    assert [line['wheel'] for line in lines] == wheel_in
    assert [line['clock'] for line in lines] == [0.0] * len(seq)


def test_a_replay_stopped_by_its_progress_leaves_no_answer_in_flight(checker, ros_node,
                                                                       imu_seq):
    """A trial pruned in mid-run stops the replay from ``progress``: ``received`` held the
    odometry so far, and the answers still in flight are in before the error goes on."""
    target, _ = checker
    player = LockstepPlayer(ros_node, '/points', '/check/odometry', 10.0)
    seen = []

    def progress(done: int) -> None:
        seen.append(len(player.received(imu_seq)))
        if done == 3:
            raise KeyboardInterrupt  # what optuna.TrialPruned does, without optuna
    with pytest.raises(KeyboardInterrupt):
        player.play(imu_seq, alive=target.alive, window=2, progress=progress)
    assert len(seen) == 3 and all(n >= k for k, n in enumerate(seen, 1))  # at least scan k
    assert player.received(imu_seq).stamps_ns.tolist() == imu_seq.stamps_ns[:4].tolist()
