"""`bake batch MANIFEST.toml`: many bakes, incremental, safe to kill and resume.

A manifest (TOML)::

    cache_dir = "cache"          # optional; else --cache-dir or the default
    [defaults]                   # any bake option, long name with _ for -
    resolution = 1024
    lighting = "texel"
    [[job]]
    mesh = "meshes/torus.obj"    # paths are relative to the manifest's folder
    out = "out/torus.exr"
    brick_size = [0.2, 0.1]      # overrides for this job

Each job's *key* hashes the mesh file's bytes, every bake parameter, the
output paths and the tool (version and a digest of its sources).  After a
bake the key is written next to the texture in a small sidecar,
``.<texture name>.bake-key.json`` (atomically, after the outputs are in
place); a job whose sidecar matches and whose outputs all exist is skipped.
The sidecar is removed before a job re-bakes, so a run killed between the
renames of a job's outputs can never leave a mix that looks finished.

Jobs run in worker processes (``--jobs N``, started with *spawn*, never
fork, since OpenCL state does not survive a fork); a worker that dies (a
crash in native code) fails its job alone and is replaced.  With
``--scheduler ADDRESS`` the jobs are tasks on a Dask distributed cluster
instead, under the same rules.
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import json
import os
import secrets
import signal
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from . import __version__
from .errors import BakeInputError
from .params import MANIFEST_ALIASES, MANIFEST_KEYS

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

# manifest keys (CLI long names, "_" for "-") -> make_params keywords
PARAM_KEYS = MANIFEST_KEYS
ALIASES = MANIFEST_ALIASES
JOB_ONLY = {"mesh", "out"}
PATH_KEYS = {"mesh_out", "no_mesh_out"}
SIDECAR_SUFFIX = ".bake-key.json"


# ------------------------------------------------------------ manifest ---
@dataclass
class Job:
    """One bake of a manifest: absolute paths and loose parameter values."""

    index: int
    mesh: str
    out: str
    mesh_out: str | None  # None: <out stem>.obj; "": no mesh
    options: dict[str, Any] = field(default_factory=dict)
    cache: bool = True
    cache_dir: str | None = None


def _norm_key(key: str) -> str:
    key = key.replace("-", "_")
    return ALIASES.get(key, key)


def _check_keys(table: dict, where: str, allowed: set[str]) -> dict:
    out = {}
    for k, v in table.items():
        nk = _norm_key(k)
        if nk not in allowed:
            raise BakeInputError(
                f"{where}: unknown option {k!r}; use bake options with _ for - "
                f"({', '.join(sorted(PARAM_KEYS | PATH_KEYS))})"
            )
        out[nk] = v
    return out


def load_manifest(path: str, cache_dir: str | None = None, cache: bool = True) -> list[Job]:
    """Parse MANIFEST.toml into jobs; structural errors raise BakeInputError
    (exit 2, nothing baked).  Parameter values are checked per job, later,
    so one bad value fails its job alone."""
    if not os.path.isfile(path):
        raise BakeInputError(f"manifest not found: {path}")
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise BakeInputError(f"{path} is not valid TOML: {exc}") from None
    except OSError as exc:
        raise BakeInputError(f"cannot read manifest {path}: {exc.strerror}") from None
    base = os.path.dirname(os.path.abspath(path))

    def rel(p: str) -> str:
        return os.path.normpath(os.path.join(base, os.path.expanduser(p)))

    unknown = set(doc) - {"defaults", "job", "cache_dir"}
    if unknown:
        raise BakeInputError(
            f"{path}: unknown top-level key(s) {', '.join(sorted(unknown))}; "
            "use [defaults], [[job]] and cache_dir"
        )
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise BakeInputError(f"{path}: [defaults] must be a table")
    defaults = _check_keys(defaults, f"{path} [defaults]", PARAM_KEYS | PATH_KEYS)
    if "mesh_out" in defaults:
        raise BakeInputError(f"{path} [defaults]: mesh_out is per job (or use no_mesh_out)")
    if cache_dir is None and "cache_dir" in doc:
        cache_dir = rel(str(doc["cache_dir"]))
    entries = doc.get("job", [])
    if not isinstance(entries, list) or not entries:
        raise BakeInputError(f"{path}: no [[job]] entries (each needs mesh and out)")
    jobs, seen = [], {}
    for i, entry in enumerate(entries):
        where = f"{path} job {i + 1}"
        if not isinstance(entry, dict):
            raise BakeInputError(f"{where}: must be a table")
        entry = _check_keys(entry, where, PARAM_KEYS | PATH_KEYS | JOB_ONLY)
        for k in ("mesh", "out"):
            if not isinstance(entry.get(k), str) or not entry[k]:
                raise BakeInputError(f"{where}: needs {k} = \"PATH\"")
        out = rel(entry.pop("out"))
        if out in seen:
            raise BakeInputError(f"{where}: out {out} is also job {seen[out]}'s output")
        seen[out] = i + 1
        mesh = rel(entry.pop("mesh"))
        opts = {**defaults, **entry}
        no_mesh = bool(opts.pop("no_mesh_out", False))
        mesh_out = opts.pop("mesh_out", None)
        if no_mesh:
            mesh_out = ""
        elif mesh_out:
            mesh_out = rel(str(mesh_out))
        jobs.append(Job(i, mesh, out, mesh_out, opts, cache, cache_dir))
    return jobs


# ----------------------------------------------------------------- keys ---
def tool_fingerprint() -> str:
    """Tool version + a digest of the package's Python and OpenCL sources."""
    from .cache import sources_digest

    return f"{__version__}+{sources_digest()[:16]}"


