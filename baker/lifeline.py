"""A child process that dies with its parent.

Batch workers and their xatlas subprocesses must never outlive the batch
that started them (a killed batch whose worker goes on writing outputs
after the kill breaks the "old whole file or new whole file" rule).  On
Linux the kernel does it: ``PR_SET_PDEATHSIG`` sends SIGKILL the moment the
parent exits, SIGKILL included.  Elsewhere a daemon thread polls
``os.getppid()`` (a dead parent's children are re-parented) and exits.
A child arms the guard before anything else it imports (NumPy, xatlas: seconds
on a loaded machine), so a parent killed while its child starts takes the child
along at once, and one that died before the guard was armed is noticed by it.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1
POLL_SECONDS = 0.2
# the parent's pid, passed to a child in its environment, so a parent that
# died before the guard was armed is noticed too
PARENT_ENV = "BAKER_PARENT_PID"


def _set_pdeathsig() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(POLL_SECONDS)
    os._exit(1)  # no cleanup handlers: they could write


def die_with_parent(parent: int | None = None) -> None:
    """Arm the guard in this process.  `parent`: the pid expected as parent
    (default $BAKER_PARENT_PID, else the current parent)."""
    if parent is None:
        env = os.environ.get(PARENT_ENV, "")
        parent = int(env) if env.isdigit() else os.getppid()
    _set_pdeathsig()
    if os.getppid() != parent:  # it died before the guard was armed
        os._exit(1)
    # the poll is the guard where prctl is missing, and costs nothing where not
    threading.Thread(target=_watch, args=(parent,), daemon=True, name="lifeline").start()


def child_env(env: dict[str, str] | None = None) -> dict[str, str]:
    """`env` (default os.environ) with this process as the expected parent."""
    out = dict(os.environ if env is None else env)
    out[PARENT_ENV] = str(os.getpid())
    return out
