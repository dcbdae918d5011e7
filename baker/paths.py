"""Where the tool keeps its files: its own sources, its kernels and its cache root.

The cache root holds the geometry cache (baker/cache) and the OpenCL build
lock and binary cache (baker/device): both ask here, so neither imports the other.
"""

from __future__ import annotations

import os
from importlib import resources

ENV_DIR = "BAKER_CACHE_DIR"


def package_dir() -> str:
    """The folder of the ``baker`` package's Python sources."""
    return os.path.dirname(os.path.abspath(__file__))


def kernel_dir() -> str:
    """Folder holding the .cl sources and baker.h: package data when installed,
    else the checkout's kernels/ (running from a source tree)."""
    try:
        return str(resources.files("baker.kernels"))
    except ModuleNotFoundError:
        return os.path.join(os.path.dirname(package_dir()), "kernels")


def default_cache_dir() -> str:
    """$BAKER_CACHE_DIR, else $XDG_CACHE_HOME/brick-baker, else ~/.cache/brick-baker."""
    env = os.environ.get(ENV_DIR)
    if env:
        return os.path.abspath(os.path.expanduser(env))
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = xdg if xdg else os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.abspath(os.path.join(base, "brick-baker"))
