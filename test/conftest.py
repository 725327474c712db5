"""Shared fixtures: loopback ROS environment per test process, tiny simulated bags."""

import os
import shutil
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lidartune_ros.data.bag_writer import write_sequence
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.ros.environment import apply_ros_environment, is_loopback_environment
from lidartune_ros.ros.network import lease_domain
from lidartune_ros.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
# One ROS domain per test process, leased as a tuner leases its node's: no two test processes,
# parallel runs or studies on this host (a campaign's tuner too) share one.
DOMAIN_LEASE = lease_domain(avoid=())
DOMAIN_ID = DOMAIN_LEASE.domain_id
apply_ros_environment(DOMAIN_ID)
# Every process this test session starts carries it, through the tuners to their nodes.
os.environ['LIDARTUNE_TEST_SESSION'] = str(os.getpid())
SESSION_MARK = f'LIDARTUNE_TEST_SESSION={os.getpid()}'


@pytest.fixture(autouse=True)
def _loopback_only():
    """Fail any test that would run ROS without the loopback profile."""
    assert is_loopback_environment(os.environ), 'ROS environment is not loopback-only'
    yield


def lidartune(*args: str) -> list[str]:
    """The command line ``lidartune ARGS``."""
    return [shutil.which('lidartune') or str(Path(sys.executable).parent / 'lidartune'), *args]


def cli(*args: str, timeout: float = 300, **kwargs) -> subprocess.CompletedProcess:
    """Run ``lidartune ARGS`` as a user would."""
    return subprocess.run(lidartune(*args), capture_output=True, text=True, timeout=timeout,
                          env=os.environ.copy(), **kwargs)


def first_fast(*values, keep: int = 1) -> list:
    """Parameters for ``pytest.mark.parametrize``: the first ``keep`` in the fast tier, the
    others marked slow (``./scripts/test --fast`` leaves them out; the full suite runs all)."""
    return [value if i < keep else pytest.param(*(value if isinstance(value, tuple) else
                                                  (value,)), marks=pytest.mark.slow)
            for i, value in enumerate(values)]


def sparse(seq: Sequence, every: int = 8) -> Sequence:
    """``seq`` with every ``every``-th point of each sweep (a VLP-16's ~27,000 become
    ~3,300): KISS-ICP tracks it as well (1.5-1.7 % against 1.6-2.2 % on ``small_seq``), 12x
    faster at a 0.3 m voxel. For the tests of what carries scans, not of registration."""
    return replace(seq, clouds=tuple(cloud[::every].copy() for cloud in seq.clouds))


@pytest.fixture(scope='session')
def dense_seq() -> Sequence:
    """30 VLP-16 sweeps through an urban scene (~25 m), every point."""
    return simulate('vlp16', 'urban', 30, seed=5, name='small')


@pytest.fixture(scope='session')
def small_seq(dense_seq) -> Sequence:
    """``dense_seq`` sparse (:func:`sparse`)."""
    return sparse(dense_seq)


@pytest.fixture(scope='session')
def imu_seq() -> Sequence:
    """30 VLP-16 sweeps walked through an urban scene (~4 m), with a 200 Hz IMU."""
    return simulate('vlp16', 'urban', 30, seed=5, name='walk', motion='handheld',
                    imu_rate=200)


@pytest.fixture(scope='session')
def small_bag(tmp_path_factory, small_seq) -> Path:
    return write_sequence(tmp_path_factory.mktemp('bags') / 'small', small_seq)


@pytest.fixture(scope='session')
def test_bag(tmp_path_factory) -> Path:
    seq = sparse(simulate('vlp16', 'urban', 30, seed=6, name='small_test'))
    return write_sequence(tmp_path_factory.mktemp('bags') / 'small_test', seq)


POSTGRES = 'postgresql://postgres@127.0.0.1:5432/test'  # the README's form


def postgres_or_skip() -> str:
    """The README's PostgreSQL URL, or a skip when no server answers there."""
    import sqlalchemy

    from lidartune_ros.storage_url import driver_url
    try:
        with sqlalchemy.create_engine(driver_url(POSTGRES)).connect():
            return POSTGRES
    except Exception as err:  # noqa: BLE001
        pytest.skip(f'no PostgreSQL on 127.0.0.1:5432 ({type(err).__name__}); .ci/run starts it')


