"""GenZ-LIO (the ``genz-lio`` wheel), LiDAR-inertial: the names and defaults of its YAML
keys (``section.key``); the IMU mounted where ``mount_imu`` puts it (at the LiDAR until)."""

import numpy as np
from genz_lio import Config, GenZLIO

from lidartune_ros.data import pointcloud
from lidartune_ros.pipelines.spec import Pipeline, Tunable, sectioned_config

TUNABLES: dict[str, Tunable] = {
    'preprocess.blind_min': Tunable(0.5, 0.0, 50.0, 'points closer than this are dropped [m]'),
    'preprocess.blind_max': Tunable(100.0, 1.0, 500.0, 'points farther than this are dropped '
                                                       '[m]'),
    'preprocess.point_filter_num': Tunable(1, 1, 20, 'keep every n-th point'),
    'preprocess.scan_rate': Tunable(10, 1, 50, 'sweeps per second [Hz]'),
    'mapping.down_sample_size': Tunable(0.25, 0.01, 5.0, 'scan voxel filter size [m]'),
    'mapping.voxel_size': Tunable(1.0, 0.05, 10.0, 'map voxel size [m]'),
    'mapping.max_iteration': Tunable(4, 1, 50, 'iterated EKF updates per scan'),
    'mapping.max_layer': Tunable(4, 1, 6, 'octree layers of a map voxel'),
    'mapping.planar_threshold': Tunable(0.001, 1e-5, 0.1, 'a voxel flatter than this is a '
                                                          'plane'),
    'mapping.sigma_num': Tunable(3.0, 0.5, 10.0, 'point-to-plane gate [sigma]'),
    'hybrid_metric.lambda_po': Tunable(0.05, 0.0, 1.0, 'weight of point-to-point against '
                                                       'point-to-plane residuals'),
    'hybrid_metric.max_points_per_voxel': Tunable(128, 1, 1000, 'points kept per voxel for '
                                                                'point-to-point matching'),
    'noise_model.ranging_cov': Tunable(0.04, 1e-5, 1.0, 'range noise variance [m^2]'),
    'noise_model.angle_cov': Tunable(0.1, 1e-4, 10.0, 'bearing noise variance [deg^2]'),
    'noise_model.acc_cov': Tunable(0.2, 1e-5, 10.0, 'accelerometer noise variance'),
    'noise_model.gyr_cov': Tunable(0.05, 1e-6, 10.0, 'gyroscope noise variance'),
    'noise_model.b_acc_cov': Tunable(0.0043, 1e-7, 1.0, 'accelerometer bias walk variance'),
    'noise_model.b_gyr_cov': Tunable(0.000266, 1e-8, 1.0, 'gyroscope bias walk variance'),
    'max_threads': Tunable(1, 1, 256, 'threads'),
}


class GenZLio:
    """The :class:`~lidartune_ros.pipelines.spec.Inertial` face of GenZ-LIO: the
    IMU samples since the last scan go with each scan."""

    def __init__(self, values: dict) -> None:
        self.values = values
        self.period_s = 1.0 / values['preprocess.scan_rate']
        self.lio = self._lio(np.zeros(3))
        self.imu_axes = np.eye(3)  # the IMU's axes in the LiDAR frame
        self.last_pose = np.eye(4)
        self._imu: list[tuple[float, ...]] = []  # t [s], ax, ay, az, gx, gy, gz

    def _lio(self, imu_at: np.ndarray) -> GenZLIO:
        """GenZ-LIO with an IMU at ``imu_at`` in the LiDAR frame, with the LiDAR's axes."""
        config = Config()
        config.max_threads = self.values['max_threads']
        config = sectioned_config(config, {k: v for k, v in self.values.items() if '.' in k})
        config.mapping.extrinsic_t = -np.asarray(imu_at, dtype=np.float64)  # LiDAR in IMU
        config.mapping.extrinsic_r = np.eye(3)
        return GenZLIO(config)

    def mount_imu(self, imu_to_lidar: np.ndarray) -> None:
        """GenZ-LIO's world is its first IMU frame, so a tilted IMU tilts its map (1.37x the
        error of a level one on a handheld walk): its samples are turned to the LiDAR's axes
        instead, which is what an IMU at the same place with those axes measures."""
        self.imu_axes = imu_to_lidar[:3, :3].copy()
        self.lio = self._lio(imu_to_lidar[:3, 3])  # the pipeline takes it at construction only

    def add_imu(self, stamp_ns: int, acceleration: np.ndarray,
                angular_velocity: np.ndarray) -> None:
        self._imu.append((stamp_ns * 1e-9, *self.imu_axes @ acceleration,
                          *self.imu_axes @ angular_velocity))

    def register_scan(self, points: np.ndarray, times_ns: np.ndarray, stamp_ns: int) -> None:
        if len(times_ns):
            first, last = int(times_ns.min()), int(times_ns.max())
            begin, end, offsets = first * 1e-9, last * 1e-9, (times_ns - first) * 1e-9
        else:
            end, offsets = stamp_ns * 1e-9, None
            begin = end - self.period_s
        imu = np.array(self._imu, dtype=np.float64).reshape(-1, 7)
        self._imu.clear()
        if len(imu):
            self.lio.register_scan(pointcloud.xyz(points), begin, end, imu, timestamps=offsets)
        self.last_pose = np.asarray(self.lio.lidar_pose)


PIPELINE = Pipeline('genz_lio', 'genz_lio_node', 'genz_lio/odometry', TUNABLES, GenZLio,
                    inertial=True, ranges=('preprocess.blind_min', 'preprocess.blind_max'))
