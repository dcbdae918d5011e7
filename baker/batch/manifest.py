"""The batch manifest (TOML): its keys, its jobs, its structural checks.

See the package docstring for the format.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..errors import BakeInputError
from ..params import MANIFEST_ALIASES, MANIFEST_KEYS

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

# manifest keys (CLI long names, "_" for "-") -> make_params keywords
PARAM_KEYS = MANIFEST_KEYS
ALIASES = MANIFEST_ALIASES
JOB_ONLY = {"mesh", "out"}
PATH_KEYS = {"mesh_out", "no_mesh_out"}
# how the batch runs a job, not what it bakes (never part of its key)
RUN_KEYS = {"timeout", "retries"}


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
    root: str = ""  # the manifest's folder: keys hold paths relative to it
    timeout: float | None = None  # seconds, then the job fails alone
    retries: int = 0  # further attempts after a failure that is not bad input
    run: str = ""  # the batch run's id, recorded in the key files it writes
    force: bool = False  # re-bake even if up to date (but once per run)

    def rel(self, path: str) -> str:
        """`path` relative to the manifest's folder (as keys and reports hold it)."""
        return os.path.relpath(path, self.root) if self.root else path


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
                f"({', '.join(sorted(PARAM_KEYS | PATH_KEYS | RUN_KEYS))})"
            )
        out[nk] = v
    return out


def load_manifest(path: str | os.PathLike, cache_dir: str | os.PathLike | None = None,
                  cache: bool = True) -> list[Job]:
    """Parse MANIFEST.toml into jobs; structural errors raise BakeInputError
    (exit 2, nothing baked).  Parameter values are checked per job, later,
    so one bad value fails its job alone."""
    path = os.fspath(path)
    cache_dir = None if cache_dir is None else os.fspath(cache_dir)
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
    defaults = _check_keys(defaults, f"{path} [defaults]", PARAM_KEYS | PATH_KEYS | RUN_KEYS)
    if "mesh_out" in defaults:
        raise BakeInputError(f"{path} [defaults]: mesh_out is per job (or use no_mesh_out)")
    if cache_dir is None and "cache_dir" in doc:
        cache_dir = rel(str(doc["cache_dir"]))
    entries = doc.get("job", [])
    if not isinstance(entries, list) or not entries:
        raise BakeInputError(f"{path}: no [[job]] entries (each needs mesh and out)")
    jobs: list[Job] = []
    seen: dict[str, int] = {}
    for i, entry in enumerate(entries):
        job = _job(i, entry, f"{path} job {i + 1}", defaults, rel, seen)
        job.cache, job.cache_dir, job.root = cache, cache_dir, base
        jobs.append(job)
    return jobs


def _job(i: int, entry: object, where: str, defaults: dict, rel: Callable[[str], str],
         seen: dict[str, int]) -> Job:
    """One [[job]] table as a Job; `seen` maps each output taken so far to its job."""
    if not isinstance(entry, dict):
        raise BakeInputError(f"{where}: must be a table")
    entry = _check_keys(entry, where, PARAM_KEYS | PATH_KEYS | RUN_KEYS | JOB_ONLY)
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
    timeout, retries = _run_options(where, opts.pop("timeout", None), opts.pop("retries", 0))
    return Job(i, mesh, out, mesh_out, opts, timeout=timeout, retries=retries)


def _run_options(where: str, timeout: object, retries: object) -> tuple[float | None, int]:
    """timeout (seconds > 0) and retries (a whole number >= 0), checked up front."""
    if timeout is not None and (isinstance(timeout, bool) or not isinstance(
            timeout, int | float) or not timeout > 0):
        raise BakeInputError(f"{where}: timeout must be a number of seconds > 0, "
                             f"got {timeout!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise BakeInputError(f"{where}: retries must be a whole number >= 0, got {retries!r}")
    return (None if timeout is None else float(timeout)), retries