def job_params(job: Job):
    from .params import make_params

    return make_params(**job.options)


def job_key(job: Job, params, mesh_digest: str) -> str:
    from .bake import default_mesh_out

    mesh_out = default_mesh_out(job.out) if job.mesh_out is None else job.mesh_out
    doc = {"tool": tool_fingerprint(), "mesh": mesh_digest, "params": params.output_key(),
           "out": job.out, "mesh_out": mesh_out}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def sidecar_path(out: str) -> str:
    folder, name = os.path.split(out)
    return os.path.join(folder, f".{name}{SIDECAR_SUFFIX}")


def read_sidecar(out: str) -> dict | None:
    try:
        with open(sidecar_path(out), encoding="utf-8") as fh:
            doc = json.load(fh)
        return doc if isinstance(doc, dict) else None
    except (OSError, ValueError):
        return None


def is_up_to_date(out: str, key: str) -> bool:
    """The sidecar holds `key` and every output it lists exists with its size."""
    doc = read_sidecar(out)
    if not doc or doc.get("key") != key:
        return False
    files = doc.get("outputs")
    if not isinstance(files, list) or not files:
        return False
    for item in files:
        try:
            if os.path.getsize(item["path"]) != item["size"]:
                return False
        except (OSError, KeyError, TypeError):
            return False
    return True


def write_sidecar(out: str, key: str, outputs: list[str]) -> None:
    doc = {"key": key, "tool": tool_fingerprint(),
           "outputs": [{"path": p, "size": os.path.getsize(p)} for p in outputs]}
    final = sidecar_path(out)
    tmp = f"{final}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(doc, fh)
        os.replace(tmp, final)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def sweep_cache_temps(jobs: list[Job]) -> int:
    """Delete the temporary geometry-cache files a killed run left in the
    jobs' cache folders (a writer's own sweep runs only on a cache miss, and
    a re-run may hit every entry).  Returns how many were removed."""
    from .cache import GeometryCache, cache_disabled_by_env, remove_dead_temps

    if cache_disabled_by_env():
        return 0
    folders = {GeometryCache(job.cache_dir).folder for job in jobs if job.cache}
    return sum(remove_dead_temps(os.path.join(f, ".*.tmp-*")) for f in sorted(folders))


def sweep_stale_temps(job: Job) -> int:
    """Delete temporary files a killed run left beside this job's outputs
    (``.<stem>.tmp-<pid>-<hex><ext>``, ``<sidecar>.tmp-<pid>-<hex>``) whose
    writer process is gone.  Returns how many were removed."""
    from .bake import default_mesh_out
    from .cache import remove_dead_temps

    finals = [job.out, sidecar_path(job.out)]
    mesh_out = default_mesh_out(job.out) if job.mesh_out is None else job.mesh_out
    if mesh_out:
        finals += [mesh_out, os.path.splitext(mesh_out)[0] + ".mtl"]
    patterns = []
    for final in finals:
        folder, name = os.path.split(final)
        stem = os.path.splitext(name)[0]
        patterns.append(os.path.join(folder, f".{glob.escape(stem)}*.tmp-*"))
        patterns.append(os.path.join(folder, f"{glob.escape(name)}.tmp-*"))
    return sum(remove_dead_temps(pattern) for pattern in patterns)


