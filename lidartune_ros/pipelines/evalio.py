"""Any pipeline of the ``evalio`` wheel (kiss, genz, mad, ct, loam, form, dlio, liosam):
its parameters are evalio's ``default_params()``, typed by their defaults, ranged where the
curated space ``config/spaces/NAME.yaml`` says. The cloud's bytes go to evalio's own
converter (``pc2_to_evalio``, no Python object per point); rows come from its ``ring``
field, columns are counted along each ring (column-major firing order, as Velodyne and
Ouster drivers write it), and LOAM and FORM get the dense row-major grid they need.
``lidar.num_rows`` and ``lidar.num_columns`` are taken from the first scan when 0."""

import numpy as np

from lidartune_ros.data import pointcloud
from lidartune_ros.data.conversions import sec_nanosec
from lidartune_ros.errors import ConfigError
from lidartune_ros.pipelines.spec import Pipeline, Tunable
from lidartune_ros.share import shipped_space

try:  # the extra lidartune_ros[pipelines]
    from evalio import pipelines as evalio_pipelines
    from evalio._cpp.helpers import (
        DataType,
        Field,
        PointCloudMetadata,
        fill_col_col_major,
        pc2_to_evalio,
        reorder_points,
        shift_point_stamps,
    )
    from evalio.types import (
        SE3,
        Duration,
        ImuMeasurement,
        ImuParams,
        LidarMeasurement,
        LidarParams,
        Stamp,
    )
except ImportError:  # pragma: no cover - said by the node when it starts
    evalio_pipelines = None

DENSE = ('loam', 'form')  # take only full row-major grids (rows x columns, gaps included)
GEOMETRY = {'lidar.num_rows': 0, 'lidar.num_columns': 0, 'lidar.min_range': 0.5,
            'lidar.max_range': 100.0, 'lidar.rate': 10.0}
STANDARD = np.dtype({'names': ['x', 'y', 'z', 'intensity', 't', 'ring'],
                     'formats': ['<f4', '<f4', '<f4', '<f4', '<f4', '<u2'],
                     'offsets': [0, 4, 8, 12, 16, 20], 'itemsize': 24})
RELATIVE_S = 100.0  # pc2_to_evalio takes point times above this for absolute ones


def tunables(pipeline: str) -> dict[str, Tunable]:
    """evalio's parameters of ``pipeline``, ranged where the curated space says."""
    space = shipped_space(pipeline)
    defaults = evalio_pipelines.all_pipelines()[pipeline].default_params()
    out = {}
    for name, default in sorted(defaults.items()):
        spec = space.get(name, {})
        low, high = spec.get('low'), spec.get('high')
        if isinstance(default, float) and low is not None:
            low, high = float(low), float(high)
        out[name] = Tunable(default, low, high, f'evalio {pipeline}: {name}')
    return out


def _in_layout(points: np.ndarray, times_ns: np.ndarray, start_ns: int) -> np.ndarray:
    """``points`` copied into the layout pc2_to_evalio reads, times from the sweep's start."""
    cloud = np.zeros(len(points), STANDARD)
    for name in ('x', 'y', 'z', 'intensity', 'ring'):
        if name in (points.dtype.names or ()):
            cloud[name] = points[name]
    if len(times_ns):
        cloud['t'] = (times_ns - start_ns) * 1e-9  # seconds
    return cloud


def _stamp(ns: int) -> 'Stamp':
    sec, nsec = sec_nanosec(ns)
    return Stamp(sec=sec, nsec=nsec)


