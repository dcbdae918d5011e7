"""run_batch(): every job of a manifest, skipping those already up to date.

Report schema (docs/pipelines.md): ``{"schema": REPORT_SCHEMA, "jobs": [...],
"baked", "skipped", "failed", "retried", "seconds", "workers", "scheduler",
"manifest", "version", "dry_run"}``.
"""

from __future__ import annotations

import os
import secrets
import sys
import time
from collections.abc import Callable

from ..cache.policy import sweep_cache_temps
from ..errors import BakeInputError
from ..version import __version__
from .cluster import run_dask
from .events import BatchEvents
from .jobs import check_collisions, check_job, plan_job, sweep_stale_temps
from .local import run_local
from .manifest import Job, load_manifest
from .outputs import write_output_manifest
from .sheet import TILE, SheetViews

REPORT_SCHEMA = 2
DRY_STATUS = {"todo": "bake", "skipped": "skip", "failed": "fail"}


def _check(job_list: list[Job]) -> list:
    """Every job's parameters (or its input error), then the collisions
    between jobs, which stop the batch before anything is written."""
    params: list = []
    for job in job_list:
        try:
            params.append(check_job(job))
        except BakeInputError as exc:
            params.append(exc)
    check_collisions(job_list, params)
    return params


def _plan(job_list: list[Job], params: list, dry_run: bool):
    """Sort the jobs into finished reports (skipped, or failed early) and
    (job, key) pairs to bake; a real run first cleans up after killed runs."""
    reports: dict[int, dict] = {}
    todo = []
    if not dry_run:
        sweep_cache_temps(job.cache_dir for job in job_list if job.cache)
    for job, p in zip(job_list, params, strict=True):
        if not dry_run:
            sweep_stale_temps(job)
        plan = plan_job(job, p, refresh=not dry_run)
        if plan["status"] == "todo" and not dry_run:
            todo.append((job, plan["key"]))
            continue
        plan.pop("key", None)
        if dry_run:
            plan["status"] = DRY_STATUS[plan["status"]]
            plan.setdefault("error", None)
        reports[job.index] = plan
    return reports, todo


def _collector(reports: dict[int, dict], job_list: list[Job], progress: bool,
               events: BatchEvents):
    """(on_done, close): record each report, with a tqdm bar on stderr if asked."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(job_list), initial=len(reports), unit="job", file=sys.stderr,
                   desc="bake batch")

    def on_done(report: dict) -> None:
        reports[report["index"]] = report
        events.job_end(job_list[report["index"]], report)
        if bar is not None:
            bar.update(1)
            if report["status"] == "failed":
                bar.write(f"bake batch: failed {report['out']}: {report['error']}")

    close: Callable[[], None] = bar.close if bar is not None else (lambda: None)
    return on_done, close


def run_batch(manifest: str | os.PathLike, *, jobs: int = 1, scheduler: str | None = None,
              force: bool = False, cache: bool = True,
              cache_dir: str | os.PathLike | None = None, progress: bool = False,
              dry_run: bool = False, events: BatchEvents | None = None,
              output_manifest: str | os.PathLike | None = None,
              contact_sheet: str | os.PathLike | None = None,
              sheet_size: tuple[int, int] = TILE) -> dict:
    """Run a manifest; returns the report ({"jobs": [...], "baked": ..., ...}).
    dry_run: check everything and say per job bake / skip / fail, writing nothing.
    contact_sheet: also draw every finished job's preview into this PNG
    (sheet_size pixels a tile; baker/batch/sheet.py)."""
    t0 = time.perf_counter()
    manifest = os.fspath(manifest)
    events = events or BatchEvents()
    if cache_dir is not None:
        cache_dir = os.path.abspath(os.fspath(cache_dir))
    job_list = load_manifest(manifest, cache_dir=cache_dir, cache=cache)
    run = secrets.token_hex(8)
    for job in job_list:
        job.run, job.force = run, force
    reports, todo = _plan(job_list, _check(job_list), dry_run)
    events.emit("batch_start", manifest=os.path.abspath(manifest), jobs=len(job_list),
                run=run, dry_run=dry_run, version=__version__)
    for r in reports.values():
        events.job_end(job_list[r["index"]], r)
    on_done, close = _collector(reports, job_list, progress, events)
    # each job's view is drawn as it finishes, while the others bake
    sheet = SheetViews(sheet_size) if contact_sheet and not dry_run else None
    if sheet is not None:
        for r in reports.values():
            sheet.add(job_list[r["index"]], r)
        done = on_done

        def on_done(report: dict) -> None:
            done(report)
            sheet.add(job_list[report["index"]], report)
    try:
        if todo and scheduler:
            run_dask(todo, scheduler, on_done, on_start=events.job_start)
        elif todo:
            run_local(todo, jobs, on_done, on_start=events.job_start)
    except BaseException:
        if sheet is not None:
            sheet.close()
        raise
    finally:
        close()
    for job, _ in todo:  # what workers killed mid-job left (a retry sweeps its own)
        sweep_stale_temps(job)
    report = _summary(job_list, reports, manifest, scheduler, jobs, len(todo), dry_run)
    report["seconds"] = round(time.perf_counter() - t0, 4)
    events.emit("batch_end", **{k: v for k, v in report.items() if k not in ("jobs", "schema")})
    if output_manifest is not None and not dry_run:
        write_output_manifest(output_manifest, job_list, report["jobs"])
    if sheet is not None:
        try:
            report["contact_sheet"] = sheet.write(os.fspath(contact_sheet), job_list)
        finally:
            sheet.close()
    return report


def _summary(job_list: list[Job], reports: dict[int, dict], manifest: str,
             scheduler: str | None, jobs: int, todo: int, dry_run: bool) -> dict:
    ordered = [reports[j.index] for j in job_list]
    for r in ordered:
        r.pop("index", None)
        r.pop("bad_input", None)
        r.setdefault("warnings", [])
    statuses = ("bake", "skip", "fail") if dry_run else ("baked", "skipped", "failed")
    counts = {s: sum(1 for r in ordered if r["status"] == s) for s in statuses}
    retried = [r["out"] for r in ordered
               if r.get("retried") or r.get("attempts", 1) > 1 or r.get("recomputed")]
    return {"schema": REPORT_SCHEMA, "jobs": ordered, **counts, "retried": retried,
            "workers": None if scheduler else min(jobs, todo), "scheduler": scheduler,
            "manifest": os.path.abspath(manifest), "version": __version__,
            "dry_run": dry_run}
