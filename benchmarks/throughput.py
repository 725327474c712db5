"""P5/P6: augmentation and simulator throughput on one core (medians of repeated runs), P6
for the whole ``lidartune simulate`` command (start-up and bag writing included), and what
keeping freed memory (``lidartune_ros.heap``) gains on sweeps, side by side.

    python benchmarks/throughput.py [--command-frames 60]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

os.environ.setdefault('OMP_NUM_THREADS', '1')

import numpy as np  # noqa: E402

from lidartune_ros.data.augment import add_range_noise, random_transforms, transform_points  # noqa: E402
from lidartune_ros.simulate import SCANNERS, simulate  # noqa: E402


def median_time(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def command_rate(sensor: str, scene: str, frames: int) -> float:
    """Scans per second of ``lidartune simulate`` as a whole, pinned to one core."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run(['taskset', '-c', '0', sys.executable, '-m', 'lidartune_ros', 'simulate',
                        f'{tmp}/bag', '--sensor', sensor, '--scene', scene, '--frames',
                        str(frames)], check=True, capture_output=True)
        return frames / (time.perf_counter() - start)


HEAP_PROBE = """
import sys, time
from lidartune_ros.heap import keep_freed_memory
from lidartune_ros.simulate import simulate
if sys.argv[1] == 'keep':
    keep_freed_memory()
seq = simulate('hdl64', 'urban', 40, seed=0, lazy=True)
start = time.perf_counter()
for cloud in seq.clouds:
    pass
print(time.perf_counter() - start)
"""


def heap_ratio() -> float:
    """Sweep time with glibc's defaults over with ``keep_freed_memory`` (what ``lidartune
    simulate`` does), each in its own process on core 0, alternated three times."""
    times: dict[str, list[float]] = {'default': [], 'keep': []}
    for _ in range(3):
        for mode, kept in times.items():
            out = subprocess.run(['taskset', '-c', '0', sys.executable, '-c', HEAP_PROBE, mode],
                                 check=True, capture_output=True, text=True)
            kept.append(float(out.stdout))
    return float(np.median(times['default']) / np.median(times['keep']))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--command-frames', type=int, default=60)
    args = parser.parse_args()
    for sensor, goal in (('hdl64', 10), ('vlp16', 30)):
        rate = command_rate(sensor, 'urban', args.command_frames)
        print(f'P6 lidartune simulate --sensor {sensor} --scene urban --frames '
              f'{args.command_frames}: {rate:5.1f} scans/s for the whole command (goal >= {goal})')
    print(f'P6 40 HDL-64 urban sweeps, glibc malloc defaults / keep_freed_memory: '
          f'{heap_ratio():.2f}x the time')
    rng = np.random.default_rng(0)
    clouds = [rng.uniform(-60, 60, (3, 120_000)).astype(np.float32) for _ in range(20)]
    transform = random_transforms(rng, 1, 0.05, 0.25)[0]

    def augment_all():
        for xyz in clouds:  # cloud by cloud, as in a sequence (HDL-64 sized clouds)
            transform_points(add_range_noise(xyz, rng, 0.025), transform)

    t_aug = median_time(augment_all)
    n_points = sum(c.shape[1] for c in clouds)
    print(f'P5 augmentation (range noise + rigid transform, float32 clouds of 120 k points): '
          f'{n_points / t_aug / 1e6:.1f} M points/s  (goal >= 20)')
    for sensor, goal in (('hdl64', 10), ('vlp16', 30)):
        n_rays = SCANNERS[sensor].n_beams * SCANNERS[sensor].n_columns
        for scene in ('urban', 'forest', 'highway', 'corridor'):
            t = median_time(lambda s=sensor, c=scene: simulate(s, c, 5, seed=1), repeats=3) / 5
            print(f'P6 simulate {sensor:7s} {scene:9s}: {1 / t:5.1f} scans/s '
                  f'({n_rays / t / 1e6:.2f} M rays/s; the command\'s goal {goal})')


if __name__ == '__main__':
    main()
