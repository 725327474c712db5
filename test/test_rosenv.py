"""DDS never leaves loopback: the shipped profile and the environment every process gets."""

import xml.etree.ElementTree as ET

import pytest

from lidartune_ros.ros.environment import is_loopback_environment, ros_environment
from lidartune_ros.share import config_file

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_profile_is_loopback_udp_plus_64mb_shm_without_builtin_transports():
    root = ET.parse(config_file('fastdds_loopback.xml')).getroot()
    transports = {t.findtext('f:transport_id', namespaces=NS): t
                  for t in root.iterfind('.//f:transport_descriptor', NS)}
    kinds = {t.findtext('f:type', namespaces=NS): t for t in transports.values()}
    assert set(kinds) == {'UDPv4', 'SHM'}
    allowed = [a.text for a in kinds['UDPv4'].iterfind('.//f:interfaceWhiteList/f:address', NS)]
    assert allowed == ['127.0.0.1']
    assert int(kinds['SHM'].findtext('f:segment_size', namespaces=NS)) == 64 * 1024 * 1024
    participant = root.find('f:participant', NS)
    assert participant.get('is_default_profile') == 'true'
    assert participant.findtext('.//f:useBuiltinTransports', namespaces=NS) == 'false'
    used = [t.text for t in participant.iterfind('.//f:userTransports/f:transport_id', NS)]
    assert sorted(used) == sorted(transports)


def test_environment_for_child_processes():
    env = ros_environment(42, base={'PATH': '/bin', 'ROS_STATIC_PEERS': '10.0.0.1'})
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['ROS_DOMAIN_ID'] == '42' and 'ROS_STATIC_PEERS' not in env
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(config_file('fastdds_loopback.xml'))
    assert is_loopback_environment(env)
    assert not is_loopback_environment({'PATH': '/bin'})
    with pytest.raises(ValueError, match='ROS_DOMAIN_ID'):
        ros_environment(300)


def test_a_shell_gets_the_loopback_environment_from_the_module():
    """What scripts/demo runs: ``eval "$(python -m lidartune_ros.rosenv 42)"``."""
    import os
    import subprocess
    import sys
    shell = subprocess.run(
        ['bash', '-c', f'export ROS_STATIC_PEERS=10.0.0.1; eval "$({sys.executable} -m '
         f'lidartune_ros.rosenv 42)"; env -0'], capture_output=True, text=True, check=True,
        env={'PATH': os.environ['PATH']})
    env = dict(item.split('=', 1) for item in shell.stdout.split('\0') if '=' in item)
    assert is_loopback_environment(env) and env['ROS_DOMAIN_ID'] == '42'
    assert 'ROS_STATIC_PEERS' not in env


@pytest.mark.parametrize('domain', ['abc', '300'])
def test_a_bad_domain_for_the_shell_is_one_line_and_exit_2(domain, capsys):
    from lidartune_ros.ros.environment import main
    assert main([domain]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        f"rosenv: error: DOMAIN_ID must be a whole number in 0..232, got '{domain}'"]
