"""Livox CustomMsg bags: read as the driver's PointCloud2 layout, tuned end to end."""

import csv

import numpy as np
import pytest
import yaml
from driver_layouts import at_our_time, write_custom_bag

from lidartune_ros.data import point_time
from lidartune_ros.data.bag import read_sequence
from lidartune_ros.data.ground_truth import GroundTruthSource

from conftest import cli, first_fast, sparse

GT = GroundTruthSource(topic='/ground_truth')


@pytest.fixture(scope='module')
def walk(imu_seq):
    return at_our_time(sparse(imu_seq))


@pytest.mark.parametrize('package', first_fast('livox_ros_driver2', 'livox_ros_driver'))
def test_a_custom_msg_bag_reads_as_points_with_their_firing_times(tmp_path, walk, package):
    bag = write_custom_bag(tmp_path / 'livox', walk, package)
    seq = read_sequence(bag, '/livox/lidar', GT, carry='all')
    assert len(seq) == len(walk) and seq.frame_id == 'livox_frame' and seq.imu is not None
    for i in (0, len(seq) - 1):
        got, own = seq.clouds[i], walk.clouds[i]
        np.testing.assert_array_equal(np.c_[got['x'], got['y'], got['z']],
                                      np.c_[own['x'], own['y'], own['z']])
        times, why = point_time.point_times(got, int(seq.stamps_ns[i]))
        assert why == ''
        fired = walk.stamps_ns[i] + np.round(own['t'].astype(np.float64) * 1e9)
        assert np.abs(point_time.absolute_times_ns(times, int(seq.stamps_ns[i])) - fired
                      ).max() <= 1000
        assert times.min() == 0.0  # the stamp is the timebase: the first point's time


@pytest.mark.slow
def test_a_custom_msg_bag_tunes_end_to_end(tmp_path, walk):
    train = write_custom_bag(tmp_path / 'train', walk)
    test = write_custom_bag(tmp_path / 'test', walk)
    cfg = {'study': {'name': 'livox', 'n_trials': 3, 'sampler': {'type': 'random', 'seed': 0}},
           'target': {'mode': 'inprocess', 'pipeline': 'kiss'},
           'data': {'train': [str(train)], 'test': [str(test)],
                    'cloud_topic': '/livox/lidar'},
           'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.3, 'high': 1.5},
                          'data.deskew': {'type': 'bool'}},
           'objective': {'metric': 'rpe'}}
    config, out = tmp_path / 'livox.yaml', tmp_path / 'out'
    config.write_text(yaml.safe_dump(cfg))
    run = cli('tune', str(config), '--out', str(out))
    assert run.returncode == 0, run.stderr[-3000:]
    with open(out / 'trials.csv') as f:
        trials = list(csv.DictReader(f))
    assert [t['state'] for t in trials] == ['COMPLETE'] * 3
    assert all(0 < float(t['value']) < 1 for t in trials)
    assert 'registering without deskew' not in run.stderr