class EvalioPipeline:
    """The :class:`~lidartune_ros.pipelines.spec.Inertial` face of an evalio
    pipeline; built at the first scan, when the scan geometry is known."""

    def __init__(self, pipeline: str, geometry: dict, values: dict) -> None:
        self.name, self.geometry, self.values = pipeline, dict(geometry), values
        self.pipe = None
        self.last_pose = np.eye(4)
        self._imu: list = []  # before the pipeline exists
        self.lidar_in_imu = np.eye(4)  # evalio's imu_T_lidar

    def mount_imu(self, imu_to_lidar: np.ndarray) -> None:
        self.lidar_in_imu = np.linalg.inv(imu_to_lidar)

    def _start(self, rows: int, columns: int) -> None:
        g = self.geometry
        pipe = evalio_pipelines.all_pipelines()[self.name]()
        pipe.set_imu_params(ImuParams())
        pipe.set_lidar_params(LidarParams(
            num_rows=g['lidar.num_rows'] or rows, num_columns=g['lidar.num_columns'] or columns,
            min_range=g['lidar.min_range'], max_range=g['lidar.max_range'],
            rate=g['lidar.rate']))
        pipe.set_imu_T_lidar(SE3.from_mat(self.lidar_in_imu))
        pipe.set_params(self.values)  # the full dict: partial ones break CT-ICP and LIO-SAM
        pipe.initialize()
        self.pipe, self.rows = pipe, g['lidar.num_rows'] or rows
        self.columns = g['lidar.num_columns'] or columns
        for imu in self._imu:
            pipe.add_imu(imu)
        self._imu.clear()

    def add_imu(self, stamp_ns: int, acceleration: np.ndarray,
                angular_velocity: np.ndarray) -> None:
        imu = ImuMeasurement(_stamp(stamp_ns), np.asarray(angular_velocity, float),
                             np.asarray(acceleration, float))
        if self.pipe is None:
            self._imu.append(imu)
        else:
            self.pipe.add_imu(imu)

    def register_scan(self, points: np.ndarray, times_ns: np.ndarray, stamp_ns: int) -> None:
        scan = self.measurement(points, times_ns, stamp_ns)
        self.pipe.add_lidar(scan)
        estimates = self.pipe.saved_estimates()
        if estimates:  # the IMU's pose, as evalio's pipelines estimate it: the LiDAR's
            self.last_pose = np.asarray(estimates[-1][1].to_mat()) @ self.lidar_in_imu

    def measurement(self, points: np.ndarray, times_ns: np.ndarray,
                    stamp_ns: int) -> 'LidarMeasurement':
        """The scan as evalio's pipelines take it (starting the pipeline at the first)."""
        start = int(times_ns.min()) if len(times_ns) else int(stamp_ns)
        # the bytes as they came when the cloud has the layout and seconds relative to the
        # stamp (the simulator's, most drivers'): about 2 ms less per 111 k points than a copy
        as_is = points.dtype == STANDARD and len(times_ns) > 0 and \
            float(np.abs(points['t']).max()) < RELATIVE_S
        cloud = points if as_is else _in_layout(points, times_ns, start)
        meta = PointCloudMetadata(stamp=_stamp(start), width=len(cloud), height=1,
                                  point_step=STANDARD.itemsize,
                                  row_step=STANDARD.itemsize * len(cloud), is_bigendian=0,
                                  is_dense=1)
        fields = [Field(name=n, datatype=DataType(code), offset=offset)
                  for n, offset, code, _ in pointcloud.point_fields(STANDARD)]
        scan = pc2_to_evalio(meta, fields, cloud.tobytes())
        if as_is:  # from the stamp to the sweep's start
            shift_point_stamps(scan, Duration.from_nsec(int(stamp_ns) - start))
        fill_col_col_major(scan)
        if self.pipe is None:
            self._start(int(cloud['ring'].max()) + 1, max(p.col for p in scan.points[-64:]) + 1)
        if self.name in DENSE:
            reorder_points(scan, self.rows, self.columns)  # 7 ms for 120 k points
        return scan



def names() -> list[str]:
    """evalio's pipelines (kiss, genz, mad, ct, loam, form, dlio, liosam)."""
    if evalio_pipelines is None:
        raise ConfigError('evalio pipelines need the evalio wheel: pip install '
                          '"lidartune_ros[pipelines]" (or evalio==0.6.1)')
    return sorted(evalio_pipelines.all_pipelines())


def evalio_pipeline(name: str, geometry: dict | None = None) -> Pipeline:
    """evalio's pipeline ``name``; ``geometry``: the ``lidar.*`` values (:data:`GEOMETRY`)."""
    if name not in names():
        raise ConfigError(f'evalio pipeline {name!r} is not one of {", ".join(names())}')
    geometry = {**GEOMETRY, **(geometry or {})}
    return Pipeline(f'evalio:{name}', 'evalio_node', 'evalio/odometry', tunables(name),
                    lambda values: EvalioPipeline(name, geometry, values), inertial=True,
                    ranges=None)
