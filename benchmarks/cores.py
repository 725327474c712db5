"""How much a busy second core slows this machine: the same CPU-bound work on core 0 with core
1 idle, then while core 1 streams through memory (as a node's map lookups and the replay do),
CPU seconds side by side. On a day when the ratio is well above 1, timings of parallel work
(the test suite, two trials at once) are not comparable with another day's.

    python benchmarks/cores.py [--rounds 3]

Run it with nothing else on the machine.
"""

import argparse
import os
import statistics
import time
from multiprocessing import get_context

import numpy as np


def work() -> float:
    """CPU seconds of a fixed interpreter loop and a matrix product, on core 0."""
    os.sched_setaffinity(0, {0})
    start = time.process_time()
    total = 0
    for i in range(5_000_000):
        total += i
    a = np.random.default_rng(0).standard_normal((1500, 1500))
    for _ in range(3):
        a @ a
    return time.process_time() - start


def stream(stop) -> None:
    """Reads 256 MB over and over on core 1 until ``stop`` is set."""
    os.sched_setaffinity(0, {1})
    block = np.ones(32 * 2**20)
    while not stop.is_set():
        block.sum()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=3)
    args = parser.parse_args()
    if not {0, 1} <= os.sched_getaffinity(0):
        raise SystemExit('cores.py: needs cores 0 and 1 to run on')
    os.environ.update(OMP_NUM_THREADS='1', OPENBLAS_NUM_THREADS='1')  # for the spawned copies
    ctx = get_context('spawn')
    idle, busy = [], []
    with ctx.Pool(1) as pool:
        pool.apply(work)  # warm-up: imports, caches
        for _ in range(args.rounds):
            idle.append(pool.apply(work))
            stop = ctx.Event()
            load = ctx.Process(target=stream, args=(stop,))
            load.start()
            time.sleep(1.0)  # its block allocated and being read
            busy.append(pool.apply(work))
            stop.set()
            load.join()
    a, b = statistics.median(idle), statistics.median(busy)
    print(f'core 0: {a:.2f} s of CPU with core 1 idle, {b:.2f} s with core 1 streaming through '
          f'memory: {b / a:.2f}x (median of {args.rounds})')


if __name__ == '__main__':
    main()
