"""The output directory of a command (``--out``, ``OUT_DIR``)."""

import tempfile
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
