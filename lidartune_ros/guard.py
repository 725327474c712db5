"""Run a command so that it, and all it starts, dies with the tuner, even by SIGKILL.

    python -m lidartune_ros.guard COMMAND [ARGS ...]

The guard dies with its parent (``PR_SET_PDEATHSIG``), starts COMMAND in a process group of
its own and forwards SIGINT and SIGTERM (the parent's death included) to that whole group, so
a node behind ``ros2 run`` (a grandchild) stops too; after ``GRACE_S`` the group is killed.
It exits as COMMAND did, a death by a signal included.
"""

import ctypes
import os
import signal
import subprocess
import sys

PR_SET_PDEATHSIG = 1
GRACE_S = 3.0


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """In a child: get ``sig`` when the parent dies, even by SIGKILL (Linux only)."""
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(PR_SET_PDEATHSIG, sig)
    except OSError:
        pass


def main(argv: list[str]) -> int:
    if not argv:
        print('usage: python -m lidartune_ros.guard COMMAND [ARGS ...]', file=sys.stderr)
        return 2
    parent = os.getppid()
    die_with_parent()
    if os.getppid() != parent:  # the parent died before the prctl took effect
        return 1
    proc = subprocess.Popen(argv, start_new_session=True, preexec_fn=die_with_parent)

    def kill_group(sig: int) -> None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass

    def forward(sig: int, _frame) -> None:
        # The main thread's proc.wait() returns as soon as COMMAND exits; SIGALRM kills the
        # group if it has not by then (poll() here would never see the exit: wait() holds
        # the lock it needs).
        kill_group(sig)
        if not signal.getitimer(signal.ITIMER_REAL)[0]:
            signal.setitimer(signal.ITIMER_REAL, GRACE_S)

    signal.signal(signal.SIGALRM, lambda _sig, _frame: kill_group(signal.SIGKILL))
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, forward)
    code = proc.wait()
    signal.setitimer(signal.ITIMER_REAL, 0)
    kill_group(signal.SIGKILL)  # what COMMAND left of its group (grandchildren)
    if code < 0:  # die by the same signal, so the tuner sees what the node saw
        if -code != signal.SIGKILL:  # its disposition is fixed
            signal.signal(-code, signal.SIG_DFL)
        os.kill(os.getpid(), -code)
    return code


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
