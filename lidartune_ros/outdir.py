"""The output directory of a command (``--out``, ``OUT_DIR``)."""

import contextlib
import fcntl
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from lidartune_ros.errors import ConfigError


def output_dir(out: Path) -> Path:
    """``out``, made if it is not there, taking files; else one ConfigError."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=out).close()
    except OSError as err:
        raise ConfigError(f'--out {out}: not writable: {err.strerror}') from None
    return out


LOCK = '.lidartune.lock'


@contextlib.contextmanager
def locked(out: Path) -> Iterator[None]:
    """``out`` for this process alone while the block runs (released however it ends, a
    kill included); another holding it is one ConfigError naming it."""
    with open(out / LOCK, 'a+') as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.seek(0)
            holder = lock.read().strip() or 'another process'
            raise ConfigError(f'--out {out}: a tune is running on it ({holder}); wait for it '
                              f'to end, or give another --out') from None
        lock.seek(0)
        lock.truncate()
        lock.write(f'pid {os.getpid()}')
        lock.flush()
        yield
