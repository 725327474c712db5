"""Deskew on simulated drives (issue 37): in-process KISS-ICP with deskew off, with its own
deskew, and on the clouds deskewed by the ground truth (``data.deskew.deskew``, deskew off),
RPE [m] per metre driven; a car that starts standing (``simulate``'s default) and the same
drive at speed from its first sweep (``--from-rest-s 0``), and along KITTI 00.

    python benchmarks/deskew.py [--frames 80] [--seeds 11 12]
"""

import argparse
from dataclasses import replace

import numpy as np
from reproduction import KITTI

from lidartune_ros.data import pointcloud
from lidartune_ros.data.deskew import deskew
from lidartune_ros.metrics import evaluate
from lidartune_ros.pipelines.kiss_icp import PIPELINE
from lidartune_ros.pipelines.target import replay_in_process
from lidartune_ros.simulate import simulate


def rpe_per_m(seq, own_deskew: bool, truth: bool = False) -> float:
    if truth:  # each point where it was at the sweep's end (float32, as a driver sends it)
        seq = replace(seq, clouds=tuple(
            pointcloud.with_xyz(cloud, deskew(cloud, int(stamp), seq.gt))
            for cloud, stamp in zip(seq.clouds, seq.stamps_ns)))
    played = replay_in_process(PIPELINE, seq, {'data.deskew': own_deskew,
                                               'registration.max_num_threads': 1})
    step = np.linalg.norm(np.diff(seq.gt.positions, axis=0), axis=1).mean()
    return evaluate('rpe', seq.gt, played.trajectory).value / step


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=80)
    parser.add_argument('--seeds', type=int, nargs='+', default=[11, 12])
    args = parser.parse_args()
    drives = {f'urban, seed {s}, {how}': dict(seed=s, from_rest_s=rest)
              for s in args.seeds for how, rest in (('from rest', 2.0), ('at speed', 0.0))}
    drives['KITTI 00 frames 0..'] = dict(seed=0, trajectory=KITTI / '00.txt')
    print(f'{args.frames} VLP-16 scans, KISS-ICP defaults, RPE per metre driven')
    print('| drive | deskew off | KISS-ICP deskew | deskewed by the truth |')
    print('|---|---:|---:|---:|')
    for label, kw in drives.items():
        seq = simulate('vlp16', 'urban', args.frames, **kw)
        off, own, truth = rpe_per_m(seq, False), rpe_per_m(seq, True), \
            rpe_per_m(seq, False, True)
        print(f'| {label} | {off:.4f} | {own:.4f} ({own / off - 1:+.0%}) | '
              f'{truth:.4f} ({truth / off - 1:+.0%}) |', flush=True)


if __name__ == '__main__':
    main()
