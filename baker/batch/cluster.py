"""Batch jobs as tasks on a Dask distributed cluster (``--scheduler ADDRESS``)."""

from __future__ import annotations

import secrets
from collections.abc import Callable

from ..errors import BakeInputError
from .jobs import error_line, failed_report, run_job
from .manifest import Job


def run_dask(todo: list[tuple[Job, str]], address: str, on_done: Callable[[dict], None]) -> None:
    """Run (job, key) pairs as tasks on the Dask scheduler at `address`."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise BakeInputError(
            "--scheduler needs Dask: pip install 'brick-baker[dask]' (dask and distributed)"
        ) from None
    try:
        client = Client(address, timeout=30)
    except (OSError, TimeoutError) as exc:
        raise BakeInputError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:
        futures = {}
        for job, key in todo:
            fut = client.submit(run_job, job, key, pure=False,
                                key=f"bake-{job.index}-{secrets.token_hex(4)}")
            futures[fut] = job
        for fut in as_completed(futures):
            job = futures[fut]
            try:
                report = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, lost connection, ...
                report = failed_report(job, f"Dask task failed: {error_line(exc)}", None)
            on_done(report)
    finally:
        client.close()
