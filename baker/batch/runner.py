"""run_batch(): every job of a manifest, skipping those already up to date."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable

from ..cache.policy import sweep_cache_temps
from ..version import __version__
from .cluster import run_dask
from .jobs import plan_job, sweep_stale_temps
from .local import run_local
from .manifest import Job, load_manifest
from .sheet import TILE, write_contact_sheet


def _plan(job_list: list[Job], force: bool) -> tuple[dict[int, dict], list[tuple[Job, str]]]:
    """Clean up after killed runs, then sort the jobs into finished reports
    (skipped, or failed early) and (job, key) pairs to bake."""
    reports: dict[int, dict] = {}
    todo = []
    sweep_cache_temps(job.cache_dir for job in job_list if job.cache)
    for job in job_list:
        sweep_stale_temps(job)
        plan = plan_job(job, force)
        if plan["status"] == "todo":
            todo.append((job, plan["key"]))
        else:
            plan.pop("key", None)
            reports[job.index] = plan
    return reports, todo


def _collector(reports: dict[int, dict], total: int, progress: bool):
    """(on_done, close): record each report, with a tqdm bar on stderr if asked."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=len(reports), unit="job", file=sys.stderr,
                   desc="bake batch")

    def on_done(report: dict) -> None:
        reports[report["index"]] = report
        if bar is not None:
            bar.update(1)
            if report["status"] == "failed":
                bar.write(f"bake batch: failed {report['out']}: {report['error']}")

    close: Callable[[], None] = bar.close if bar is not None else (lambda: None)
    return on_done, close


def run_batch(manifest: str, *, jobs: int = 1, scheduler: str | None = None,
              force: bool = False, cache: bool = True, cache_dir: str | None = None,
              progress: bool = False, contact_sheet: str | None = None,
              sheet_size: tuple[int, int] = TILE) -> dict:
    """Run a manifest; returns the report ({"jobs": [...], "baked": ..., ...}).
    contact_sheet: also draw every finished job's preview into this PNG
    (sheet_size pixels a tile; baker/batch/sheet.py)."""
    t0 = time.perf_counter()
    if cache_dir is not None:
        cache_dir = os.path.abspath(cache_dir)
    job_list = load_manifest(manifest, cache_dir=cache_dir, cache=cache)
    reports, todo = _plan(job_list, force)
    on_done, close = _collector(reports, len(job_list), progress)
    try:
        if todo:
            if scheduler:
                run_dask(todo, scheduler, on_done)
            else:
                run_local(todo, jobs, on_done)
    finally:
        close()
    ordered = [reports[j.index] for j in job_list]
    for r in ordered:
        r.pop("index", None)
    counts = {s: sum(1 for r in ordered if r["status"] == s)
              for s in ("baked", "skipped", "failed")}
    sheet = None
    if contact_sheet:
        sheet = write_contact_sheet(contact_sheet, job_list, ordered, sheet_size)
    return {"jobs": ordered, **counts, "seconds": round(time.perf_counter() - t0, 4),
            "workers": None if scheduler else min(jobs, len(todo)),
            "scheduler": scheduler, "manifest": os.path.abspath(manifest),
            "version": __version__, **({"contact_sheet": sheet} if sheet else {})}
