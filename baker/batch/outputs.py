"""``--output-manifest PATH``: every file every job produced, skipped jobs
included, for a pipeline's next step (schema in docs/pipelines.md)."""

from __future__ import annotations

import json
import os

from ..io.files import atomic_write
from ..version import __version__
from .manifest import Job
from .sidecar import read_sidecar

OUTPUT_MANIFEST_SCHEMA = 1


def output_files(job: Job) -> list[dict]:
    """The job's files as its key file records them (what was written and
    checked), paths relative to the manifest's folder; [] if it has none."""
    doc = read_sidecar(job.out) or {}
    folder = os.path.dirname(job.out)
    return [{"path": job.rel(os.path.join(folder, item["path"])), "size": item["size"],
             "sha256": item["sha256"]}
            for item in doc.get("outputs", []) if isinstance(item, dict)]


def write_output_manifest(path: str | os.PathLike, job_list: list[Job],
                          reports: list[dict]) -> None:
    """Written atomically after the batch; a failed job lists no files."""
    jobs = []
    for job, report in zip(job_list, reports, strict=True):
        ok = report["status"] in ("baked", "skipped")
        jobs.append({"job": job.index + 1, "out": job.rel(job.out), "mesh": job.rel(job.mesh),
                     "status": report["status"], "files": output_files(job) if ok else []})
    doc = {"schema": OUTPUT_MANIFEST_SCHEMA, "version": __version__,
           "root": job_list[0].root if job_list else "", "jobs": jobs}
    atomic_write(path, json.dumps(doc, indent=1) + "\n")
