"""One batch job: plan it (skip, fail early or bake), bake it, clean up after it."""

from __future__ import annotations

import os
import time
from typing import Any

from ..bake import bake
from ..cache.keys import file_digest
from ..errors import BakeInputError
from ..files import sweep_temps_of
from ..mesh_writers import default_mesh_out, mesh_format
from .keys import job_key, job_params
from .manifest import Job
from .sidecar import is_up_to_date, remove_sidecar, sidecar_path, write_sidecar


def error_line(exc: BaseException) -> str:
    """One line for a job's report (input errors without their type)."""
    text = str(exc).strip()
    line = text.splitlines()[0] if text else ""
    if isinstance(exc, BakeInputError):
        return line[:500]
    return f"{type(exc).__name__}: {line[:500]}"


def failed_report(job: Job, error: str, seconds: float | None) -> dict:
    return {"index": job.index, "out": job.out, "mesh": job.mesh, "status": "failed",
            "seconds": seconds, "error": error}


def job_outputs(job: Job) -> list[str]:
    """The job's texture, sidecar and UV mesh files (not the extra outputs,
    which are named after the texture)."""
    finals = [job.out, sidecar_path(job.out)]
    mesh_out = default_mesh_out(job.out) if job.mesh_out is None else job.mesh_out
    if mesh_out:
        try:
            finals += mesh_format(mesh_out).outputs(mesh_out)
        except BakeInputError:  # the bake will say so; nothing of it was written
            finals.append(mesh_out)
    return finals


def sweep_stale_temps(job: Job) -> int:
    """Delete temporary files a killed run left beside this job's outputs
    (and their siblings) whose writer process is gone.  Returns how many
    were removed."""
    return sweep_temps_of(job_outputs(job))


def plan_job(job: Job, force: bool) -> dict:
    """Check a job in the calling process: {"status": "todo", "key": ...},
    or a finished report ("skipped", or "failed" for a bad parameter or a
    missing mesh)."""
    report = {"index": job.index, "out": job.out, "mesh": job.mesh}
    try:
        params = job_params(job)
        if not os.path.isfile(job.mesh):
            raise BakeInputError(f"mesh file not found: {job.mesh}")
        key = job_key(job, params, file_digest(job.mesh))
    except (BakeInputError, OSError) as exc:
        return failed_report(job, error_line(exc), 0.0)
    if not force and is_up_to_date(job.out, key):
        return {**report, "status": "skipped", "seconds": 0.0, "error": None, "key": key}
    return {**report, "status": "todo", "key": key}


def run_job(job: Job, key: str) -> dict:
    """Bake one job (in a worker process or a Dask task); never raises."""
    t0 = time.perf_counter()
    report: dict[str, Any] = {"index": job.index, "out": job.out, "mesh": job.mesh}
    try:
        params = job_params(job)
        remove_sidecar(job.out)
        for folder in {os.path.dirname(job.out), os.path.dirname(job.mesh_out or job.out)}:
            os.makedirs(folder, exist_ok=True)
        result = bake(job.mesh, job.out, mesh_out=job.mesh_out, params=params,
                      cache=job.cache, cache_dir=job.cache_dir)
        write_sidecar(job.out, key, result.outputs)
        report.update(
            status="baked", seconds=round(time.perf_counter() - t0, 4), error=None,
            outputs=result.outputs, stages=result.stages, warnings=result.warnings,
            kernel_build_seconds=round(result.build_seconds, 4),
            timings={k: round(v, 4) for k, v in result.timings.items()},
        )
    except BaseException as exc:  # noqa: BLE001 - a job's failure is its report
        if isinstance(exc, KeyboardInterrupt | SystemExit):
            raise
        report.update(status="failed", seconds=round(time.perf_counter() - t0, 4),
                      error=error_line(exc))
    return report