def wait_for(predicate, timeout: float = 20.0, every: float = 0.1) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(every)
    return False


def output_of(proc: subprocess.Popen, timeout: float) -> str:
    """``proc``'s whole output once it exits; one still running after ``timeout`` is
    killed and the test fails with the end of what it printed."""
    try:
        return proc.communicate(timeout=timeout)[0]
    except subprocess.TimeoutExpired:
        proc.kill()
        log = proc.communicate()[0] or ''
        pytest.fail(f'{proc.args[:2]} still running after {timeout:g} s:\n{log[-4000:]}')


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


@pytest.fixture(scope='session')
def ros_node():
    """An rclpy node of the test process, with its executor (loopback profile applied)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    rclpy.init()
    node = Node('lidartune_test_client')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


NODE_COMMAND = ['lidartune', 'kiss-icp-node', '--ros-args', '-r', 'pointcloud_topic:=/points',
                '-p', 'registration.max_num_threads:=1']


def descendants(pid: int) -> list[int]:
    """Every process below ``pid``: children, grandchildren, ..."""
    found = subprocess.run(['pgrep', '-P', str(pid)], capture_output=True, text=True).stdout
    children = [int(p) for p in found.split()]
    return children + [d for child in children for d in descendants(child)]


def alive(pids: list[int]) -> list[int]:
    """Those of ``pids`` still running (zombies count as gone)."""
    out = []
    for pid in pids:
        try:
            state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if state != 'Z':
            out.append(pid)
    return out


def sigkill_leaves_nothing(proc: subprocess.Popen, at_least: int, timeout: float = 20) -> None:
    """SIGKILL ``proc``; every process below it (``at_least`` of them) must end by itself."""
    below = descendants(proc.pid)
    assert len(below) >= at_least, below
    proc.kill()
    proc.wait(30)
    assert wait_for(lambda: not alive(below), timeout), f'left behind: {alive(below)}'


def nodes_of_this_session() -> list[int]:
    """PIDs of kiss-icp-node processes this test session started (on any ROS domain)."""
    found = subprocess.run(['pgrep', '-f', 'kiss-icp-node'], capture_output=True, text=True)
    pids = []
    for pid in found.stdout.split():
        try:
            environ = Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
        except OSError:
            continue
        if SESSION_MARK.encode() in environ:
            pids.append(int(pid))
    return pids


# Module-scoped fixtures whose set-up is costly (a started node): under pytest-xdist, the
# tests sharing one of their parameters run in one worker, which sets it up once.
SHARED_FIXTURES = ('node',)


def pytest_collection_modifyitems(config, items):
    for item in items:
        params = getattr(getattr(item, 'callspec', None), 'params', {})
        shared = [f'{name}={params[name]}' for name in SHARED_FIXTURES if name in params]
        if shared:
            item.add_marker(pytest.mark.xdist_group(f'{item.module.__name__}:{",".join(shared)}'))


# ``LIDARTUNE_SLOW_LIMIT_S`` (CI sets 60): a test that runs longer without a ``slow`` marker
# fails the session, so ``./scripts/test --fast`` stays fast.
SLOW_LIMIT_S = float(os.environ.get('LIDARTUNE_SLOW_LIMIT_S', '0') or 0)
UNMARKED_SLOW: list[str] = []


def pytest_runtest_logreport(report):
    if (SLOW_LIMIT_S and report.when == 'call' and report.duration > SLOW_LIMIT_S
            and 'slow' not in report.keywords):
        UNMARKED_SLOW.append(f'{report.nodeid} ({report.duration:.0f} s)')


def pytest_sessionfinish(session, exitstatus):
    if UNMARKED_SLOW:
        print(f'\n{len(UNMARKED_SLOW)} tests took over {SLOW_LIMIT_S:g} s without a slow '
              f'marker (mark them @pytest.mark.slow): ' + ', '.join(UNMARKED_SLOW))
        session.exitstatus = 1
