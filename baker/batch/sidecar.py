"""The sidecar ``.<texture name>.bake-key.json`` beside a job's texture: the
job's key and the size of every output, written after the outputs are in place."""

from __future__ import annotations

import json
import os

from ..files import atomic_write
from .keys import tool_fingerprint

SIDECAR_SUFFIX = ".bake-key.json"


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
    atomic_write(sidecar_path(out), json.dumps(doc))


def remove_sidecar(out: str) -> None:
    """Before a job re-bakes: a run killed between the renames of its outputs
    can then never leave a mix that looks finished."""
    try:
        os.unlink(sidecar_path(out))
    except FileNotFoundError:
        pass
