"""RKO-LIO (the ``rko-lio`` wheel), LiDAR-inertial: the names and defaults of its
``LIOConfig``; the base frame is the LiDAR's, the IMU where ``mount_imu`` puts it."""

import numpy as np
from rko_lio.lio import LIO, LIOConfig

from lidartune_ros.data import pointcloud
from lidartune_ros.pipelines.spec import Pipeline, Tunable

TUNABLES: dict[str, Tunable] = {
    'deskew': Tunable(True, description='motion-compensate each sweep with the IMU'),
    'max_iterations': Tunable(100, 1, 1000, 'scan matching iterations at most'),
    'voxel_size': Tunable(1.0, 0.05, 10.0, 'map voxel size [m]'),
    'max_range': Tunable(100.0, 1.0, 500.0, 'points farther than this are dropped [m]'),
    'min_range': Tunable(1.0, 0.0, 50.0, 'points closer than this are dropped [m]'),
    'convergence_criterion': Tunable(1e-5, 1e-9, 1.0,
                                     'matching stops when the relative cost change is below'),
    'max_correspondence_distance': Tunable(0.5, 0.01, 10.0,
                                           'points farther from the map are not matched [m]'),
    'max_num_threads': Tunable(0, 0, 256, 'matching threads, 0 = all cores'),
    'initialization_phase': Tunable(False, description='estimate gravity and biases over '
                                                      'the first two scans (sensor at rest)'),
    'max_expected_jerk': Tunable(3.0, 0.01, 100.0, 'largest jerk the motion prior allows '
                                                   '[m/s^3]'),
    'double_downsample': Tunable(True, description='downsample each scan twice before '
                                                   'matching (off may help sparse LiDARs)'),
    'min_beta': Tunable(200.0, -1.0, 1e5, 'least weight of the orientation regulariser '
                                          '(-1: off)'),
}


class RkoLio:
    """The :class:`~lidartune_ros.pipelines.spec.Inertial` face of RKO-LIO."""

    def __init__(self, values: dict) -> None:
        self.lio = LIO(LIOConfig(**values))
        self.last_pose = np.eye(4)
        self.imu_to_lidar: np.ndarray | None = None  # None: identity

    def mount_imu(self, imu_to_lidar: np.ndarray) -> None:
        self.imu_to_lidar = None if np.allclose(imu_to_lidar, np.eye(4)) else imu_to_lidar

    def add_imu(self, stamp_ns: int, acceleration: np.ndarray,
                angular_velocity: np.ndarray) -> None:
        self.lio.add_imu_measurement(acceleration=acceleration,
                                     angular_velocity=angular_velocity, time=stamp_ns,
                                     extrinsic_imu2base=self.imu_to_lidar)

    def register_scan(self, points: np.ndarray, times_ns: np.ndarray, stamp_ns: int) -> None:
        times = times_ns if len(times_ns) else np.full(len(points), stamp_ns, np.int64)
        self.lio.register_scan(pointcloud.xyz(points), times)
        self.last_pose = self.lio.pose()


MIN_BETA = 1e-6  # a weight of the orientation regulariser above 0 and below this: NaN poses


def _check(values: dict) -> str:
    if 0 < values['min_beta'] < MIN_BETA:
        return (f'min_beta: {values["min_beta"]:g} makes RKO-LIO\'s poses NaN (it aborts): use '
                f'at least {MIN_BETA:g}, or 0 or -1 for no regulariser')
    return ''


PIPELINE = Pipeline('rko_lio', 'rko_lio_node', 'rko_lio/odometry', TUNABLES, RkoLio,
                    inertial=True, ranges=('min_range', 'max_range'), check=_check)
