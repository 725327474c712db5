"""Long sequences in constant memory: scans decoded once into a file and read as replayed,
augmented copies made as they are read, and the tuner's peak memory flat in the length."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from lidartune_ros.config import AugmentConfig
from lidartune_ros.data import bag as bagmod
from lidartune_ros.data.augment import augmented_copy
from lidartune_ros.data.bag import read_sequence
from lidartune_ros.data.bag_writer import write_sequence
from lidartune_ros.data.clouds import CloudFile
from lidartune_ros.data.ground_truth import GroundTruthSource
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import SequenceError

from conftest import NODE_COMMAND

GT = GroundTruthSource(topic='/ground_truth')
POINT = np.dtype({'names': ['x', 'y', 'z', 't'], 'formats': ['<f4'] * 4})


def corridor(n_scans: int, name: str, points: int = 1000, seed: int = 0) -> Sequence:
    """A sensor driving 0.3 m a scan between bumpy walls: ~``points`` returns a scan."""
    rng = np.random.default_rng(seed)
    length = 0.3 * n_scans + 60.0
    x = rng.uniform(-30.0, length, 60 * int(length))
    world = np.column_stack([x, rng.choice([-6.0, 6.0], len(x)) + 0.5 * np.sin(x),
                             rng.uniform(-1.7, 4.0, len(x))])
    poles = np.arange(-30.0, length, 7.0)
    world = np.vstack([world, np.column_stack([np.repeat(poles, 40), np.full(40 * len(poles),
                       3.0), np.tile(np.linspace(-1.7, 3.0, 40), len(poles))])])
    stamps = (np.arange(n_scans) + 1) * 100_000_000
    poses = np.tile(np.eye(4), (n_scans, 1, 1))
    poses[:, 0, 3] = 0.3 * np.arange(n_scans)
    clouds = []
    for pose in poses:
        near = world[np.abs(world[:, 0] - pose[0, 3]) < 25.0]
        near = near[rng.random(len(near)) < points / max(len(near), 1)]
        cloud = np.zeros(len(near), POINT)
        cloud['x'], cloud['y'], cloud['z'] = (near - pose[:3, 3]).T
        clouds.append(cloud)
    return Sequence(name, stamps, tuple(clouds), 'lidar', Trajectory(stamps, poses))


def test_a_cloud_file_reads_back_every_scan_and_is_whole_or_absent(tmp_path):
    seq = corridor(12, 'c')
    stored = CloudFile.write(tmp_path / 'c.points', zip(seq.stamps_ns, seq.clouds))
    assert len(stored) == 12 and np.array_equal(stored.stamps_ns, seq.stamps_ns)
    for i in (0, 7, -1):
        assert stored[i].tobytes() == seq.clouds[i].tobytes()
    with pytest.raises(IndexError):
        stored[12]

    def broken():
        yield seq.stamps_ns[0], seq.clouds[0]
        raise SequenceError('cut short')
    with pytest.raises(SequenceError, match='cut short'):
        CloudFile.write(tmp_path / 'd.points', broken())
    assert sorted(p.name for p in tmp_path.iterdir()) == ['c.json', 'c.points']  # no half
    other = seq.clouds[1][['x', 'y', 'z']]
    with pytest.raises(SequenceError, match='scan 1 has the fields'):
        CloudFile.write(tmp_path / 'e.points', [(1, seq.clouds[0]), (2, other)])


def test_a_bag_is_decoded_once_and_read_from_the_cache(tmp_path, monkeypatch):
    seq = corridor(20, 'c')
    bag = write_sequence(tmp_path / 'c', seq)
    first = read_sequence(bag, ground_truth=GT, cache=tmp_path / 'cache')
    assert isinstance(first.clouds, CloudFile)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(first.clouds, seq.clouds))

    def no_decoding(msg):
        raise AssertionError('decoded again')
    monkeypatch.setattr(bagmod.pointcloud, 'cloud_to_array', no_decoding)
    again = read_sequence(bag, ground_truth=GT, cache=tmp_path / 'cache')
    assert again.clouds[5].tobytes() == seq.clouds[5].tobytes()
    np.testing.assert_allclose(again.gt.poses, seq.gt.poses, atol=1e-9)
    assert len(list((tmp_path / 'cache').iterdir())) == 2  # one points file, one index


def test_an_augmented_scan_is_the_same_whatever_is_read_before_it(tmp_path):
    seq = corridor(10, 'c')
    cfg = AugmentConfig(copies=2, seed=3)
    for copy in (0, 1):  # 1 is reversed
        a, b = augmented_copy(seq, cfg, copy), augmented_copy(seq, cfg, copy)
        forward = [a.clouds[i].tobytes() for i in range(10)]
        backward = [b.clouds[i].tobytes() for i in reversed(range(10))][::-1]
        assert forward == backward
        assert a.clouds[3].tobytes() != seq.clouds[3].tobytes()
    assert augmented_copy(seq, cfg, 1).clouds[0]['x'].shape == (len(seq.clouds[-1]),)


PEAK = '''
import os, resource, runpy, sys
sys.argv = ['lidartune'] + sys.argv[1:]
try:
    runpy.run_module('lidartune_ros', run_name='__main__')
finally:
    with open(os.environ['PEAK_FILE'], 'w') as f:
        f.write(str(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss))
'''


def peak_kb(*args: str, timeout: float = 900) -> int:
    """Peak resident memory [kB] of ``lidartune ARGS`` (this process alone, not its node)."""
    peak = Path(os.environ.get('TMPDIR', '/tmp')) / f'peak_{os.getpid()}_{len(args)}'
    run = subprocess.run([sys.executable, '-c', PEAK, *args], capture_output=True, text=True,
                         timeout=timeout, env={**os.environ, 'PEAK_FILE': str(peak)})
    assert run.returncode == 0, run.stderr[-3000:]
    return int(peak.read_text())


def _peak_kb(tmp_path: Path, n_scans: int) -> int:
    bag = write_sequence(tmp_path / f'c{n_scans}', corridor(n_scans, f'c{n_scans}', 3000))
    cfg = {'study': {'name': 'long', 'n_trials': 1, 'sampler': {'type': 'random', 'seed': 0}},
           'target': {'node': '/kiss_icp_node', 'command': NODE_COMMAND},
           'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.8, 'high': 1.2}},
           'data': {'train': [str(bag)]}, 'augmentation': {'copies': 1, 'seed': 0},
           'objective': {'metric': 'rpe'}}
    config = tmp_path / f'{n_scans}.yaml'
    config.write_text(yaml.safe_dump(cfg))
    return peak_kb('tune', str(config), '--out', str(tmp_path / f'out{n_scans}'))


@pytest.mark.slow
def test_the_tuners_memory_does_not_grow_with_the_sequence(tmp_path, ros_node):
    # 700 scans of 3,000 points: the bytes of 2,000 of 1,000, in half the time (a scan's
    # replay costs about as much at either size)
    short, long = _peak_kb(tmp_path, 70), _peak_kb(tmp_path, 700)
    assert long <= 1.10 * short, (short, long)  # 700 scans x 2 runs, then x 2 evaluated


@pytest.mark.slow
def test_the_simulator_writes_scan_by_scan(tmp_path):
    short, long = (peak_kb('simulate', str(tmp_path / f's{n}'), '--sensor', 'vlp16',
                           '--frames', str(n)) for n in (30, 300))
    assert long <= 1.10 * short, (short, long)  # 300 sweeps would hold ~100 MB
    assert len(read_sequence(tmp_path / 's300')) == 300


def test_a_lazily_read_source_reverses_like_one_in_memory():
    """Sweep spans come from the scans themselves where no index keeps them."""
    from lidartune_ros.data.augment import reverse
    from lidartune_ros.simulate import simulate
    lazy = simulate('vlp16', 'urban', 4, seed=2, lazy=True)
    held = simulate('vlp16', 'urban', 4, seed=2)
    np.testing.assert_array_equal(reverse(lazy).gt.poses, reverse(held).gt.poses)
    assert reverse(lazy).clouds[0].tobytes() == reverse(held).clouds[0].tobytes()
