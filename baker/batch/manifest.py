"""The batch manifest (TOML): its keys, its jobs, its structural checks.

See the package docstring for the format.
"""

from __future__ import annotations

import glob
import os
import re
from dataclasses import dataclass, field
from typing import Any

from ..errors import BakeInputError
from ..io.mesh import SUPPORTED
from ..param_table import did_you_mean
from ..params import MANIFEST_ALIASES, MANIFEST_KEYS
from ..patterns._file import is_file_value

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
# what a job's out and mesh_out may name of its mesh file: assets/props/crate.glb ->
# {stem} crate, {name} crate.glb, {parent} props
TEMPLATE_FIELDS = ("stem", "name", "parent")
_PLACEHOLDER = re.compile(r"\{([^{}]*)\}")
_GLOB_CHARS = re.compile(r"[*?[]")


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
    entry: int = 0  # the [[job]] table it comes from (1-based); 0: index + 1
    pattern: str = ""  # the table's mesh glob or folder, when it named one

    def rel(self, path: str) -> str:
        """`path` relative to the manifest's folder (as keys and reports hold it)."""
        return os.path.relpath(path, self.root) if self.root else path

    def label(self, with_out: bool = False) -> str:
        """How messages name the job: its number (events and logs use it too),
        with the [[job]] table and mesh when a glob or folder made it or an
        earlier one shifted the numbers, and its out if asked."""
        entry = self.entry or self.index + 1
        details = []
        if self.pattern or entry != self.index + 1:
            details += [f"[[job]] {entry}", f"mesh {self.rel(self.mesh)}"]
        if with_out:
            details.append(f"out {self.rel(self.out)}")
        return f"job {self.index + 1}" + (f" ({', '.join(details)})" if details else "")


def _norm_key(key: str) -> str:
    key = key.replace("-", "_")
    return ALIASES.get(key, key)


def _pattern_keys(table: dict, pattern: object, base: str) -> dict:
    """table with the keys that name a parameter of its pattern file
    (`pattern`, relative to the manifest) moved into its ``param`` table:
    a pattern file's parameters are manifest keys too.  A file that cannot
    be read leaves the table as it is (its job fails with that error)."""
    if not is_file_value(pattern):
        return table
    from ..patterns._file import load

    try:
        declared = {p.name for p in load(_path(base, os.fspath(pattern))).user_params}
    except BakeInputError:
        return table
    mine = {k: v for k, v in table.items() if k in declared and k not in PARAM_KEYS}
    if not mine:
        return table
    rest = {k: v for k, v in table.items() if k not in mine}
    given = rest.get("param", {})
    if not isinstance(given, dict):
        raise BakeInputError(f"param must be a table, e.g. param = {{ width = 0.2 }}, got "
                             f"{given!r}")
    rest["param"] = {**given, **mine}
    return rest


