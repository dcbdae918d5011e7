"""The key file ``.<texture name>.bake-key.json`` beside a job's texture:
the job's key and what it wrote, recorded after the outputs are in place.

Each output is recorded with its size, mtime, ctime and sha256, paths
relative to the key file's folder (a moved project folder keeps its key
files valid).  An output is up to date when its size matches and either its
mtime and ctime match too (nothing has touched it: no read needed) or its
sha256 does (a copied or moved file: new times, same bytes).  A file
changed in place keeps its size but gets a new ctime, so it is hashed and
found out; ``touch -r`` cannot fake a ctime.
"""

from __future__ import annotations

import hashlib
import json
import os

from ..io.files import atomic_write
from .keys import tool_fingerprint

SIDECAR_SUFFIX = ".bake-key.json"
SIDECAR_SCHEMA = 2


def sidecar_path(out: str | os.PathLike) -> str:
    folder, name = os.path.split(os.fspath(out))
    return os.path.join(folder, f".{name}{SIDECAR_SUFFIX}")


def read_sidecar(out: str) -> dict | None:
    try:
        with open(sidecar_path(out), encoding="utf-8") as fh:
            doc = json.load(fh)
        return doc if isinstance(doc, dict) else None
    except (OSError, ValueError):
        return None


def sha256_file(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _record(path: str, folder: str) -> dict:
    st = os.stat(path)
    return {"path": os.path.relpath(path, folder), "size": st.st_size,
            "mtime_ns": st.st_mtime_ns, "ctime_ns": st.st_ctime_ns,
            "sha256": sha256_file(path)}


def _matches(item: dict, folder: str) -> tuple[bool, bool]:
    """(the output is as recorded, its times changed so the record is stale)."""
    path = os.path.join(folder, item["path"])
    st = os.stat(path)
    if st.st_size != item["size"]:
        return False, False
    if (st.st_mtime_ns, st.st_ctime_ns) == (item.get("mtime_ns"), item.get("ctime_ns")):
        return True, False
    return sha256_file(path) == item.get("sha256"), True


def check_outputs(out: str, key: str, run: str | None = None,
                  refresh: bool = True) -> tuple[bool, dict | None]:
    """(up to date, the key file's record when up to date).  The key file
    holds `key` (and, if given, was written by run `run`) and every output it
    lists is as recorded.  refresh: record new times of unchanged outputs."""
    doc = read_sidecar(out)
    if not doc or doc.get("key") != key or doc.get("schema") != SIDECAR_SCHEMA:
        return False, None
    if run is not None and doc.get("run") != run:
        return False, None
    files = doc.get("outputs")
    if not isinstance(files, list) or not files:
        return False, None
    folder, stale = os.path.dirname(out), False
    for item in files:
        try:
            same, moved = _matches(item, folder)
        except (OSError, KeyError, TypeError):
            return False, None
        if not same:
            return False, None
        stale |= moved
    if stale and refresh:  # same bytes, new times (a copied folder): record them, hash once
        doc["outputs"] = [_record(os.path.join(folder, i["path"]), folder) for i in files]
        try:
            atomic_write(sidecar_path(out), json.dumps(doc))
        except OSError:  # a read-only copy still skips; it hashes again next time
            pass
    return True, doc


def is_up_to_date(out: str | os.PathLike, key: str, run: str | None = None) -> bool:
    return check_outputs(os.fspath(out), key, run)[0]


def write_sidecar(out: str, key: str, outputs: list[str], run: str = "",
                  warnings: list[str] | None = None) -> None:
    folder = os.path.dirname(out)
    doc = {"schema": SIDECAR_SCHEMA, "key": key, "tool": tool_fingerprint(), "run": run,
           "warnings": list(warnings or []),
           "outputs": [_record(os.path.abspath(p), folder) for p in outputs]}
    atomic_write(sidecar_path(out), json.dumps(doc))


def remove_sidecar(out: str) -> None:
    """Before a job re-bakes: a run killed between the renames of its outputs
    can then never leave a mix that looks finished."""
    try:
        os.unlink(sidecar_path(out))
    except FileNotFoundError:
        pass
