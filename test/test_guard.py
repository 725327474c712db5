"""The guard between the tuner and a node: it passes SIGINT on, ends with the node, and kills
what the node leaves behind; a node held stopped is continued to act on the tuner's SIGINT."""

import os
import signal
import subprocess
import sys
import time

from lidartune_ros.guard import GRACE_S

from conftest import alive, wait_for

# Prints its pid and its child's, then waits; SIGINT ends it with code 3 (its child stays).
NODE = '''
import signal, subprocess, sys, time
child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],
                         stderr=subprocess.DEVNULL)  # SIGINT may catch it starting up
signal.signal(signal.SIGINT, lambda *_: sys.exit(3))
print(child.pid, flush=True)
time.sleep(60)
'''
STUBBORN = NODE.replace('lambda *_: sys.exit(3)', 'signal.SIG_IGN')


def _guarded(script: str) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([sys.executable, '-m', 'lidartune_ros.guard', sys.executable, '-c',
                             script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, int(proc.stdout.readline())


def test_sigint_reaches_the_node_and_the_guard_ends_with_it():
    proc, grandchild = _guarded(NODE)
    start = time.monotonic()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(10) == 3  # the node's own code
    assert time.monotonic() - start < GRACE_S / 2, 'waited out the grace after the node ended'
    assert wait_for(lambda: not alive([grandchild]), 5), 'the node\'s child was left behind'
    assert proc.stderr.read() == ''


def test_a_node_that_ignores_sigint_is_killed_after_the_grace():
    proc, grandchild = _guarded(STUBBORN)
    start = time.monotonic()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(GRACE_S + 10) == -signal.SIGKILL  # as the node died
    assert time.monotonic() - start >= GRACE_S - 0.1
    assert wait_for(lambda: not alive([grandchild]), 5)
    assert proc.stderr.read() == ''  # no traceback


def test_a_stopped_node_is_continued_to_act_on_its_sigint(tmp_path):
    """A node held by SIGSTOP (a debugger, Ctrl+Z) ends on the tuner's SIGINT at once, not
    after the SIGINT's and the SIGTERM's waits."""
    from lidartune_ros.ros.target import NodeProcess
    node = NodeProcess([sys.executable, '-c', NODE], {}, tmp_path / 'node.log')
    assert wait_for(lambda: (tmp_path / 'node.log').read_text().strip(), 10)  # its handler set
    os.killpg(node.proc.pid, signal.SIGSTOP)  # the guard and the node: a session of its own
    start = time.monotonic()
    node.stop(timeout_s=5.0)
    assert time.monotonic() - start < 2.5, 'waited out a signal it could not act on'
    assert node.proc.returncode == 3  # through the node's own SIGINT handler
