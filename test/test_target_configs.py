"""The ready-made targets of config/targets/ for the upstream C++ nodes, each run through a
short study with the bundled node standing in under the upstream node's name, topics and
parameter names (the C++ nodes cannot be built here), without a reset service as upstream."""

import csv
from pathlib import Path

import pytest
import yaml

from lidartune_ros.data.bag_writer import write_sequence

from conftest import cli, sparse

TARGETS = Path(__file__).parents[1] / 'config' / 'targets'
STAND_INS = {  # config: the bundled node under the upstream node's names
    'genz_icp.yaml': ['lidartune', 'genz-icp-node', '--ros-args', '-r', '__node:=odometry_node',
                      '-r', 'pointcloud_topic:=/points', '-p', 'upstream_names:=true'],
    'kiss_icp.yaml': ['lidartune', 'kiss-icp-node', '--ros-args', '-r',
                      'pointcloud_topic:=/points', '-p', 'registration.max_num_threads:=1'],
    'rko_lio.yaml': ['lidartune', 'rko-lio-node', '--ros-args', '-r',
                     '__node:=rko_lio_online_node', '-r', 'pointcloud_topic:=/points', '-r',
                     'imu_topic:=/imu', '-r', 'rko_lio/odometry:=/rko_lio/odom'],
}


def test_every_ready_made_target_has_a_stand_in():
    assert sorted(p.name for p in TARGETS.glob('*.yaml')) == sorted(STAND_INS)


@pytest.mark.slow
@pytest.mark.parametrize('name', sorted(STAND_INS))
def test_a_ready_made_target_tunes_its_stand_in_in_respawn_mode(tmp_path, name, imu_seq):
    cfg = yaml.safe_load((TARGETS / name).read_text())
    walk = sparse(imu_seq)
    train = write_sequence(tmp_path / 'train', walk)
    cfg['target'] |= {'command': STAND_INS[name], 'reset_service': '/no_such/reset'}
    cfg['study'] |= {'n_trials': 2, 'sampler': {'type': 'random', 'seed': 0}}
    cfg['data'] |= {'train': [str(train)], 'test': []}  # a test split: test_tune_e2e.py
    cfg['objective'] = {'metric': 'rpe'}
    config, out = tmp_path / name, tmp_path / 'out'
    config.write_text(yaml.safe_dump(cfg))
    run = cli('tune', str(config), '--out', str(out), timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert 'target.mode auto: respawn' in run.stderr
    with open(out / 'trials.csv') as f:
        trials = list(csv.DictReader(f))
    assert [t['state'] for t in trials] == ['COMPLETE'] * 2
    assert set(cfg['parameters']) <= set(trials[0])
