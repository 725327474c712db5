"""keep_freed_memory: a freed large block serves the next allocation without new pages."""

import subprocess
import sys

import pytest

PROBE = """
import resource, sys
import numpy as np
from lidartune_ros.heap import keep_freed_memory
if sys.argv[1] == 'keep':
    assert keep_freed_memory()
faults = []
for _ in range(5):  # a sweep's temporaries: allocated, filled, freed, again
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    blocks = [np.ones(4 << 20, np.float32) for _ in range(3)]  # 3 x 16 MB at once
    del blocks
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(sum(faults[1:]))
"""


def _faults(mode: str) -> int:
    out = subprocess.run([sys.executable, '-c', PROBE, mode], check=True, capture_output=True,
                         text=True)
    return int(out.stdout)


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='glibc malloc')
def test_freed_blocks_are_reused_without_page_faults():
    pages = (16 << 20) // 4096
    assert _faults('default') >= pages // 2  # the heap top trimmed, then faulted in again
    assert _faults('keep') < pages // 10
