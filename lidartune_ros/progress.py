"""A trial's progress on a terminal: a bar over each run's scans with the study's ETA (tqdm).

Not a terminal (a log file, CI, a worker): nothing; the log keeps one line per run.
"""

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

from tqdm import tqdm


@contextmanager
def scan_bar(total: int, label: str, note: str = '',
             stream: TextIO | None = None) -> Iterator[Callable[[int], None]]:
    """Yield ``tick(done)`` that moves a bar of ``total`` scans (gone once the run ends)."""
    stream = sys.stderr if stream is None else stream
    if not stream.isatty():
        yield lambda done: None
        return
    with tqdm(total=total, desc=label, unit='scan', leave=False, file=stream,
              dynamic_ncols=True, bar_format='{desc} {bar} {n_fmt}/{total_fmt} scans '
              '[{elapsed}<{remaining}, {rate_fmt}]' + (f' {note}' if note else '')) as bar:
        def tick(done: int) -> None:
            bar.update(done - bar.n)
        yield tick
