"""Batch jobs on local worker processes.

Each worker is a fresh interpreter running baker/batch/worker.py as ``-m``,
never a fork (OpenCL state does not survive one) nor a re-import of the
caller's main module.  A worker that dies (a crash in native code) or runs
past its job's ``timeout`` fails that job alone and is replaced; a failed job
with ``retries`` left is queued again.  Workers die with this process.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait

from ..lifeline import child_env
from .jobs import failed_report, retry_wanted, run_job
from .manifest import Job

Task = Callable[[Job, str], dict]
Item = tuple[Job, str]


def _death_message(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the worker process died ({name}) while baking this job"
    return f"the worker process exited with status {exitcode} while baking this job"


@dataclass
class _Worker:
    proc: subprocess.Popen
    inbox: Connection
    outbox: Connection
    item: Item | None = None
    started: float = 0.0
    attempt: int = 1

    def deadline(self) -> float | None:
        t = None if self.item is None else self.item[0].timeout
        return None if t is None else self.started + t


# A worker's interpreter arms its die-with-parent guard (baker/lifeline.py,
# loaded by path: it imports no package module) before the package and the
# pipeline load, which take seconds on a loaded machine: a batch killed while
# a worker starts takes the worker along at once.  Then it runs
# ``python -m baker.batch.worker DOWN UP``.
BOOT = ("import importlib.util as u, runpy, sys; "
        "s = u.spec_from_file_location('lifeline', sys.argv[1]); m = u.module_from_spec(s); "
        "s.loader.exec_module(m); m.die_with_parent(); del sys.argv[1]; "
        "runpy.run_module('baker.batch.worker', run_name='__main__', alter_sys=True)")
LIFELINE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "lifeline.py")


def worker_command(down: int, up: int) -> list[str]:
    """The command line of a batch worker reading jobs on fd `down`, reporting on `up`."""
    return [sys.executable, "-c", BOOT, LIFELINE, str(down), str(up)]


def _spawn() -> _Worker:
    down_r, down_w = os.pipe()  # os.pipe() fds are not inherited by other children
    up_r, up_w = os.pipe()
    env = child_env()
    pkg_root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = pkg_root + os.pathsep + env.get("PYTHONPATH", "")
    try:
        proc = subprocess.Popen(
            worker_command(down_r, up_w),
            pass_fds=(down_r, up_w), env=env, stdin=subprocess.DEVNULL,
            stdout=2)  # a worker's stray prints must not mix into a --json stdout
    finally:
        os.close(down_r)
        os.close(up_w)
    w = _Worker(proc, Connection(up_r, writable=False), Connection(down_w, readable=False))
    w.outbox.send(list(sys.path))
    return w


class _Pool:
    """Worker processes and the (job, key, attempt) queue they bake."""

    def __init__(self, todo: list[Item], on_done: Callable[[dict], None], task: Task,
                 on_start: Callable[[Job, int], None] | None = None):
        self.queue = [(job, key, 1) for job, key in reversed(todo)]
        self.on_done, self.task, self.on_start = on_done, task, on_start
        self.workers: list[_Worker] = []

    def start(self) -> None:
        w = _spawn()
        self.workers.append(w)
        self.feed(w)

    def feed(self, w: _Worker) -> None:
        """Send the worker its next item, or, with none left, retire it."""
        if not self.queue:
            self._retire(w, kill=False)
            return
        job, key, attempt = self.queue.pop()
        w.item, w.attempt, w.started = (job, key), attempt, time.monotonic()
        if self.on_start is not None:
            self.on_start(job, attempt)
        try:
            w.outbox.send((self.task, job, key))
        except OSError:  # it died before it could take the job: its report says so
            pass

    def _retire(self, w: _Worker, kill: bool) -> None:
        self.workers.remove(w)
        for conn in (w.outbox, w.inbox):
            conn.close()  # EOF: an idle worker ends by itself
        if kill:
            w.proc.kill()
        w.proc.wait()

    def finish(self, w: _Worker, report: dict) -> None:
        """A job's report: queue it again if it failed with retries left."""
        job, key = w.item
        report["attempts"] = w.attempt
        w.item = None
        if report["status"] == "failed" and retry_wanted(job, report, w.attempt):
            self.queue.append((job, key, w.attempt + 1))
        else:
            self.on_done(report)

    def serve(self) -> None:
        """Until every worker is retired: take reports, replace dead or late workers."""
        while self.workers:
            deadlines = [d for d in (w.deadline() for w in self.workers) if d is not None]
            timeout = None if not deadlines else max(0.0, min(deadlines) - time.monotonic())
            ready = wait([w.inbox for w in self.workers], timeout)
            for w in [w for w in self.workers if w.inbox in ready]:
                self._ready(w)
            now = time.monotonic()
            for w in [w for w in self.workers if (w.deadline() or now + 1) <= now]:
                self._lost(w, f"timed out after {w.item[0].timeout:g} s", kill=True)

    def _ready(self, w: _Worker) -> None:
        try:
            report = w.inbox.recv()
        except (EOFError, OSError):
            w.proc.wait()
            self._lost(w, _death_message(w.proc.returncode), kill=False)
            return
        if "worker_error" in report:
            report = failed_report(w.item[0], report["worker_error"], 0.0)
        self.finish(w, report)
        self.feed(w)

    def _lost(self, w: _Worker, error: str, kill: bool) -> None:
        """The worker died or overran: fail (or retry) its job, replace it."""
        item, seconds = w.item, round(time.monotonic() - w.started, 4)
        self._retire(w, kill=kill)
        if item is not None:
            self.finish(w, failed_report(item[0], error, seconds))
        if self.queue:
            self.start()

    def close(self) -> None:
        for w in list(self.workers):
            self._retire(w, kill=True)


def run_local(todo: list[Item], jobs: int, on_done: Callable[[dict], None],
              task: Task = run_job, on_start: Callable[[Job, int], None] | None = None) -> None:
    """Run (job, key) pairs on `jobs` worker processes; call on_start(job,
    attempt) as each is handed to a worker and on_done(report) as it ends.
    A worker that dies fails its own job only and is replaced.
    `task(job, key) -> report` must be importable by name (it is pickled)."""
    pool = _Pool(todo, on_done, task, on_start)
    try:
        for _ in range(max(1, min(jobs, len(todo)))):
            pool.start()
        pool.serve()
    finally:
        pool.close()
