"""A sequence's scans, read when they are replayed: in memory, or decoded once into a file.

A :class:`CloudFile` holds every scan's points back to back in one file, and an index (JSON
beside it: the point layout, where each scan starts, its stamp and sweep span); a scan is read
from it with one ``pread`` when it is asked for, so a sequence of hours costs the memory of
one scan. Written scan by scan, and renamed into place when whole: a reader never sees half.
"""

import json
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from lidartune_ros.data.point_time import sweep_ns
from lidartune_ros.errors import SequenceError


class Clouds(Protocol):
    """Scans by index, as a read-only sequence of structured point arrays."""

    def __len__(self) -> int: ...

    def __getitem__(self, index: int) -> np.ndarray: ...

    def __iter__(self) -> Iterator[np.ndarray]: ...


def _descr(dtype: np.dtype) -> list:
    return [[name, dtype.fields[name][0].str, dtype.fields[name][1]] for name in dtype.names]


def _dtype(descr: list, itemsize: int) -> np.dtype:
    return np.dtype({'names': [d[0] for d in descr], 'formats': [d[1] for d in descr],
                     'offsets': [d[2] for d in descr], 'itemsize': itemsize})


def sweep_spans_ns(clouds: Clouds) -> np.ndarray:
    """Every scan's sweep span [ns]: kept in a file's index, else read scan by scan."""
    spans = getattr(clouds, 'sweeps_ns', None)
    if spans is not None:
        return np.asarray(spans, dtype=np.int64)
    return np.array([sweep_ns(c) for c in clouds], dtype=np.int64)


class LazyClouds(Sequence):
    """Scans made from ``base`` (another sequence's scans, or their sources) when they are
    read: a sequence of any length costs one scan of memory. Subclasses ``make(index)``."""

    def __init__(self, base: Sequence) -> None:
        self.base = base

    def __len__(self) -> int:
        return len(self.base)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        return self.make(range(len(self))[index])  # IndexError, negatives from the end

    def make(self, index: int) -> np.ndarray:
        raise NotImplementedError


class CloudFile(Sequence):
    """The scans of ``path`` (``path.with_suffix('.json')`` is its index)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        index = json.loads(self.path.with_suffix('.json').read_text())
        self.dtype = _dtype(index['descr'], index['itemsize'])
        self.starts = np.asarray(index['starts'], dtype=np.int64)  # len + 1, in points
        self.stamps_ns = np.asarray(index['stamps_ns'], dtype=np.int64)
        self.sweeps_ns = np.asarray(index['sweeps_ns'], dtype=np.int64)
        self.frame_id = index['frame_id']
        self._fd: int | None = None

    def __len__(self) -> int:
        return len(self.starts) - 1

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        if not -len(self) <= index < len(self):
            raise IndexError(index)
        index %= len(self)
        if self._fd is None:
            self._fd = os.open(self.path, os.O_RDONLY)
        first, last = int(self.starts[index]), int(self.starts[index + 1])
        buffer = bytearray((last - first) * self.dtype.itemsize)
        if os.preadv(self._fd, [buffer], first * self.dtype.itemsize) != len(buffer):
            raise SequenceError(f'{self.path}: scan {index} is cut short (a damaged cache: '
                                f'delete it)')
        return np.frombuffer(buffer, dtype=self.dtype)

    def __del__(self) -> None:
        if self._fd is not None:
            os.close(self._fd)

    def __getstate__(self) -> dict:
        return {**self.__dict__, '_fd': None}

    @classmethod
    def write(cls, path: Path | str, scans: Iterable[tuple[int, np.ndarray]],
              frame_id: Callable[[], str] = lambda: 'lidar') -> 'CloudFile':
        """Write ``(stamp_ns, points)`` scan by scan, every scan in the first one's layout;
        ``frame_id()`` is asked once they are written."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        part = path.with_name(f'.{path.name}.{os.getpid()}.part')
        starts, stamps, sweeps, dtype = [0], [], [], None
        try:
            with open(part, 'wb') as out:
                for i, (stamp, points) in enumerate(scans):
                    if dtype is None:
                        dtype = points.dtype
                    elif points.dtype != dtype:
                        raise SequenceError(f'{path.stem}: scan {i} has the fields '
                                            f'{points.dtype.names}, the first one '
                                            f'{dtype.names}')
                    out.write(np.ascontiguousarray(points).tobytes())
                    starts.append(starts[-1] + len(points))
                    stamps.append(int(stamp))
                    sweeps.append(sweep_ns(points))
            if dtype is None:
                raise SequenceError(f'{path.stem}: no scans')
            index = {'descr': _descr(dtype), 'itemsize': dtype.itemsize, 'starts': starts,
                     'stamps_ns': stamps, 'sweeps_ns': sweeps, 'frame_id': frame_id()}
            index_part = part.with_suffix('.json')
            index_part.write_text(json.dumps(index))
            os.replace(part, path)
            os.replace(index_part, path.with_suffix('.json'))
        finally:
            part.unlink(missing_ok=True)
            part.with_suffix('.json').unlink(missing_ok=True)
        return cls(path)
