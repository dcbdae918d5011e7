"""The geometry cache's size cap: least-recently-used entries are evicted
once the folder holds more than the cap.

The cap is ``--cache-max``, else ``$BAKER_CACHE_MAX``, else DEFAULT_MAX
(2 GiB: a laptop's spare room); ``unlimited`` turns it off.  An entry is
every file of one key in the geometry folder (``<key>.npz`` and
``<key>.ext.npy``, or ``<key>.charts.npz``); its last use is its record's
modification time, which a cache hit touches.  After each entry written the
oldest entries go, record first (a reader then sees a miss, never half an
entry), until the folder fits; the entry just written always stays.
``bake cache --info`` reports the folder, ``bake cache --prune`` applies the
cap now.  Temporary files and kernel binaries are not entries.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from ..errors import BakeInputError

ENV_MAX = "BAKER_CACHE_MAX"
DEFAULT_MAX = 2 << 30
UNLIMITED = ("unlimited", "none", "off")
_SIZE = re.compile(r"\s*(\d+(?:\.\d*)?|\.\d+)\s*([kmgt]?)i?b?\s*", re.I)
_UNITS = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def parse_size(value: str | int | float | None, what: str = "--cache-max") -> int | None:
    """Bytes from "500M", "2G", "1.5GiB", "123456" (binary units), or None
    for "unlimited"; BakeInputError otherwise."""
    if value is None:
        return None
    if isinstance(value, int | float) and not isinstance(value, bool):
        if value <= 0:
            raise BakeInputError(f"{what} must be a positive size, got {value}")
        return int(value)
    text = str(value).strip().lower()
    if text in UNLIMITED:
        return None
    m = _SIZE.fullmatch(text)
    if not m or float(m.group(1)) <= 0:
        raise BakeInputError(f"{what} must be a size such as 500M, 2G or unlimited, "
                             f"got {value!r}")
    return int(float(m.group(1)) * _UNITS[m.group(2).lower()])


def cache_max(value: str | int | None = None) -> int | None:
    """The cap in bytes (None: unlimited): `value`, else $BAKER_CACHE_MAX,
    else DEFAULT_MAX."""
    if value is not None:
        return parse_size(value)
    env = os.environ.get(ENV_MAX, "").strip()
    if env:
        return parse_size(env, f"${ENV_MAX}")
    return DEFAULT_MAX


def format_size(n: int | None) -> str:
    if n is None:
        return "unlimited"
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return str(n)


@dataclass
class Entry:
    key: str
    files: list[str]
    size: int
    used: float  # its record's mtime


def entries(folder: str) -> list[Entry]:
    """The folder's entries, least recently used first."""
    groups: dict[str, list[tuple[str, os.stat_result]]] = {}
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    for name in names:
        if name.startswith("."):  # temporaries, locks
            continue
        path = os.path.join(folder, name)
        try:
            st = os.stat(path)
        except OSError:  # evicted meanwhile
            continue
        groups.setdefault(name.split(".", 1)[0], []).append((path, st))
    out = []
    for key, files in groups.items():
        records = [st.st_mtime for p, st in files if p.endswith(".npz")]
        used = max(records) if records else min(st.st_mtime for _, st in files)
        # the record first: a reader of a half-evicted entry sees a miss
        ordered = sorted(files, key=lambda f: not f[0].endswith(".npz"))
        out.append(Entry(key, [p for p, _ in ordered], sum(st.st_size for _, st in files),
                         used))
    out.sort(key=lambda e: e.used)
    return out


def touch(path: str) -> None:
    """Mark an entry used now (its record's mtime); quietly not on a read-only cache."""
    try:
        os.utime(path)
    except OSError:
        pass


def prune(folder: str, max_bytes: int | None, keep: str | None = None) -> tuple[int, int]:
    """Evict least-recently-used entries of `folder` until it holds at most
    `max_bytes` (None: nothing goes); `keep`, a key, always stays (the
    entry just written).  Returns (entries removed, bytes freed)."""
    if max_bytes is None:
        return 0, 0
    found = entries(folder)
    total = sum(e.size for e in found)
    removed = freed = 0
    for e in found:
        if total <= max_bytes:
            break
        if e.key == keep:
            continue
        for path in e.files:
            try:
                os.unlink(path)
            except OSError:
                pass
        total -= e.size
        removed, freed = removed + 1, freed + e.size
    return removed, freed


def info(folder: str, max_bytes: int | None) -> dict:
    """What `bake cache --info` reports."""
    found = entries(folder)
    return {"dir": folder, "entries": len(found), "bytes": sum(e.size for e in found),
            "max_bytes": max_bytes,
            "oldest_use": min((e.used for e in found), default=None),
            "newest_use": max((e.used for e in found), default=None)}
