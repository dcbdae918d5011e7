"""Batch jobs on local worker processes.

Workers are started with *spawn*, never fork, since OpenCL state does not
survive a fork; a worker that dies (a crash in native code) fails its job
alone and is replaced.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import time
from collections.abc import Callable
from multiprocessing.connection import wait
from typing import Any

from .jobs import failed_report, run_job
from .manifest import Job

Task = Callable[[Job, str], dict]
Item = tuple[Job, str]


def _worker_loop(conn, task: Task) -> None:
    """A worker process: receive (job, key), send its report; None ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        job, key = msg
        report = task(job, key)
        try:
            conn.send(report)
        except (BrokenPipeError, OSError):
            return


def _death_message(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the worker process died ({name}) while baking this job"
    return f"the worker process exited with status {exitcode} while baking this job"


class _Pool:
    """Worker processes, each with a pipe and the item it is baking."""

    def __init__(self, todo: list[Item], on_done: Callable[[dict], None], task: Task):
        self.ctx = mp.get_context("spawn")
        self.queue = list(reversed(todo))
        self.on_done, self.task = on_done, task
        self.workers: dict[int, tuple[Any, Any, Item | None]] = {}
        self.started: dict[int, float] = {}  # pid -> when its current job was sent

    def start(self) -> int:
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker_loop, args=(child, self.task), daemon=True)
        proc.start()
        child.close()
        self.workers[proc.pid] = (proc, parent, None)
        return proc.pid

    def feed(self, pid: int) -> None:
        """Send the worker its next item, or, with none left, retire it."""
        proc, conn, _ = self.workers[pid]
        if self.queue:
            item = self.queue.pop()
            conn.send(item)
            self.workers[pid] = (proc, conn, item)
            self.started[pid] = time.perf_counter()
        else:
            conn.send(None)
            conn.close()
            proc.join()
            del self.workers[pid]

    def serve(self) -> None:
        """Until every worker is retired: take reports, replace dead workers."""
        while self.workers:
            conns = {w[1]: p for p, w in self.workers.items()}
            sentinels = {w[0].sentinel: p for p, w in self.workers.items()}
            for r in wait(list(conns) + list(sentinels)):
                pid = conns.get(r, sentinels.get(r))
                if pid in self.workers:
                    self._ready(pid, r)

    def _ready(self, pid: int, r) -> None:
        proc, conn, item = self.workers[pid]
        report = None
        if r is conn or conn.poll():
            try:
                report = conn.recv()
            except (EOFError, OSError):
                report = None
        if report is not None:
            self.workers[pid] = (proc, conn, None)
            self.on_done(report)
            self.feed(pid)
            return
        proc.join(timeout=5)
        if not proc.is_alive():
            self._died(pid, item)

    def _died(self, pid: int, item: Item | None) -> None:
        proc, conn, _ = self.workers.pop(pid)
        conn.close()
        if item is not None:
            seconds = time.perf_counter() - self.started.get(pid, time.perf_counter())
            self.on_done(failed_report(item[0], _death_message(proc.exitcode),
                                       round(seconds, 4)))
        if self.queue:
            self.feed(self.start())

    def close(self) -> None:
        for proc, conn, _ in list(self.workers.values()):
            try:
                conn.close()
            except OSError:
                pass
            proc.terminate()
            proc.join(timeout=5)


def run_local(todo: list[Item], jobs: int, on_done: Callable[[dict], None],
              task: Task = run_job) -> None:
    """Run (job, key) pairs on `jobs` spawned worker processes; call
    on_done(report) for each.  A worker that dies fails its own job only
    and is replaced.  `task(job, key) -> report` must be importable (spawn)."""
    pool = _Pool(todo, on_done, task)
    try:
        for _ in range(max(1, min(jobs, len(todo)))):
            pool.start()
        for pid in list(pool.workers):
            pool.feed(pid)
        pool.serve()
    finally:
        pool.close()
