"""A batch job's bake parameters and its key (what decides its outputs)."""

from __future__ import annotations

import hashlib
import json

from ..cache.keys import sources_digest
from ..io.mesh_writers import default_mesh_out
from ..params import make_params
from ..version import __version__
from .manifest import Job


def tool_fingerprint() -> str:
    """Tool version + a digest of the package's Python and OpenCL sources."""
    return f"{__version__}+{sources_digest()[:16]}"


def job_params(job: Job):
    return make_params(**job.options)


def job_key(job: Job, params, mesh_digest: str) -> str:
    """The mesh by content and the outputs by their paths relative to the
    manifest, so a project folder copied or moved elsewhere keeps its keys."""
    mesh_out = default_mesh_out(job.out) if job.mesh_out is None else job.mesh_out
    doc = {"tool": tool_fingerprint(), "mesh": mesh_digest, "params": params.output_key(),
           "out": job.rel(job.out), "mesh_out": job.rel(mesh_out) if mesh_out else ""}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
