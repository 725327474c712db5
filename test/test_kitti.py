"""``lidartune import-kitti``: KITTI odometry layout -> rosbag2 with LiDAR-frame ground truth."""

import numpy as np

from lidartune_ros.bag import GroundTruthSource, read_sequence
from lidartune_ros.kitti import KITTI_DTYPE
from lidartune_ros.simulate.motion import KITTI_TR
from lidartune_ros.trajectory import Trajectory, write_kitti

from conftest import cli


def test_import_kitti_round_trip(tmp_path, small_seq):
    seq_dir = tmp_path / '07'
    (seq_dir / 'velodyne').mkdir(parents=True)
    for i, cloud in enumerate(small_seq.clouds[:5]):
        scan = np.zeros(len(cloud), KITTI_DTYPE)
        for name in ('x', 'y', 'z', 'intensity'):
            scan[name] = cloud[name]
        scan.tofile(seq_dir / 'velodyne' / f'{i:06d}.bin')
    np.savetxt(seq_dir / 'times.txt', np.arange(5) * 0.1 + 0.05)
    (seq_dir / 'calib.txt').write_text('P0: ' + ' '.join(['0'] * 12) + '\nTr: '
                                       + ' '.join(f'{v:.12e}' for v in KITTI_TR[:3].ravel()))
    velo = small_seq.gt.relative_to_first().poses[:5]
    cam = KITTI_TR @ velo @ np.linalg.inv(KITTI_TR)  # what KITTI's poses.txt holds
    write_kitti(seq_dir / 'poses.txt', Trajectory(np.arange(5), cam))
    result = cli('import-kitti', str(seq_dir), str(tmp_path / 'bag'))
    assert result.returncode == 0, result.stderr
    seq = read_sequence(tmp_path / 'bag', ground_truth=GroundTruthSource(topic='/ground_truth'))
    assert len(seq) == 5 and seq.stamps_ns[0] == 50_000_000
    assert set(seq.clouds[0].dtype.names) == {'x', 'y', 'z', 'intensity'}
    np.testing.assert_array_equal(seq.clouds[3]['x'], small_seq.clouds[3]['x'])
    np.testing.assert_allclose(seq.gt.poses, velo, atol=1e-6)


def test_import_kitti_without_scans_is_one_clear_error(tmp_path):
    result = cli('import-kitti', str(tmp_path), str(tmp_path / 'bag'))
    assert result.returncode == 2 and 'no velodyne/*.bin scans' in result.stderr
    assert not (tmp_path / 'bag').exists()
