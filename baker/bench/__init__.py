"""`bake bench`: run time against error, and the comparison with Blender."""

from __future__ import annotations

import os


def compile_package() -> bool:
    """Write the baker package's bytecode (``__pycache__``), as ``pip
    install`` does, before whole processes are timed: they then import baker
    as an installed copy does, even from a checkout where
    PYTHONDONTWRITEBYTECODE keeps each process from writing it (each then
    compiled baker's sources again: 0.1 s of a 2 s cold skull bake,
    alternating whole processes).
    Blender's bpy, installed from its wheel, has its bytecode already.
    Returns whether every file compiled; a folder that cannot be written is
    left as it is (its processes compile, as before)."""
    import compileall

    return bool(compileall.compile_dir(os.path.dirname(os.path.dirname(__file__)), quiet=2))
