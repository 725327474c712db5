"""The package is an ament_python package and installs both ways (pip and colcon layout)."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from configparser import ConfigParser

from conftest import ROOT, cli


def test_top_level_is_an_ament_python_package():
    for name in ('package.xml', 'setup.py', 'setup.cfg', 'lidartune_ros/__init__.py',
                 'resource/lidartune_ros', 'config/fastdds_loopback.xml', 'README.md',
                 '.ci/run', 'benchmarks', 'test'):
        assert (ROOT / name).exists(), name
    root = ET.parse(ROOT / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'lidartune_ros'
    assert root.find('export/build_type').text == 'ament_python'
    deps = {e.text for e in root.findall('exec_depend')}
    assert {'rclpy', 'sensor_msgs', 'nav_msgs', 'geometry_msgs', 'std_srvs',
            'rcl_interfaces'} <= deps
    cfg = ConfigParser()
    cfg.read(ROOT / 'setup.cfg')
    assert cfg['install']['install_scripts'] == '$base/lib/lidartune_ros'


def test_pip_install_gives_the_lidartune_command():
    version = cli('--version')
    assert version.returncode == 0 and version.stdout.startswith('lidartune ')
    helptext = cli('--help').stdout
    for command in ('simulate', 'import-kitti', 'augment', 'evaluate', 'tune', 'report',
                    'kiss-icp-node', 'genz-icp-node'):
        assert command in helptext


def test_ros_workspace_layout_runs_the_tuner(tmp_path):
    """What colcon does for ament_python, then what ``ros2 run lidartune_ros tuner`` runs."""
    prefix, build = tmp_path / 'install', tmp_path / 'build'
    build.mkdir()
    subprocess.run([sys.executable, 'setup.py', '-q', 'egg_info', '--egg-base', str(build),
                    'build', '--build-base', str(build / 'build'), 'install',
                    '--prefix', str(prefix), '--record', str(build / 'record.txt'),
                    '--single-version-externally-managed'],
                   cwd=ROOT, check=True, capture_output=True)
    assert (prefix / 'share/ament_index/resource_index/packages/lidartune_ros').is_file()
    assert (prefix / 'share/lidartune_ros/package.xml').is_file()
    assert (prefix / 'share/lidartune_ros/config/fastdds_loopback.xml').is_file()
    site = next(prefix.glob('lib/python3*/site-packages'))
    env = {**os.environ, 'PYTHONPATH': str(site), 'AMENT_PREFIX_PATH': str(prefix)}
    for exe in ('tuner', 'kiss_icp_node', 'genz_icp_node'):
        path = prefix / 'lib' / 'lidartune_ros' / exe
        assert os.access(path, os.X_OK), path
        out = subprocess.run([str(path), '--help'], env=env, capture_output=True, text=True,
                             cwd=tmp_path, timeout=60)
        assert out.returncode == 0, out.stderr
        assert 'usage' in out.stdout.lower() or 'ros2 run' in out.stdout
    # the installed package finds its own share/ (the DDS profile) from the prefix
    probe = subprocess.run([sys.executable, '-c', 'from lidartune_ros.share import share_dir;'
                            'print(share_dir())'], env=env, capture_output=True, text=True,
                           cwd=tmp_path)
    assert probe.stdout.strip() == str(prefix / 'share' / 'lidartune_ros')
