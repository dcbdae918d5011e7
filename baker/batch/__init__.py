"""Batch bakes (``bake batch MANIFEST.toml``): many bakes, incremental, safe to kill
and resume.  The command line is in baker/cli.py; this package is the library.

A manifest (TOML)::

    cache_dir = "cache"          # optional; else --cache-dir or the default
    [defaults]                   # any bake option, long name with _ for -
    resolution = 1024
    lighting = "texel"
    [[job]]
    mesh = "meshes/torus.obj"    # paths are relative to the manifest's folder
    out = "out/torus.exr"
    brick_size = [0.2, 0.1]      # overrides for this job
    [[job]]
    mesh = "assets/*.glb"        # a glob or a folder: one job per mesh file, sorted
    out = "out/{stem}.exr"       # {stem}, {name}, {parent} of each mesh file

Each job's *key* hashes the mesh file's bytes, every bake parameter, the
output paths relative to the manifest and the tool (version and a digest of
its sources).  After a bake the key is written next to the texture in a
small sidecar, ``.<texture name>.bake-key.json`` (atomically, after the
outputs are in place, with each output's size, times and sha256); a job
whose sidecar matches and whose outputs are as recorded is skipped.
The sidecar is removed before a job re-bakes, so a run killed between the
renames of a job's outputs can never leave a mix that looks finished.

Jobs run in worker processes (``--jobs N``, each a fresh ``python -m
baker.batch.worker``, never a fork, since OpenCL state does not survive a
fork); a worker that dies (a crash in native code) fails its job alone and
is replaced, and workers die with the batch.  With
``--scheduler ADDRESS`` the jobs are tasks on a Dask distributed cluster
instead, under the same rules.

- ``manifest``: the TOML manifest and its jobs.
- ``keys``: a job's parameters and key.
- ``sidecar``: the key files that mark a job's outputs up to date.
- ``jobs``: checking, planning, running and cleaning up after one job.
- ``local``: the local worker processes (``worker``: their main); ``cluster``: Dask.
- ``events``: ``--events``, ``--log-dir`` and per-job lines; ``outputs``:
  ``--output-manifest``.
- ``runner``: :func:`run_batch`, a whole manifest.
"""

from ..errors import SchedulerUnreachable
from .cluster import run_dask
from .events import BatchEvents
from .jobs import check_job, job_files, plan_job, run_job, sweep_stale_temps
from .local import run_local
from .manifest import Job, load_manifest
from .runner import run_batch
from .sidecar import is_up_to_date, sidecar_path

__all__ = ["Job", "load_manifest", "run_batch", "run_job", "plan_job", "check_job",
           "job_files", "run_local", "run_dask", "sidecar_path", "is_up_to_date",
           "sweep_stale_temps", "BatchEvents", "SchedulerUnreachable"]
