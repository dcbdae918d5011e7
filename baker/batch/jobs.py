"""One batch job: check it, plan it (skip, fail early or bake), bake it
under its output lock, clean up after it."""

from __future__ import annotations

import fcntl
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from ..bake import bake
from ..cache.keys import file_digest
from ..errors import BakeInputError, BakeWriteError
from ..io.files import sweep_temps_of
from ..io.mesh import check_mesh_path
from ..io.mesh_writers import default_mesh_out, mesh_format
from ..io.textures import texture_format, texture_outputs
from ..params import BakeParams
from ..patterns import is_file_pattern
from ..unwrap.udim import PATTERN, tile_path, tile_regex, tile_sibling
from .keys import job_key, job_params
from .manifest import Job
from .sidecar import check_outputs, remove_sidecar, sidecar_path, write_sidecar

LOCK_SUFFIX = ".bake-lock"


def error_line(exc: BaseException) -> str:
    """One line for a job's report (input errors without their type)."""
    text = str(exc).strip()
    line = text.splitlines()[0] if text else ""
    if isinstance(exc, BakeInputError | BakeWriteError):
        return line[:500]
    return f"{type(exc).__name__}: {line[:500]}"


def failed_report(job: Job, error: str, seconds: float | None,
                  bad_input: bool = False) -> dict:
    return {"index": job.index, "out": job.out, "mesh": job.mesh, "status": "failed",
            "seconds": seconds, "error": error, "bad_input": bad_input, "warnings": []}


def retry_wanted(job: Job, report: dict, attempt: int) -> bool:
    """Whether a failed job gets another attempt: bad input fails the same way
    every time; a crash, a time-out or an internal error may not."""
    return attempt <= job.retries and not report.get("bad_input")


def lock_path(out: str) -> str:
    folder, name = os.path.split(out)
    return os.path.join(folder, f".{name}{LOCK_SUFFIX}")


def mesh_out_of(job: Job) -> str:
    return default_mesh_out(job.out) if job.mesh_out is None else job.mesh_out


def job_files(job: Job, params: BakeParams | None) -> list[str]:
    """Every file the job writes: the texture and its siblings (known only
    with valid params), the UV mesh and its companions, its key and lock files."""
    aovs = () if params is None else tuple(o for o in params.outputs if o != "color")
    try:
        if params is not None and params.udim:
            # the tile count is known only after packing: the files' pattern
            # (check_collisions matches other jobs' files against it)
            files = texture_outputs(tile_path(job.out, PATTERN), aovs, tile_sibling)
        else:
            files = texture_outputs(job.out, aovs)
    except BakeInputError:
        files = [job.out]
    mesh_out = mesh_out_of(job)
    if mesh_out:
        try:
            files += mesh_format(mesh_out).outputs(mesh_out)
        except BakeInputError:  # the job fails on it; still, nobody else may write there
            files.append(mesh_out)
    return files + [sidecar_path(job.out), lock_path(job.out)]


def check_job(job: Job) -> BakeParams:
    """The job's parameters, once its inputs and output names are valid
    (BakeInputError otherwise); nothing is read beyond the mesh's metadata."""
    params = job_params(job)
    check_mesh_path(job.mesh)
    texture_format(job.out)
    if mesh_out_of(job):
        mesh_format(mesh_out_of(job)).check_available(mesh_out_of(job))
    return params


def sweep_stale_temps(job: Job) -> int:
    """Delete temporary files a killed run left beside this job's outputs
    (and their siblings) whose writer process is gone.  Returns how many
    were removed."""
    return sweep_temps_of([f for f in job_files(job, None) if f != lock_path(job.out)])


def check_collisions(jobs: list[Job], params: list[BakeParams | BakeInputError]) -> None:
    """BakeInputError (one line naming both jobs) if two jobs write one file,
    or a job writes a file another job reads as its mesh: found up front,
    before anything is baked."""
    writer: dict[str, Job] = {}
    for job, p in zip(jobs, params, strict=True):
        for f in job_files(job, None if isinstance(p, BakeInputError) else p):
            other = writer.setdefault(os.path.normcase(f), job)
            if other is not job:
                raise BakeInputError(
                    f"{other.label(with_out=True)} and {job.label(with_out=True)} both "
                    f"write {job.rel(f)}: "
                    "give one of them another out or mesh_out (or no_mesh_out = true)")
    _check_tile_collisions(writer)
    for job in jobs:
        other = writer.get(os.path.normcase(job.mesh))
        if other is not None:
            raise BakeInputError(
                f"{other.label(with_out=True)} writes "
                f"{job.rel(job.mesh)}, the mesh {job.label()} reads")


