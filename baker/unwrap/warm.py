"""Warm xatlas workers: ``--serve`` processes (baker/unwrap/worker.py) kept
between chartings and packs, so that one bake's pack searches, and a batch's
next job, reuse the processes its charting started instead of starting new
ones.

A worker's start (Python, NumPy, xatlas) costs ~0.1 s of CPU, and a small
mesh's unwrap started five of them (two charting workers, three pack
searches): on two cores that was a quarter of a small bake's unwrap
(measured: docs/performance.md, "Previews and batches").  Each worker still holds one
xatlas call at a time, so a crash still costs only that process, which is
never given back: a worker that died, was killed or timed out is ended and
replaced by a fresh one.

The workers are started from one long-lived thread of this process: Linux's
``PR_SET_PDEATHSIG`` (baker/lifeline.py) fires when the *thread* that
started a child ends, so a worker started by a pool thread that then ended
would be killed under its next user.  An idle worker drops what it loaded
(``reset``) and ends itself after worker.IDLE_EXIT_SECONDS idle; one idle
for REUSE_SECONDS is ended here instead of reused, so none is taken just as
it goes.  At most ``len(usable_cpus()) + 1`` wait (a small mesh's three pack
searches on two CPUs).
"""

from __future__ import annotations

import atexit
import collections
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

from ..lifeline import child_env
from .worker import IDLE_EXIT_SECONDS

# An idle worker older than this is ended, not reused: it is about to end
# itself (worker.IDLE_EXIT_SECONDS).
REUSE_SECONDS = 0.75 * IDLE_EXIT_SECONDS

WORKER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "worker.py")


def usable_cpus() -> list[int]:
    """The CPUs this process may run on (its affinity: `taskset`, a
    container's cpuset), or range(os.cpu_count()) where that is unknown."""
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))
    return list(range(os.cpu_count() or 1))


def worker_cpus(count: int) -> list[int | None]:
    """The CPU each of `count` concurrent xatlas worker processes keeps to
    (``cpu K``), or None for each when they do not fill the CPUs this
    process may use.

    xatlas starts a thread per further CPU in every atlas, and its main
    thread waits for them by spinning (``std::this_thread::yield``), so
    workers that already fill the CPUs only lose to their own threads: a
    process left unpinned spends more CPU time for about the same wall time,
    CPU the other workers then lack (measured: docs/unwrap.md,
    Measurements).  With CPUs to spare, xatlas keeps its threads."""
    cpus = usable_cpus() if hasattr(os, "sched_getaffinity") else []
    if count < 2 or len(cpus) < 2 or count < len(cpus):
        return [None] * count
    return [cpus[k % len(cpus)] for k in range(count)]


def worker_command(mode: list[str], cpu: int | None) -> list[str]:
    """The command line of an xatlas worker (baker/unwrap/worker.py) kept
    to `cpu` (None: any)."""
    return [sys.executable, WORKER, *([] if cpu is None else ["--cpu", str(cpu)]), *mode]


def worker_env() -> dict[str, str]:
    """The environment of an xatlas worker: this process as the parent it
    dies with (lifeline.child_env: a batch worker's own environment names
    the batch, and a worker that finds another parent than the one named
    exits at once), and NumPy's BLAS on one thread (a worker does no linear
    algebra, and OpenBLAS' thread pool costs 0.08 CPU-s at every start:
    import numpy and xatlas 0.06 CPU-s instead of 0.14)."""
    return {**child_env(), "OPENBLAS_NUM_THREADS": "1"}


