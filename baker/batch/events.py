"""What a batch says while it runs: JSON-lines events (``--events``), one log
per job (``--log-dir``), and a line per finished job on stderr.

Event schema (docs/pipelines.md): every line is one JSON object with
``"schema": EVENTS_SCHEMA``, ``"event"`` and ``"time"`` (Unix seconds);
``batch_start`` (manifest, jobs, version), ``job_start`` (job, out, mesh,
attempt), ``job_end`` (job, out, status, seconds, error, stages, warnings,
outputs, attempts) and ``batch_end`` (the report without its jobs).
Each line is flushed as it is written, so a reader can follow the file.
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
from typing import IO, Any

from .manifest import Job

EVENTS_SCHEMA = 1
DRY_STATUSES = ("bake", "skip", "fail")  # a dry run's verdicts
JOB_END_KEYS = ("status", "seconds", "error", "stages", "warnings", "outputs", "attempts",
                "retried", "recomputed")


def log_name(job: Job) -> str:
    """``<job number>-<texture name>.log``: unique per job, sortable, readable."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", os.path.basename(job.out))
    return f"{job.index + 1:04d}-{safe}.log"


class BatchEvents:
    """The batch's running commentary; every sink is optional."""

    def __init__(self, events: str | os.PathLike | None = None,
                 log_dir: str | os.PathLike | None = None, lines: bool = False):
        self.stream: IO[str] | None = None
        self.own_stream = False
        if events is not None and os.fspath(events) == "-":
            self.stream = sys.stdout
        elif events is not None:
            self.stream = open(os.fspath(events), "a", encoding="utf-8")  # noqa: SIM115
            self.own_stream = True
        self.log_dir = None if log_dir is None else os.fspath(log_dir)
        if self.log_dir is not None:
            os.makedirs(self.log_dir, exist_ok=True)
        self.lines = lines

    def emit(self, event: str, **fields: Any) -> None:
        if self.stream is None:
            return
        doc = {"schema": EVENTS_SCHEMA, "event": event, "time": round(time.time(), 3),
               **fields}
        self.stream.write(json.dumps(doc) + "\n")
        self.stream.flush()

    def job_start(self, job: Job, attempt: int = 1) -> None:
        self.emit("job_start", job=job.index + 1, out=job.out, mesh=job.mesh,
                  attempt=attempt)
        self._log(job, f"start (attempt {attempt}): {job.mesh} -> {job.out}")

    def job_end(self, job: Job, report: dict) -> None:
        fields = {k: report[k] for k in JOB_END_KEYS if k in report}
        self.emit("job_end", job=job.index + 1, out=job.out, **fields)
        for w in report.get("warnings") or []:
            self._log(job, f"warning: {w}")
        tail = f": {report['error']}" if report.get("error") else ""
        self._log(job, f"{report['status']} in {report.get('seconds') or 0:.2f} s{tail}")
        if self.lines:  # (a dry run's bake / skip / fail took no time)
            took = ("" if report["status"] in DRY_STATUSES
                    else f" ({report.get('seconds') or 0:.2f} s)")
            print(f"bake batch: {report['status']} {job.rel(job.out)}{took}{tail}",
                  file=sys.stderr, flush=True)

    def _log(self, job: Job, text: str) -> None:
        if self.log_dir is None:
            return
        stamp = time.strftime("%Y-%m-%dT%H:%M:%S")
        with open(os.path.join(self.log_dir, log_name(job)), "a", encoding="utf-8") as fh:
            fh.write(f"{stamp} {text}\n")

    def close(self) -> None:
        if self.own_stream and self.stream is not None:
            self.stream.close()
        self.stream = None
