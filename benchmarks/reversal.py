"""Reversed and perturbed copies, scored against their own truth (issues 26 and 37).

``--copies``: every augmentation model x forward / reversed x each perturbation alone and
all together (``lidartune augment --copies 2 --seed S``: copy 0 forward, copy 1 reversed),
in-process KISS-ICP with deskew off, RPE [m] against the copy's own ground truth, and its
ratio to the same copy without the rigid perturbation (median over ``--seeds``).

Without ``--copies``, why a reversed copy scores worse than its original (issue 26):

On the README demo's ``train_urban`` (VLP-16, urban, seed 11), in-process ``KissICP``, no
perturbation, deskew off and on, KITTI error over 10-40 m:
- forward and reversed, each scored as the tuner scores it;
- each scored from its other end (the same poses in reverse order): the devkit's segments
  start every 10th frame from the first and must end before the last, so on a short sequence
  they cover its beginning; a reversed copy's cover the other end of the drive;
- the reversed copy with its ground truth not shifted by a sweep.

    python benchmarks/reversal.py [--frames 80]
    python benchmarks/reversal.py --copies [--frames 80] [--seeds 0 1 2]
"""

import argparse
from dataclasses import replace

import numpy as np

from lidartune_ros.config import AUGMENT_MODELS, AugmentConfig
from lidartune_ros.data.augment import augmented_copy, reverse
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.metrics import evaluate
from lidartune_ros.metrics.kitti import kitti_rte
from lidartune_ros.pipelines.kiss_icp import PIPELINE
from lidartune_ros.pipelines.target import replay_in_process
from lidartune_ros.simulate import simulate

LENGTHS = [10, 20, 30, 40]


def odometry(seq, deskew: bool) -> Trajectory:
    return replay_in_process(PIPELINE, seq, {'data.deskew': deskew, 'data.max_range': 100.0,
                                             'registration.max_num_threads': 1}).trajectory


def error(gt: Trajectory, est: Trajectory, from_end: bool = False) -> float:
    if from_end:
        gt, est = (Trajectory(t.stamps_ns, t.poses[::-1].copy()) for t in (gt, est))
    return kitti_rte([(gt, est)], LENGTHS).value


PERTURBATIONS = {'none': dict(range_noise=0.0, trans_noise=0.0, rot_noise_deg=0.0),
                 'range': dict(trans_noise=0.0, rot_noise_deg=0.0),
                 'translation': dict(range_noise=0.0, rot_noise_deg=0.0),
                 'rotation': dict(range_noise=0.0, trans_noise=0.0), 'all': {}}


def copies_table(seq, seeds: list[int]) -> None:
    """RPE of each copy against its own truth, and ÷ the copy without the rigid part."""
    print(f'{len(seq)} VLP-16 urban scans, KISS-ICP deskew off, RPE [m] (median of seeds '
          f'{seeds}); in brackets: ÷ the same copy without its rigid perturbation')
    print(f'| model | copy | {" | ".join(PERTURBATIONS)} |')
    print('|---|---|' + '---:|' * len(PERTURBATIONS))

    def rpe(cfg: AugmentConfig, copy: int) -> float:
        copy_seq = augmented_copy(seq, cfg, copy)
        return evaluate('rpe', copy_seq.gt, odometry(copy_seq, False)).value
    for model in AUGMENT_MODELS:
        for copy in (0, 1):
            cells = []
            for knobs in PERTURBATIONS.values():
                cfgs = [AugmentConfig(copies=2, seed=s, model=model, **knobs) for s in seeds]
                with_rigid = np.median([rpe(c, copy) for c in cfgs])
                without = np.median([rpe(replace(c, trans_noise=0.0, rot_noise_deg=0.0), copy)
                                     for c in cfgs])
                cells.append(f'{with_rigid:.4f} ({with_rigid / without:.2f})')
            print(f'| {model} | {"reversed" if copy else "forward"} | {" | ".join(cells)} |',
                  flush=True)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=80)
    parser.add_argument('--copies', action='store_true')
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    args = parser.parse_args()
    seq = simulate('vlp16', 'urban', args.frames, seed=11)
    if args.copies:
        copies_table(seq, args.seeds)
        return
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
