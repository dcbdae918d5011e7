"""Whether a bake caches, where, and reaping what killed writers left.

Folder: ``--cache-dir``, else ``$BAKER_CACHE_DIR``, else
``$XDG_CACHE_HOME/brick-baker``, else ``~/.cache/brick-baker`` (baker/paths.py);
geometry goes in its ``geometry/`` sub-folder.  ``$BAKER_NO_CACHE=1`` turns
caching off everywhere.
"""

from __future__ import annotations

import os
from collections.abc import Iterable

from ..io.files import sweep_dead_temps
from ..paths import ENV_DIR, default_cache_dir
from .entry import GeometryCache
from .size import cache_max

ENV_DISABLE = "BAKER_NO_CACHE"

__all__ = ["ENV_DIR", "ENV_DISABLE", "cache_disabled_by_env", "default_cache_dir",
           "open_cache", "sweep_cache_temps"]


def cache_disabled_by_env() -> bool:
    return os.environ.get(ENV_DISABLE, "").strip().lower() not in ("", "0", "false", "no")


def open_cache(cache: bool | None, cache_dir: str | os.PathLike | None,
               max_size: str | int | None = None) -> GeometryCache | None:
    """The GeometryCache a bake uses, or None.

    cache=None (the Python API's default) caches only when a cache_dir is
    given; True uses cache_dir or the default folder; False never caches.
    $BAKER_NO_CACHE=1 turns caching off everywhere.  max_size: its size cap
    ("2G", bytes, "unlimited"; default $BAKER_CACHE_MAX, else 2 GiB)."""
    if cache_disabled_by_env():
        return None
    if cache is None:
        cache = cache_dir is not None
    if not cache:
        return None
    return GeometryCache(cache_dir, cache_max(max_size))


def sweep_cache_temps(cache_dirs: Iterable[str | None]) -> int:
    """Delete the temporary entry files killed writers left in these cache
    folders (None: the default folder); a writer sweeps its own folder only
    on a miss, and a re-run may hit every entry.  Returns how many were removed."""
    if cache_disabled_by_env():
        return 0
    folders = {GeometryCache(d).folder for d in cache_dirs}
    return sum(sweep_dead_temps(f) for f in sorted(folders))
