"""sensor_msgs/PointCloud2 <-> structured numpy arrays, for any fields, offsets and endianness.

Works on any object with the PointCloud2 attributes (rosbags or rclpy messages), so it
needs no running ROS.
"""

from collections.abc import Sequence
from typing import Any

import numpy as np

from lidartune_ros.errors import SequenceError

# sensor_msgs/PointField datatype codes
_DATATYPES: dict[int, str] = {1: 'i1', 2: 'u1', 3: 'i2', 4: 'u2', 5: 'i4', 6: 'u4', 7: 'f4',
                              8: 'f8'}
_CODES = {np.dtype(v).kind + str(np.dtype(v).itemsize): k for k, v in _DATATYPES.items()}


def cloud_dtype(fields: Sequence[Any], point_step: int, is_bigendian: bool) -> np.dtype:
    """Structured dtype of one point, padding included (``itemsize == point_step``)."""
    order = '>' if is_bigendian else '<'
    names, formats, offsets = [], [], []
    for field in fields:
        if field.datatype not in _DATATYPES:
            raise SequenceError(f'point field {field.name!r} has unknown datatype '
                                f'{field.datatype}')
        base = np.dtype(order + _DATATYPES[field.datatype])
        if field.name in ('x', 'y', 'z') and field.count > 1:
            raise SequenceError(f'point field {field.name!r} has count {field.count}: x, y and '
                                f'z must hold one value per point')
        if field.offset < 0 or field.offset + base.itemsize * max(field.count, 1) > point_step:
            raise SequenceError(f'point field {field.name!r} at offset {field.offset} does not '
                                f'fit point_step {point_step}')
        names.append(field.name)
        formats.append(base if field.count <= 1 else (base, (field.count,)))
        offsets.append(field.offset)
    try:
        return np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                         'itemsize': point_step})
    except ValueError as err:
        raise SequenceError(f'point fields do not fit point_step {point_step}: {err}') from None


def cloud_to_array(msg: Any) -> np.ndarray:
    """Return the points of ``msg`` as a flat structured array; NaN/inf xyz points dropped."""
    if msg.point_step <= 0:
        raise SequenceError(f'point cloud has point_step {msg.point_step}: must be > 0')
    dtype = cloud_dtype(msg.fields, msg.point_step, bool(msg.is_bigendian))
    n_rows, width = int(msg.height), int(msg.width)
    data = np.frombuffer(msg.data, dtype=np.uint8)
    if data.size < n_rows * msg.row_step or msg.row_step < width * msg.point_step:
        raise SequenceError(f'point cloud data has {data.size} bytes, expected '
                            f'{n_rows} rows of {msg.row_step} bytes')
    rows = data[:n_rows * msg.row_step].reshape(n_rows, msg.row_step)[:, :width * msg.point_step]
    points = np.ascontiguousarray(rows).view(dtype).reshape(-1)
    if points.dtype.names and {'x', 'y', 'z'} <= set(points.dtype.names):
        finite = np.isfinite(points['x']) & np.isfinite(points['y']) & np.isfinite(points['z'])
        if not finite.all():
            points = points[finite]
    return points


def point_fields(dtype: np.dtype) -> list[tuple[str, int, int, int]]:
    """(name, offset, datatype code, count) of each field of a structured point dtype."""
    out = []
    for name in dtype.names or ():
        sub, offset = dtype.fields[name][:2]
        base, count = (sub.base, int(np.prod(sub.shape))) if sub.shape else (sub, 1)
        code = _CODES.get(base.kind + str(base.itemsize))
        if code is None:
            raise SequenceError(f'point field {name!r} has dtype {base}, not a PointField type')
        out.append((name, int(offset), code, count))
    return out


def is_bigendian(dtype: np.dtype) -> bool:
    """Tell whether the fields of ``dtype`` are big-endian."""
    return any(dtype.fields[n][0].base.byteorder == '>' for n in dtype.names or ())


def xyz(points: np.ndarray) -> np.ndarray:
    """(N, 3) float64 positions of a structured point array."""
    names = points.dtype.names or ()
    if not {'x', 'y', 'z'} <= set(names):
        raise SequenceError(f'point cloud has no x, y, z fields (fields: {", ".join(names)})')
    return np.column_stack([points['x'], points['y'], points['z']]).astype(np.float64)


def beyond(points: np.ndarray, range_m: float) -> tuple[int, float] | None:
    """How many points lie farther than ``range_m`` from the sensor, and the farthest; None
    when none does."""
    ranges = np.linalg.norm(xyz(points), axis=1)
    far = ranges > range_m
    return (int(far.sum()), float(ranges.max())) if far.any() else None


def copy(points: np.ndarray) -> np.ndarray:
    """A copy whose padding bytes are zero: numpy copies a structured array field by field
    and leaves the gaps between fields as they were in memory, so a scan's bytes (the
    message's ``data``) would differ from one read to the next (``zeros_like`` too: it
    fills field by field; ``zeros`` is zeroed memory)."""
    out = np.zeros(points.shape, points.dtype)
    out[...] = points
    return out


def with_xyz(points: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Copy of ``points`` with x, y, z replaced by ``positions`` (N x 3; other fields kept)."""
    out = copy(points)
    for axis, name in enumerate('xyz'):
        out[name] = positions[:, axis]
    return out
