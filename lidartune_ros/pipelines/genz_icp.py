"""GenZ-ICP (the ``genz-icp`` wheel): the names and defaults of GenZ-ICP's config."""

from genz_icp.config import GenZConfig
from genz_icp.genz_icp import GenZICP

from lidartune_ros.pipelines.kiss_icp import ADAPTIVE_THRESHOLD
from lidartune_ros.pipelines.spec import Pipeline, Tunable, sectioned_config

TUNABLES: dict[str, Tunable] = {
    'data.max_range': Tunable(100.0, 1.0, 500.0, 'points farther than this are dropped [m]'),
    'data.min_range': Tunable(0.3, 0.0, 50.0, 'points closer than this are dropped [m]'),
    'data.deskew': Tunable(False, description='motion-compensate each sweep (per-point time)'),
    'mapping.voxel_size': Tunable(0.3, 0.01, 10.0, 'map voxel size [m]'),
    'mapping.map_cleanup_radius': Tunable(100.0, 1.0, 1000.0,
                                          'map voxels farther than this are dropped [m]'),
    'mapping.desired_num_voxelized_points': Tunable(
        2000, 100, 100000, 'points per scan the adaptive voxelisation aims at'),
    'mapping.planarity_threshold': Tunable(0.2, 0.001, 1.0,
                                           'a neighbourhood flatter than this is a plane'),
    'mapping.max_points_per_voxel': Tunable(1, 1, 200, 'points kept per map voxel'),
    **ADAPTIVE_THRESHOLD,
    'registration.max_num_iterations': Tunable(100, 1, 10000, 'ICP iterations at most'),
    'registration.convergence_criterion': Tunable(0.0001, 1e-9, 1.0,
                                                  'ICP stops when the update is below this'),
}


def genz_config(values: dict) -> GenZConfig:
    """A GenZConfig from dotted parameter values."""
    return sectioned_config(GenZConfig(), values)


PIPELINE = Pipeline('genz', 'genz_icp_node', 'genz/odometry', TUNABLES,
                    lambda values: GenZICP(genz_config(values)))
# GenZ-ICP's own ROS node (cocel-postech/genz-icp, ros/ros2/OdometryServer.cpp) declares the
# config's keys without their sections: voxel_size, initial_threshold, ...
UPSTREAM_NAMES = {name: name.split('.', 1)[1] for name in TUNABLES}
