"""The per-run bar on a terminal, nothing in a log."""

import io
import time

from lidartune_ros.progress import scan_bar


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_a_bar_over_the_scans_with_the_study_eta():
    stream = Terminal()
    with scan_bar(30, 'trial 0 (baseline) urban', 'study ETA 3m10s', stream) as tick:
        tick(10)
        time.sleep(0.2)  # tqdm redraws at most every 0.1 s
        tick(30)
        shown = stream.getvalue()
    assert 'trial 0 (baseline) urban' in shown and '30/30 scans' in shown
    assert 'study ETA 3m10s' in shown


def test_a_log_file_gets_nothing():
    stream = io.StringIO()
    with scan_bar(30, 'trial 1 urban', 'study ETA 1m00s', stream) as tick:
        tick(15)
    assert stream.getvalue() == ''