def _check_tile_collisions(writer: dict[str, Job]) -> None:
    """BakeInputError if a file of one job is a tile another job's --udim
    may write (its pattern ``<stem>.<UDIM>.<ext>`` with any tile number)."""
    patterns = [(tile_regex(f), f, job) for f, job in writer.items() if PATTERN in f]
    for pattern, name, owner in patterns:
        for f, job in writer.items():
            if job is not owner and pattern.fullmatch(f):
                raise BakeInputError(
                    f"{owner.label(with_out=True)} (--udim: {owner.rel(name)}) and "
                    f"{job.label(with_out=True)} both write {job.rel(f)}: "
                    "give one of them another out")


def plan_job(job: Job, params: BakeParams | BakeInputError, refresh: bool = True) -> dict:
    """Check a job in the calling process: {"status": "todo", "key": ...},
    or a finished report ("skipped", or "failed" for a bad parameter or a
    missing mesh).  `params`: check_job's answer, or the error it raised."""
    report = {"index": job.index, "out": job.out, "mesh": job.mesh}
    if isinstance(params, BakeInputError):
        return failed_report(job, error_line(params), 0.0, bad_input=True)
    try:
        key = job_key(job, params, file_digest(job.mesh))
    except OSError as exc:
        return failed_report(job, f"cannot read {job.mesh}: {exc.strerror}", 0.0, True)
    if not job.force:
        fresh, doc = check_outputs(job.out, key, refresh=refresh)
        if fresh:
            return {**report, **_skipped(job, doc), "key": key}
    return {**report, "status": "todo", "key": key}


def _skipped(job: Job, doc: dict) -> dict:
    folder = os.path.dirname(job.out)
    return {"status": "skipped", "seconds": 0.0, "error": None,
            "warnings": list(doc.get("warnings", [])),
            "outputs": [os.path.join(folder, i["path"]) for i in doc["outputs"]]}


@contextmanager
def output_lock(out: str) -> Iterator[None]:
    """Claim a job's outputs: an flock on a hidden file beside the texture,
    which the operating system drops when its holder dies (SIGKILL too), so
    two batches on one manifest bake each job once and a crash never leaves
    a stale lock.  The file itself stays (removing it would race)."""
    os.makedirs(os.path.dirname(out), exist_ok=True)
    fd = os.open(lock_path(out), os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def run_job(job: Job, key: str) -> dict:
    """Bake one job (in a worker process or a Dask task); never raises.

    Under the job's output lock it first looks again: another batch, or an
    earlier attempt of this one whose result was lost (a Dask worker that
    died after the bake), may have baked it meanwhile."""
    t0 = time.perf_counter()
    report: dict[str, Any] = {"index": job.index, "out": job.out, "mesh": job.mesh}
    try:
        with output_lock(job.out):
            fresh, doc = check_outputs(job.out, key, run=job.run if job.force else None)
            if fresh:
                return {**report, **_already_done(job, doc)}
            # an earlier attempt's worker, killed mid-job, left its temporaries
            sweep_stale_temps(job)
            report.update(_bake(job, key))
    except BaseException as exc:  # noqa: BLE001 - a job's failure is its report
        if isinstance(exc, KeyboardInterrupt | SystemExit):
            raise
        report.update(status="failed", error=error_line(exc), warnings=[],
                      bad_input=isinstance(exc, BakeInputError))
    report["seconds"] = round(time.perf_counter() - t0, 4)
    return report


def _already_done(job: Job, doc: dict) -> dict:
    """The report of a job found up to date under its lock."""
    done = _skipped(job, doc)
    if doc.get("run") == job.run:  # this run baked it; the result was lost
        done.update(status="baked", recomputed=True)
    else:
        done["note"] = "baked meanwhile by another batch"
    return done


def _bake(job: Job, key: str) -> dict:
    params = job_params(job)
    if is_file_pattern(params):
        # the pattern file is read again here: keyed by the content baked,
        # should it have changed since the batch was planned
        key = job_key(job, params, file_digest(job.mesh))
    remove_sidecar(job.out)
    for folder in {os.path.dirname(job.out), os.path.dirname(job.mesh_out or job.out)}:
        os.makedirs(folder, exist_ok=True)
    result = bake(job.mesh, job.out, mesh_out=job.mesh_out, params=params,
                  cache=job.cache, cache_dir=job.cache_dir)
    write_sidecar(job.out, key, result.outputs, run=job.run, warnings=result.warnings)
    return dict(status="baked", error=None, outputs=result.outputs, stages=result.stages,
                warnings=result.warnings, kernel_build_seconds=round(result.build_seconds, 4),
                build_log=result.build_log,
                timings={k: round(v, 4) for k, v in result.timings.items()})