# ------------------------------------------------------------- one job ---
def _error_line(exc: BaseException) -> str:
    text = str(exc).strip()
    line = text.splitlines()[0] if text else ""
    if isinstance(exc, BakeInputError):
        return line[:500]
    return f"{type(exc).__name__}: {line[:500]}"


def plan_job(job: Job, force: bool) -> dict:
    """Check a job in the calling process: {"status": "todo", "key": ...},
    or a finished report ("skipped", or "failed" for a bad parameter or a
    missing mesh)."""
    from .cache import file_digest

    report = {"index": job.index, "out": job.out, "mesh": job.mesh}
    try:
        params = job_params(job)
        if not os.path.isfile(job.mesh):
            raise BakeInputError(f"mesh file not found: {job.mesh}")
        key = job_key(job, params, file_digest(job.mesh))
    except (BakeInputError, OSError) as exc:
        return {**report, "status": "failed", "seconds": 0.0, "error": _error_line(exc)}
    if not force and is_up_to_date(job.out, key):
        return {**report, "status": "skipped", "seconds": 0.0, "error": None, "key": key}
    return {**report, "status": "todo", "key": key}


def run_job(job: Job, key: str) -> dict:
    """Bake one job (in a worker process or a Dask task); never raises."""
    t0 = time.perf_counter()
    report: dict[str, Any] = {"index": job.index, "out": job.out, "mesh": job.mesh}
    try:
        from .bake import bake

        params = job_params(job)
        try:
            os.unlink(sidecar_path(job.out))  # see the module docstring
        except FileNotFoundError:
            pass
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
                      error=_error_line(exc))
    return report