class Worker:
    """One ``--serve`` worker process and the last lines of its stderr,
    read by a thread of its own so that a long-lived worker's warnings never
    fill the pipe."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        self.killed = False  # by kill(): never given back
        self.timed_out = False  # ask() ran past its budget
        self._ended: tuple[int, str] | None = None
        self._tail: collections.deque[str] = collections.deque(maxlen=8)
        self._drain = threading.Thread(target=self._read_stderr, daemon=True,
                                       name="xatlas-worker-stderr")
        self._drain.start()

    def _read_stderr(self) -> None:
        try:
            for line in self.proc.stderr:
                self._tail.append(line)
        except (OSError, ValueError):
            pass

    def send(self, lines: str) -> None:
        """Write `lines` to the worker (OSError if it has gone)."""
        self.proc.stdin.write(lines)
        self.proc.stdin.flush()

    def ask(self, lines: str, budget: float) -> str:
        """Send `lines` and read the worker's one-line answer: '' if it
        died, or was killed after `budget` seconds (``timed_out``)."""

        def overran() -> None:
            self.timed_out = True
            self.kill()

        killer = threading.Timer(budget, overran)
        killer.start()
        try:
            self.send(lines)
            return self.proc.stdout.readline()
        except (BrokenPipeError, OSError, ValueError):
            return ""
        finally:
            killer.cancel()

    def kill(self) -> None:
        self.killed = True
        self.proc.kill()

    def end(self) -> tuple[int, str]:
        """Close its input, wait for it (killed if it does not end within
        5 s), close its pipes: (exit status, the end of its stderr).  Once
        ended, the same answer again."""
        if self._ended is not None:
            return self._ended
        try:
            self.proc.stdin.close()
        except (BrokenPipeError, OSError):
            pass
        try:
            rc = self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.kill()
            rc = self.proc.wait()
        self._drain.join(timeout=5.0)
        self.proc.stdout.close()
        self._ended = (rc, "".join(self._tail))
        return self._ended

    def alive(self) -> bool:
        return not self.killed and self.proc.poll() is None


class Pool:
    """Idle workers of this process, and the thread that starts them."""

    def __init__(self, most: int):
        self.most = most
        self.pid = os.getpid()
        self.lock = threading.Lock()
        self.idle: list[tuple[Worker, float]] = []
        self.starter = ThreadPoolExecutor(1, thread_name_prefix="xatlas-worker-start")

    def _start(self) -> Worker:
        proc = subprocess.Popen(start_command(), env=worker_env(), stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        return Worker(proc)

    def take(self, cpu: int | None) -> Worker:
        """An idle worker, else a new one, kept to `cpu` (None: any CPU)."""
        now, got, stale = time.monotonic(), None, []
        with self.lock:
            while self.idle and got is None:
                w, since = self.idle.pop()
                if w.alive() and now - since < REUSE_SECONDS:
                    got = w
                else:
                    stale.append(w)
        for w in stale:
            w.end()
        if got is not None:
            try:
                got.send(f"cpu {'-' if cpu is None else cpu}\n")
                return got
            except (BrokenPipeError, OSError, ValueError):
                got.end()
        w = self.starter.submit(self._start).result()
        if cpu is not None:
            w.send(f"cpu {cpu}\n")
        return w

    def give(self, w: Worker) -> None:
        """A worker its user is done with: kept idle if it is healthy and
        there is room, else ended."""
        keep = False
        if w.alive() and not w.timed_out:
            try:
                w.send("reset\n")
                keep = True
            except (BrokenPipeError, OSError, ValueError):
                pass
        if keep:
            with self.lock:
                if len(self.idle) < self.most:
                    self.idle.append((w, time.monotonic()))
                    return
        w.end()

    def clear(self) -> None:
        """End every idle worker."""
        with self.lock:
            idle, self.idle = self.idle, []
        for w, _ in idle:
            w.end()


def start_command() -> list[str]:
    """The command line a worker starts with (unpinned: ``take`` pins it)."""
    return worker_command(["--serve"], None)


_POOL: Pool | None = None
_POOL_LOCK = threading.Lock()


def pool() -> Pool:
    """This process' pool (a fresh one in a forked child: the parent's
    workers are not its children)."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None or _POOL.pid != os.getpid():
            _POOL = Pool(len(usable_cpus()) + 1)
        return _POOL


def take(cpu: int | None = None) -> Worker:
    return pool().take(cpu)


def give(w: Worker) -> None:
    pool().give(w)


def clear() -> None:
    """End every idle worker of this process (tests that change how
    workers start call it first, so that none started before is reused)."""
    if _POOL is not None and _POOL.pid == os.getpid():
        _POOL.clear()


# idle workers reaped at exit (they end at their input's end, or already
# did when the starter thread ended): none is left a zombie or warned of
atexit.register(clear)
