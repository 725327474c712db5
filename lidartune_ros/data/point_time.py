"""A scan's per-point time, in every common driver's layout, as seconds from the scan's stamp.

The layouts, read from the drivers' sources:

=====================================  ==============  =======  ==============================
driver                                 field           type     holds
=====================================  ==============  =======  ==============================
Ouster (ouster-ros)                    ``t``           uint32   ns since the scan's stamp
Velodyne (velodyne_pointcloud)         ``time``        float32  s from the stamp (negative
                                                                when it is the last packet's)
Hesai (HesaiLidar_ROS_2.0)             ``timestamp``   float64  absolute s
Robosense (rslidar_sdk)                ``timestamp``   float64  absolute s
Livox (livox_ros_driver2 PointCloud2)  ``timestamp``   float64  absolute ns
Livox CustomMsg (converted on read)    ``offset_time`` uint32   ns since ``timebase``
=====================================  ==============  =======  ==============================

Which one a field is follows from its type and magnitude (:func:`layout`): a float field
above 1e15 holds absolute ns, above 1e8 absolute s (after 1973), else seconds from the stamp;
an integer field above 1e15 holds absolute ns, else ns from the stamp.
"""

from dataclasses import dataclass

import numpy as np

TIME_FIELDS = ('t', 'time', 'timestamp', 'timestamps', 'offset_time')
MAX_SWEEP_S = 1.0  # longer than any spinning or solid-state LiDAR's sweep: not a scan's times
_ABSOLUTE_NS = 1e15  # a count of ns since 1970-01-12: absolute
_ABSOLUTE_S = 1e8    # a count of s since 1973-03-03: absolute


@dataclass(frozen=True)
class TimeLayout:
    """What a cloud's time field holds: its name, seconds per unit, absolute or from the stamp."""

    field: str
    seconds_per_unit: float
    absolute: bool

    def to_units(self, seconds: float) -> float:
        """``seconds`` in the field's unit."""
        return seconds / self.seconds_per_unit


def time_field(points: np.ndarray) -> str | None:
    """Name of the per-point time field, if the cloud has one."""
    names = points.dtype.names or ()
    return next((n for n in TIME_FIELDS if n in names), None)


def layout(points: np.ndarray) -> TimeLayout | None:
    """The cloud's time layout (None: no time field, or no finite value in it)."""
    name = time_field(points)
    if name is None or not len(points) or points[name].ndim != 1:
        return None
    values = points[name].astype(np.float64)
    finite = values[np.isfinite(values)]
    if not len(finite):
        return None
    magnitude = float(np.abs(finite).max())
    if points.dtype.fields[name][0].kind == 'f':
        if magnitude > _ABSOLUTE_NS:
            return TimeLayout(name, 1e-9, True)
        return TimeLayout(name, 1.0, magnitude > _ABSOLUTE_S)
    return TimeLayout(name, 1e-9, magnitude > _ABSOLUTE_NS)


def point_times(points: np.ndarray, stamp_ns: int) -> tuple[np.ndarray, str]:
    """Each point's time in s from ``stamp_ns``, or an empty array and why none is usable.

    Usable means one finite value per point, a span above zero and at most ``MAX_SWEEP_S``,
    and absolute times within ``MAX_SWEEP_S`` of the stamp (else the field's clock is not
    the stamp's). An empty array is the pipelines' own "no timestamps" path (registration
    without deskew): a constant time field would make a deskew divide by a zero span.
    """
    name = time_field(points)
    if name is None:
        return np.zeros(0), 'the cloud has no per-point time field'
    if points[name].ndim != 1:
        return np.zeros(0), f'time field {name!r} has more than one value per point'
    raw = points[name]
    if not np.isfinite(raw.astype(np.float64)).all():
        return np.zeros(0), f'time field {name!r} has NaN or inf values'
    lay = layout(points)
    if lay is None:
        return np.zeros(0), f'time field {name!r} holds no point'
    if lay.absolute:
        # integer ns exactly, float ns or s to their own resolution (256 ns, 0.24 us today)
        offset = raw.astype(np.int64) - int(stamp_ns) if raw.dtype.kind in 'iu' \
            else raw.astype(np.float64) - int(stamp_ns) / (1e9 * lay.seconds_per_unit)
        times = offset * lay.seconds_per_unit
    else:
        times = raw.astype(np.float64) * lay.seconds_per_unit
    span = float(times.max() - times.min())
    if span <= 0.0:
        return np.zeros(0), f'time field {name!r} spans no time (all values equal)'
    if span > MAX_SWEEP_S:
        return np.zeros(0), f'time field {name!r} spans {span:.3g} s, more than a sweep'
    if lay.absolute and float(np.abs(times).max()) > MAX_SWEEP_S:
        return np.zeros(0), (f'time field {name!r} holds absolute times '
                             f'{float(np.median(times)):+.3g} s from the scan\'s stamp')
    return times, ''


def absolute_times_ns(times: np.ndarray, stamp_ns: int) -> np.ndarray:
    """Each point's absolute time [ns] from its :func:`point_times` (empty: none usable)."""
    return int(stamp_ns) + np.round(np.asarray(times) * 1e9).astype(np.int64)


def sweep_ns(points: np.ndarray) -> int:
    """Span of the per-point time field [ns]; 0 without one."""
    lay = layout(points)
    if lay is None:
        return 0
    values = points[lay.field]
    span = float(values.max()) - float(values.min())
    return int(round(span * lay.seconds_per_unit * 1e9))


def sweep_end_ns(times: np.ndarray, stamp_ns: int) -> int:
    """When the sweep of :func:`point_times` ``times`` ends [ns]: its last point's time, or
    the stamp when that is later or there are no times (the IMU a LIO needs goes up to it)."""
    return int(stamp_ns) + max(0, round(float(times.max()) * 1e9)) if len(times) \
        else int(stamp_ns)
