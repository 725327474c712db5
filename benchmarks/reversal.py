"""Issue 26: why a reversed copy scores worse than its original, with KISS-ICP's defaults.

On the README demo's ``train_urban`` (VLP-16, urban, seed 11), in-process ``KissICP``, no
perturbation, deskew off and on, KITTI error over 10-40 m:
- forward and reversed, each scored as the tuner scores it;
- each scored from its other end (the same poses in reverse order): the devkit's segments
  start every 10th frame from the first and must end before the last, so on a short sequence
  they cover its beginning; a reversed copy's cover the other end of the drive;
- the reversed copy with its ground truth not shifted by a sweep.

    python benchmarks/reversal.py [--frames 80]
"""

import argparse

import numpy as np
from kiss_icp.kiss_icp import KissICP

from lidartune_ros.data import pointcloud
from lidartune_ros.data.augment import reverse
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.metrics.kitti import kitti_rte
from lidartune_ros.ros.nodes.kiss_icp import TUNABLES, kiss_config
from lidartune_ros.simulate import simulate

LENGTHS = [10, 20, 30, 40]


def odometry(seq, deskew: bool) -> Trajectory:
    values = {n: t.default for n, t in TUNABLES.items()} | {
        'data.deskew': deskew, 'data.max_range': 100.0, 'registration.max_num_threads': 1}
    kiss, poses = KissICP(kiss_config(values)), []
    for cloud in seq.clouds:
        kiss.register_frame(pointcloud.xyz(cloud), cloud['t'].astype(np.float64))
        poses.append(kiss.last_pose.copy())
    return Trajectory(seq.stamps_ns, np.array(poses))


def error(gt: Trajectory, est: Trajectory, from_end: bool = False) -> float:
    if from_end:
        gt, est = (Trajectory(t.stamps_ns, t.poses[::-1].copy()) for t in (gt, est))
    return kitti_rte([(gt, est)], LENGTHS).value


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=80)
    args = parser.parse_args()
    seq = simulate('vlp16', 'urban', args.frames, seed=11)
    rev = reverse(seq)
    unshifted = Trajectory(rev.stamps_ns, seq.gt.interpolate(seq.stamps_ns[::-1]).poses)
    print(f'{args.frames} VLP-16 urban scans (the demo\'s train_urban), KITTI error [%]')
    print('| deskew | forward | reversed | forward, from its end | reversed, from its end '
          '| reversed, truth not shifted |')
    print('|---|---:|---:|---:|---:|---:|')
    for deskew in (False, True):
        forward, backward = odometry(seq, deskew), odometry(rev, deskew)
        print(f'| {"on" if deskew else "off"} | {error(seq.gt, forward):.3f} | '
              f'{error(rev.gt, backward):.3f} | {error(seq.gt, forward, True):.3f} | '
              f'{error(rev.gt, backward, True):.3f} | '
              f'{error(unshifted, backward):.3f} |', flush=True)


if __name__ == '__main__':
    main()
