"""target.network: a node the tuner starts keeps to a private loopback domain; the tuner's
own interface, and a node the user runs, stay in the user's environment."""

import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from lidartune_ros.errors import ConfigError
from lidartune_ros.ros.environment import (
    MAX_DOMAIN_ID,
    PROFILE_VARS,
    ros_environment,
    with_shm_profile,
)
from lidartune_ros.ros.network import (
    DOMAIN_GAIN,
    PORT_BASE,
    domains_in_use,
    lease_domain,
    network_mode,
    user_domain,
)
from lidartune_ros.share import config_file

from conftest import DOMAIN_ID, NODE_COMMAND


@pytest.mark.parametrize(('setting', 'starts_node', 'mode'), [
    ('auto', True, 'loopback'), ('auto', False, 'inherit'), ('inherit', True, 'inherit'),
    ('loopback', True, 'loopback'), ('inherit', False, 'inherit')])
def test_mode_follows_who_starts_the_node(setting, starts_node, mode):
    assert network_mode(setting, starts_node) == mode


def test_loopback_without_a_command_and_unknown_modes_are_config_errors():
    with pytest.raises(ConfigError, match='loopback needs target.command'):
        network_mode('loopback', False)
    with pytest.raises(ConfigError, match='target.network: must be one of'):
        network_mode('lan', True)


@pytest.mark.parametrize(('text', 'domain', 'warned'), [
    ('', 0, False), (' 7 ', 7, False), ('101', 101, False), ('150', 150, True),
    ('215', 215, False), ('232', 232, False)])
def test_user_domain_takes_what_fast_dds_takes_and_warns_off_the_advised(text, domain, warned,
                                                                        caplog):
    assert user_domain({'ROS_DOMAIN_ID': text}) == domain
    assert ('the ROS 2 docs advise 0..101 or 215..232' in caplog.text) == warned
    assert user_domain({}) == 0


@pytest.mark.parametrize('text', ['abc', '-1', '233', '300'])
def test_a_malformed_user_domain_says_so(text):
    with pytest.raises(ConfigError, match='ROS_DOMAIN_ID'):
        user_domain({'ROS_DOMAIN_ID': text})


def test_domains_in_use_from_the_hosts_udp_ports(tmp_path):
    table = tmp_path / 'udp'
    ports = [PORT_BASE + DOMAIN_GAIN * 7 + 12, PORT_BASE + DOMAIN_GAIN * 40, 53]
    table.write_text('  sl  local_address rem_address   st\n' + ''.join(
        f'   {i}: 0100007F:{port:04X} 00000000:0000 07\n' for i, port in enumerate(ports)))
    assert domains_in_use([table]) == {7, 40}
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:  # this host's own table
        domain = _bind_in_a_free_domain(sock)
        assert domain in domains_in_use()


def _bind_in_a_free_domain(sock: socket.socket) -> int:
    """Bind ``sock`` to a port of the first domain from 33 on whose port is free (tests
    beside this one hold domains of their own)."""
    for domain in range(33, MAX_DOMAIN_ID + 1):
        try:
            sock.bind(('127.0.0.1', PORT_BASE + DOMAIN_GAIN * domain + 11))
        except OSError:
            continue
        return domain
    raise AssertionError('no free domain port to bind')


def test_leases_differ_skip_0_the_users_and_busy_domains_and_come_back(tmp_path):
    busy = domains_in_use()
    first = lease_domain({DOMAIN_ID}, tmp_path)
    second = lease_domain({DOMAIN_ID}, tmp_path)
    ids = {first.domain_id, second.domain_id}
    assert len(ids) == 2 and not ids & ({0, DOMAIN_ID} | busy)
    assert all(1 <= i <= MAX_DOMAIN_ID for i in ids)
    first.release()
    again = lease_domain({DOMAIN_ID}, tmp_path)
    assert again.domain_id == first.domain_id  # free again: the highest free one
    again.release()
    second.release()