def _check_keys(table: dict, where: str, allowed: set[str]) -> dict:
    out = {}
    for k, v in table.items():
        nk = _norm_key(k)
        if nk not in allowed:
            hint = did_you_mean([nk], allowed)
            raise BakeInputError(
                f"{where}: unknown option {k!r}" + (hint or "; use bake options with _ for - "
                f"({', '.join(sorted(PARAM_KEYS | PATH_KEYS | RUN_KEYS))})")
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
    unknown = set(doc) - {"defaults", "job", "cache_dir"}
    if unknown:
        raise BakeInputError(
            f"{path}: unknown top-level key(s) {', '.join(sorted(unknown))}; "
            "use [defaults], [[job]] and cache_dir"
        )
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise BakeInputError(f"{path}: [defaults] must be a table")
    defaults = _pattern_keys(defaults, defaults.get("pattern"), base)
    defaults = _check_keys(defaults, f"{path} [defaults]", PARAM_KEYS | PATH_KEYS | RUN_KEYS)
    if "mesh_out" in defaults:
        raise BakeInputError(f"{path} [defaults]: mesh_out is per job (or use no_mesh_out)")
    if cache_dir is None and "cache_dir" in doc:
        cache_dir = _path(base, str(doc["cache_dir"]))
    entries = doc.get("job", [])
    if not isinstance(entries, list) or not entries:
        raise BakeInputError(f"{path}: no [[job]] entries (each needs mesh and out)")
    jobs: list[Job] = []
    seen: dict[str, Job] = {}
    for i, entry in enumerate(entries):
        for job in _entry_jobs(i, entry, f"{path} job {i + 1}", defaults, base, seen,
                               len(jobs)):
            job.cache, job.cache_dir = cache, cache_dir
            jobs.append(job)
    return jobs


def _entry_jobs(i: int, entry: object, where: str, defaults: dict, base: str,
                seen: dict[str, Job], first: int) -> list[Job]:
    """The jobs of one [[job]] table: one per mesh file its mesh names (a path,
    a glob or a folder), numbered from `first`; `seen` maps each output taken
    so far to its job."""
    if not isinstance(entry, dict):
        raise BakeInputError(f"{where}: must be a table")
    entry = _pattern_keys(entry, entry.get("pattern", defaults.get("pattern")), base)
    entry = _check_keys(entry, where, PARAM_KEYS | PATH_KEYS | RUN_KEYS | JOB_ONLY)
    for k in ("mesh", "out"):
        if not isinstance(entry.get(k), str) or not entry[k]:
            raise BakeInputError(f"{where}: needs {k} = \"PATH\"")
    pattern, out = entry.pop("mesh"), entry.pop("out")
    meshes, expanded = expand_meshes(pattern, base, where)
    opts = _own_choices_win(entry, defaults)
    if isinstance(defaults.get("param"), dict) and isinstance(entry.get("param"), dict):
        opts["param"] = {**defaults["param"], **entry["param"]}  # by parameter
    if is_file_value(opts.get("pattern")):  # a pattern file, relative to the manifest
        opts["pattern"] = _path(base, opts["pattern"])
    no_mesh = bool(opts.pop("no_mesh_out", False))
    mesh_out = opts.pop("mesh_out", None)
    timeout, retries = _run_options(where, opts.pop("timeout", None), opts.pop("retries", 0))
    jobs = []
    for mesh in meshes:
        job = Job(first + len(jobs), mesh, _path(base, fill_template(out, mesh, where, "out")),
                  "" if no_mesh else _mesh_out(mesh_out, mesh, base, where), dict(opts),
                  timeout=timeout, retries=retries, entry=i + 1,
                  pattern=pattern if expanded else "", root=base)
        if job.out in seen:
            raise _taken(where, job, seen[job.out])
        seen[job.out] = job
        jobs.append(job)
    return jobs


def _own_choices_win(entry: dict, defaults: dict) -> dict:
    """The job's options: [defaults] under its own, where a job's own choice
    also drops the defaults' side of a pair that cannot go together (the
    bake refuses both): texel_density or resolution (unless udim, where the
    resolution is the tile's), frame = "auto" or a modelview.  So [defaults]
    resolution = 2048 and one job's texel_density = 300 bake that job by
    density.  Both sides in the job itself are still refused."""
    opts = {**defaults, **entry}

    def drop(key: str) -> None:  # the defaults' value, unless the job gives its own
        if key in defaults and key not in entry:
            del opts[key]

    if not bool(opts.get("udim", False)):
        if "texel_density" in entry:
            drop("resolution")
        if "resolution" in entry:
            drop("texel_density")
    if entry.get("frame") == "auto":
        drop("modelview")
    if "modelview" in entry and defaults.get("frame") == "auto":
        drop("frame")
    return opts


def _taken(where: str, job: Job, other: Job) -> BakeInputError:
    """The error for two jobs with one out (one line, naming both)."""
    if job.label() == f"job {job.index + 1}" and other.label() == f"job {other.index + 1}":
        return BakeInputError(f"{where}: out {job.out} is also {other.label()}'s output")
    return BakeInputError(f"{where}: {other.label()} and {job.label()} both write out "
                          f"{job.rel(job.out)}: name each mesh's out, e.g. with {{stem}}")


def _path(base: str, p: str) -> str:
    """A manifest path (relative to its folder, ~ expanded) as an absolute path."""
    return os.path.normpath(os.path.join(base, os.path.expanduser(p)))


def _mesh_out(mesh_out: object, mesh: str, base: str, where: str) -> str | None:
    if not mesh_out:
        return None
    return _path(base, fill_template(str(mesh_out), mesh, where, "mesh_out"))


def fill_template(template: str, mesh: str, where: str, key: str) -> str:
    """`template` with {stem}, {name} and {parent} of the mesh file filled in;
    any other {placeholder} is bad input (exit 2)."""
    name = os.path.basename(mesh)
    fields = {"stem": os.path.splitext(name)[0], "name": name,
              "parent": os.path.basename(os.path.dirname(mesh))}

    def fill(match: re.Match) -> str:
        if match.group(1) not in fields:
            raise BakeInputError(
                f"{where}: {key} {template!r} has an unknown placeholder {match.group(0)}; "
                f"use {', '.join('{' + f + '}' for f in TEMPLATE_FIELDS)}")
        return fields[match.group(1)]

    return _PLACEHOLDER.sub(fill, template)


def expand_meshes(pattern: str, base: str, where: str) -> tuple[list[str], bool]:
    """The mesh files a job's mesh names, as absolute paths, and whether it
    was a glob or folder: a file (or a missing path without glob characters,
    which fails its job alone) is itself; a folder is the mesh files in it
    (not in its subfolders); a glob (``*``, ``?``, ``[...]``, ``**`` for any
    depth) is the mesh files it matches.  Sorted by path, so the jobs and
    their numbers are the same on every machine; hidden files are left out.
    A glob or folder with no mesh file is bad input (exit 2)."""
    full = _path(base, pattern)
    if os.path.isfile(full) or not (os.path.isdir(full) or _GLOB_CHARS.search(pattern)):
        return [full], False
    if os.path.isdir(full):
        found = [os.path.join(full, n) for n in os.listdir(full) if not n.startswith(".")]
    else:
        pattern = os.path.expanduser(pattern)
        # relative to the manifest's folder by root_dir, so glob characters in
        # that folder's own path are taken literally
        found = [_path(base, p) for p in glob.glob(
            pattern, root_dir=None if os.path.isabs(pattern) else base, recursive=True)]
    meshes = sorted(p for p in found
                    if os.path.isfile(p) and os.path.splitext(p)[1].lower() in SUPPORTED)
    if not meshes:
        kind = "folder" if os.path.isdir(full) else "glob"
        raise BakeInputError(f"{where}: mesh {kind} {pattern!r} matches no mesh file "
                             f"({', '.join(SUPPORTED)})")
    return meshes, True


def _run_options(where: str, timeout: object, retries: object) -> tuple[float | None, int]:
    """timeout (seconds > 0) and retries (a whole number >= 0), checked up front."""
    if timeout is not None and (isinstance(timeout, bool) or not isinstance(
            timeout, int | float) or not timeout > 0):
        raise BakeInputError(f"{where}: timeout must be a number of seconds > 0, "
                             f"got {timeout!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise BakeInputError(f"{where}: retries must be a whole number >= 0, got {retries!r}")
    return (None if timeout is None else float(timeout)), retries
