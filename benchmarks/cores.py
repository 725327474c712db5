"""How much two busy cores slow each other on this machine: two copies of the same CPU-bound
work taking turns on core 0, then at once on cores 0 and 1, CPU seconds per copy side by side.
On a day when the ratio is well above 1 (two virtual cores sharing one physical core), timings
of parallel work are not comparable with another day's.

    python benchmarks/cores.py [--rounds 3]

Run it with nothing else on the machine.
"""

import argparse
import os
import statistics
import time
from multiprocessing import get_context

import numpy as np


def work(core: int) -> float:
    """CPU seconds of a fixed interpreter loop and a matrix product on ``core``."""
    os.sched_setaffinity(0, {core})
    start = time.process_time()
    total = 0
    for i in range(8_000_000):
        total += i
    a = np.random.default_rng(0).standard_normal((1500, 1500))
    for _ in range(3):
        a @ a
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=3)
    args = parser.parse_args()
    if len(os.sched_getaffinity(0)) < 2:
        raise SystemExit('cores.py: needs two cores to run on')
    os.environ.update(OMP_NUM_THREADS='1', OPENBLAS_NUM_THREADS='1')  # for the spawned copies
    turns, together = [], []
    with get_context('spawn').Pool(2) as pool:
        pool.map(work, [0, 1])  # warm-up: imports, caches
        for _ in range(args.rounds):
            turns.append(statistics.mean(pool.map(work, [0, 0])))
            together.append(statistics.mean(pool.map(work, [0, 1])))
    a, b = statistics.median(turns), statistics.median(together)
    print(f'per copy: {a:.2f} s of CPU taking turns on one core, {b:.2f} s on two cores at '
          f'once: {b / a:.2f}x (median of {args.rounds})')


if __name__ == '__main__':
    main()