# ------------------------------------------------------ local workers ---
def _worker_loop(conn, task) -> None:
    """A worker process: receive (job, key), send its report; None ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        job, key = msg
        report = task(job, key)
        try:
            conn.send(report)
        except (BrokenPipeError, OSError):
            return


def _death_message(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the worker process died ({name}) while baking this job"
    return f"the worker process exited with status {exitcode} while baking this job"


def run_local(todo: list[tuple[Job, str]], jobs: int, on_done, task=run_job) -> None:
    """Run (job, key) pairs on `jobs` spawned worker processes; call
    on_done(report) for each.  A worker that dies fails its own job only
    and is replaced.  `task(job, key) -> report` must be importable (spawn)."""
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("spawn")
    queue = list(reversed(todo))
    workers: dict[int, tuple[Any, Any, tuple[Job, str] | None]] = {}
    started: dict[int, float] = {}  # pid -> when its current job was sent

    def start() -> None:
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker_loop, args=(child, task), daemon=True)
        proc.start()
        child.close()
        workers[proc.pid] = (proc, parent, None)

    def feed(pid: int) -> None:
        proc, conn, _ = workers[pid]
        if queue:
            item = queue.pop()
            conn.send(item)
            workers[pid] = (proc, conn, item)
            started[pid] = time.perf_counter()
        else:
            conn.send(None)
            conn.close()
            proc.join()
            del workers[pid]

    try:
        for _ in range(max(1, min(jobs, len(todo)))):
            start()
        for pid in list(workers):
            feed(pid)
        while workers:
            conns = {workers[p][1]: p for p in workers}
            sentinels = {workers[p][0].sentinel: p for p in workers}
            ready = wait(list(conns) + list(sentinels))
            for r in ready:
                pid = conns.get(r, sentinels.get(r))
                if pid not in workers:
                    continue
                proc, conn, item = workers[pid]
                report = None
                if r is conn or conn.poll():
                    try:
                        report = conn.recv()
                    except (EOFError, OSError):
                        report = None
                if report is not None:
                    workers[pid] = (proc, conn, None)
                    on_done(report)
                    feed(pid)
                    continue
                proc.join(timeout=5)
                if proc.is_alive():
                    continue
                del workers[pid]
                conn.close()
                if item is not None:
                    job, _ = item
                    seconds = time.perf_counter() - started.get(pid, time.perf_counter())
                    on_done({"index": job.index, "out": job.out, "mesh": job.mesh,
                             "status": "failed", "seconds": round(seconds, 4),
                             "error": _death_message(proc.exitcode)})
                if queue:
                    start()
                    feed(list(workers)[-1])
    finally:
        for proc, conn, _ in list(workers.values()):
            try:
                conn.close()
            except OSError:
                pass
            proc.terminate()
            proc.join(timeout=5)


# ---------------------------------------------------------------- Dask ---
def run_dask(todo: list[tuple[Job, str]], address: str, on_done) -> None:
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
                report = {"index": job.index, "out": job.out, "mesh": job.mesh,
                          "status": "failed", "seconds": None,
                          "error": f"Dask task failed: {_error_line(exc)}"}
            on_done(report)
    finally:
        client.close()


# ------------------------------------------------------------------ CLI ---
def build_parser() -> argparse.ArgumentParser:
    from .cli import _Parser, add_cache_arguments

    p = _Parser(prog="bake batch", description="Bake every [[job]] of a TOML manifest; "
                "skip jobs whose outputs are up to date.")
    p.add_argument("manifest", help="MANIFEST.toml")
    p.add_argument("--jobs", default="1", help="local worker processes (default 1)")
    p.add_argument("--scheduler", help="Dask scheduler ADDRESS (tcp://host:8786): run the "
                   "jobs on that cluster instead of local workers")
    p.add_argument("--force", action="store_true", help="re-bake up-to-date jobs too")
    add_cache_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON report on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar or messages")
    return p


def run_batch(manifest: str, *, jobs: int = 1, scheduler: str | None = None,
              force: bool = False, cache: bool = True, cache_dir: str | None = None,
              progress: bool = False) -> dict:
    """Run a manifest; returns the report ({"jobs": [...], "baked": ..., ...})."""
    t0 = time.perf_counter()
    if cache_dir is not None:
        cache_dir = os.path.abspath(cache_dir)
    job_list = load_manifest(manifest, cache_dir=cache_dir, cache=cache)
    reports: dict[int, dict] = {}
    todo = []
    sweep_cache_temps(job_list)
    for job in job_list:
        sweep_stale_temps(job)
        plan = plan_job(job, force)
        if plan["status"] == "todo":
            todo.append((job, plan["key"]))
        else:
            plan.pop("key", None)
            reports[job.index] = plan
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(job_list), initial=len(reports), unit="job", file=sys.stderr,
                   desc="bake batch")

    def on_done(report: dict) -> None:
        reports[report["index"]] = report
        if bar is not None:
            bar.update(1)
            if report["status"] == "failed":
                bar.write(f"bake batch: failed {report['out']}: {report['error']}")

    try:
        if todo:
            if scheduler:
                run_dask(todo, scheduler, on_done)
            else:
                run_local(todo, jobs, on_done)
    finally:
        if bar is not None:
            bar.close()
    ordered = [reports[j.index] for j in job_list]
    for r in ordered:
        r.pop("index", None)
    counts = {s: sum(1 for r in ordered if r["status"] == s) for s in ("baked", "skipped",
                                                                      "failed")}
    return {"jobs": ordered, **counts, "seconds": round(time.perf_counter() - t0, 4),
            "workers": None if scheduler else min(jobs, len(todo)),
            "scheduler": scheduler, "manifest": os.path.abspath(manifest),
            "version": __version__}


def main(argv: list[str]) -> int:
    """`bake batch ...`: exit 0 if every job baked or was skipped, 1 if any
    failed, 2 for a bad manifest or arguments."""
    args = build_parser().parse_args(argv)
    try:
        jobs = int(args.jobs)
    except ValueError:
        raise BakeInputError(f"--jobs must be a whole number, got {args.jobs!r}") from None
    if jobs < 1:
        raise BakeInputError(f"--jobs must be at least 1, got {jobs}")
    progress = not args.quiet and not args.json and sys.stderr.isatty()
    report = run_batch(args.manifest, jobs=jobs, scheduler=args.scheduler, force=args.force,
                       cache=not args.no_cache, cache_dir=args.cache_dir, progress=progress)
    if args.json:
        print(json.dumps(report))
    elif not args.quiet:
        if not progress:
            for r in report["jobs"]:
                if r["status"] == "failed":
                    print(f"bake batch: failed {r['out']}: {r['error']}", file=sys.stderr)
        print(f"bake batch: {report['baked']} baked, {report['skipped']} skipped, "
              f"{report['failed']} failed in {report['seconds']:.2f} s", file=sys.stderr)
    return 1 if report["failed"] else 0


__all__ = ["Job", "load_manifest", "run_batch", "run_job", "run_local", "run_dask", "main"]
