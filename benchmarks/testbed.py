"""Is the simulator a useful test bed? (issue 3)

1. KISS-ICP with default parameters on an urban HDL-64 sequence: a plausible KITTI-style error.
2. A sensor/scene pair where a non-default parameter set beats the defaults (the demo's tuned
   set for VLP-16 urban), on sequences the tuner never saw (other seeds).

    python benchmarks/testbed.py
"""


import numpy as np

from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.metrics import kitti_rte
from lidartune_ros.pipelines.kiss_icp import PIPELINE
from lidartune_ros.pipelines.target import InProcessTarget
from lidartune_ros.simulate import simulate

TUNED_VLP16 = {'mapping.voxel_size': 1.89, 'adaptive_threshold.initial_threshold': 1.27,
               'mapping.max_points_per_voxel': 19, 'data.deskew': False}


def run(seq, values, scan_timeout_s: float = np.inf) -> Trajectory:
    """KISS-ICP over ``seq``; TimeoutError when a scan takes longer than ``scan_timeout_s``
    (what the tuner's replay would FAIL after ``replay.scan_timeout_s``)."""
    target = InProcessTarget(PIPELINE)
    target.start(values)

    def in_time(done: int) -> None:
        if target.times[-1] > scan_timeout_s:
            raise TimeoutError(f'a scan took over {scan_timeout_s:g} s')
    return target.play(seq, progress=in_time).trajectory


def main() -> None:
    lengths = [20, 40, 60, 80, 100]
    seq = simulate('hdl64', 'urban', 150, seed=21)
    result = kitti_rte([(seq.gt, run(seq, {}))], lengths)
    print(f'1. KISS-ICP defaults, HDL-64 urban, 150 scans: t_err {result.value:.2f} % '
          f'r_err {result.extra["r_err_deg_per_100m"]:.2f} deg/100m '
          f'({result.n_segments} segments of {lengths} m; plausible range 0.2-3 %)')
    seqs = [simulate('vlp16', 'urban', 150, seed=s) for s in (31, 32, 33)]
    base = kitti_rte([(s.gt, run(s, {})) for s in seqs], lengths).value
    tuned = kitti_rte([(s.gt, run(s, TUNED_VLP16)) for s in seqs], lengths).value
    print(f'2. VLP-16 urban, 3 unseen sequences: defaults {base:.2f} %, tuned set {tuned:.2f} % '
          f'-> {100 * (base - tuned) / base:.0f} % lower (goal >= 20 %)')


if __name__ == '__main__':
    main()
