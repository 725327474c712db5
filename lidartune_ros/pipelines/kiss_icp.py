"""KISS-ICP (the ``kiss-icp`` wheel): the parameter names and defaults of the C++
``kiss_icp_node``."""

from kiss_icp.config import KISSConfig
from kiss_icp.kiss_icp import KissICP

from lidartune_ros.pipelines.spec import Pipeline, Tunable, sectioned_config

# KISS-ICP's adaptive threshold, which GenZ-ICP (its descendant) keeps as it is
ADAPTIVE_THRESHOLD: dict[str, Tunable] = {
    'adaptive_threshold.initial_threshold': Tunable(2.0, 0.01, 20.0,
                                                    'initial correspondence threshold [m]'),
    'adaptive_threshold.min_motion_th': Tunable(
        0.1, 0.0, 5.0, 'motion below this does not adapt the threshold [m]'),
}
TUNABLES: dict[str, Tunable] = {
    'data.max_range': Tunable(100.0, 1.0, 500.0, 'points farther than this are dropped [m]'),
    'data.min_range': Tunable(0.0, 0.0, 50.0, 'points closer than this are dropped [m]'),
    'data.deskew': Tunable(True, description='motion-compensate each sweep (per-point time)'),
    'mapping.voxel_size': Tunable(1.0, 0.01, 10.0, 'map voxel size [m]'),
    'mapping.max_points_per_voxel': Tunable(20, 1, 200, 'points kept per map voxel'),
    **ADAPTIVE_THRESHOLD,
    'registration.max_num_iterations': Tunable(500, 1, 10000, 'ICP iterations at most'),
    'registration.convergence_criterion': Tunable(0.0001, 1e-9, 1.0,
                                                  'ICP stops when the update is below this'),
    'registration.max_num_threads': Tunable(0, 0, 256, 'ICP threads, 0 = all cores'),
}


def kiss_config(values: dict) -> KISSConfig:
    """A KISSConfig from dotted parameter values."""
    return sectioned_config(KISSConfig(), values)


PIPELINE = Pipeline('kiss', 'kiss_icp_node', 'kiss/odometry', TUNABLES,
                    lambda values: KissICP(kiss_config(values)))