def test_a_lease_held_by_another_process_is_not_taken(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, '-c', 'import sys; from pathlib import Path; '
         'from lidartune_ros.ros.network import lease_domain; '
         f'print(lease_domain(set(), Path({str(tmp_path)!r})).domain_id, flush=True); '
         'sys.stdin.read()'], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        held = int(holder.stdout.readline())
        mine = lease_domain(set(), tmp_path)
        assert mine.domain_id != held
        mine.release()
    finally:
        holder.communicate('')  # the holder ends: its lease with it
    assert lease_domain(set(), tmp_path).domain_id == held


def test_the_tuner_process_gets_a_64mb_shm_profile_only_where_the_user_has_none(tmp_path):
    shm = str(config_file('fastdds_shm.xml'))
    assert all(with_shm_profile({'PATH': '/bin'})[var] == shm for var in PROFILE_VARS)
    own = {'FASTDDS_DEFAULT_PROFILES_FILE': str(tmp_path / 'robot.xml')}
    assert with_shm_profile(own) == own
    cyclone = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    assert with_shm_profile(cyclone) == cyclone


def _tune_config(tmp_path: Path, bag: Path, **target) -> Path:
    cfg = {'study': {'name': 'network', 'n_trials': 2},
           'target': {'command': NODE_COMMAND, **target},
           'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
           'data': {'train': [str(bag)]}, 'objective': {'metric': 'rpe'}}
    path = tmp_path / 'network.yaml'
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.mark.slow
def test_a_started_node_keeps_off_the_users_domain_where_the_tuner_is_seen(
        tmp_path, small_bag, ros_node):
    """A robot stack on the user's domain (a node of the same name, a /points subscriber)
    sees none of the study but the tuner's own ~/trial messages."""
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import String

    from lidartune_ros.ros.target import NodeProcess
    robot = NodeProcess(NODE_COMMAND, ros_environment(), tmp_path / 'robot.log')
    seen = {'points': 0, 'trials': 0}
    subs = [ros_node.create_subscription(PointCloud2, '/points',
                                         lambda _: seen.__setitem__('points', seen['points'] + 1),
                                         10),
            ros_node.create_subscription(String, '/lidartune_tuner/trial',
                                         lambda _: seen.__setitem__('trials', seen['trials'] + 1),
                                         10)]
    try:
        robot_params = AsyncParameterClient(ros_node, '/kiss_icp_node')
        assert robot_params.wait_for_services(30.0)
        exe = str(Path(sys.executable).parent / 'lidartune')
        tuner = subprocess.Popen([exe, 'tune', str(_tune_config(tmp_path, small_bag)),
                                  '--out', str(tmp_path / 'out')],
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + 300
        while tuner.poll() is None and time.monotonic() < deadline:
            ros_node.executor.spin_once(timeout_sec=0.1)
        log = tuner.communicate(timeout=10)[0]
        assert tuner.returncode == 0, log[-2000:]
        end = time.monotonic() + 2
        while time.monotonic() < end:  # the last ~/trial message on its way
            ros_node.executor.spin_once(timeout_sec=0.1)
        private = re.search(r'on loopback, ROS_DOMAIN_ID (\d+) \(private\)', log)
        ours = re.search(r'this tuner \(/lidartune_tuner\) on ROS_DOMAIN_ID (\d+)', log)
        assert private and ours, log[-2000:]
        assert int(private[1]) not in (0, DOMAIN_ID) and int(ours[1]) == DOMAIN_ID
        assert seen == {'points': 0, 'trials': 2}
        assert robot.alive()
        future = robot_params.get_parameters(['mapping.voxel_size'])
        ros_node.executor.spin_until_future_complete(future, timeout_sec=10)
        assert future.result().values[0].double_value == 1.0  # the robot's node untouched
    finally:
        for sub in subs:
            ros_node.destroy_subscription(sub)
        robot.stop()
