"""Batch jobs as tasks on a Dask distributed cluster (``--scheduler ADDRESS``).

The scheduler re-runs a task whose worker died, even after the task had
finished (its result lived on that worker): run_job then finds, under the
job's output lock, the outputs this run wrote and reports the job baked and
``recomputed`` without baking again.  The report's ``retried`` counts such
re-runs (the scheduler's count of workers lost while holding the task),
``attempts`` the client's own retries of failed jobs.
"""

from __future__ import annotations

import dataclasses
import secrets
from collections.abc import Callable

from ..errors import BakeInputError, SchedulerUnreachable
from .jobs import error_line, failed_report, retry_wanted, run_job
from .manifest import Job

Task = Callable[[Job, str], dict]


def run_isolated(task: Task, job: Job, key: str) -> dict:
    """Run a job with a timeout in a local worker process that can be killed
    when it overruns (a Dask task thread cannot be)."""
    from .local import run_local

    done: list[dict] = []
    run_local([(dataclasses.replace(job, retries=0), key)], 1, done.append, task=task)
    return done[0]


def _lost_counts(client, keys: list[str]) -> dict[str, int]:
    """Per task key, how many workers died holding it (the scheduler's view)."""
    def count(dask_scheduler, keys):
        tasks = dask_scheduler.tasks
        return {k: int(tasks[k].suspicious) for k in keys if k in tasks}

    try:
        return client.run_on_scheduler(count, keys=keys)
    except Exception:  # noqa: BLE001 - the count is informative only
        return {}


def _connect(address: str):
    try:
        from distributed import Client
    except ImportError:
        raise BakeInputError(
            "--scheduler needs Dask: pip install 'brick-baker[dask]' (dask and distributed)"
        ) from None
    try:  # how long to try: Dask's distributed.comm.timeouts.connect (30 s by default)
        return Client(address)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerUnreachable(
            f"cannot reach the Dask scheduler at {address}: {error_line(exc)}") from None


def run_dask(todo: list[tuple[Job, str]], address: str, on_done: Callable[[dict], None],
             task: Task = run_job, on_start: Callable[[Job, int], None] | None = None) -> None:
    """Run (job, key) pairs as tasks on the Dask scheduler at `address`;
    on_start(job, attempt) as each is submitted, on_done(report) as it ends."""
    from distributed import as_completed

    client = _connect(address)
    try:
        futures: dict = {}
        pending = as_completed()

        def submit(job: Job, key: str, attempt: int) -> None:
            args = (run_isolated, task, job, key) if job.timeout else (task, job, key)
            fut = client.submit(*args, pure=False,
                                key=f"bake-{job.index}-{secrets.token_hex(4)}")
            futures[fut] = (job, key, attempt)
            pending.add(fut)
            if on_start is not None:
                on_start(job, attempt)

        for job, key in todo:
            submit(job, key, 1)
        for fut in pending:
            job, key, attempt = futures.pop(fut)
            try:
                report = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, lost connection, ...
                report = failed_report(job, f"Dask task failed: {error_line(exc)}", None)
            report["retried"] = _lost_counts(client, [fut.key]).get(fut.key, 0)
            report["attempts"] = attempt
            fut.release()
            if report["status"] == "failed" and retry_wanted(job, report, attempt):
                submit(job, key, attempt + 1)
            else:
                on_done(report)
    finally:
        client.close()
