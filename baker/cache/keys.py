"""Cache and batch keys: content digests of meshes, arrays and the tool's sources.

The geometry key (:func:`geometry_key`) hashes the mesh file's bytes (so a
warm bake does not even parse the mesh), ``uv``, width, height, margin, the
unwrap options, the raster's sub-pixel precision, the tool version and a
digest of the geometry stages' source files, xatlas' version and the entry
format number.
"""

from __future__ import annotations

import functools
import glob
import hashlib
import json
import os
from urllib.parse import unquote

import numpy as np

from ..io.usd import is_usd, layer_files
from ..paths import kernel_dir, package_dir
from ..texel import SUBPIXEL
from ..unwrap.atlas import ATTEMPTS
from ..version import __version__
from .entry import FORMAT

_CHUNK = 1 << 20

# the sources whose code decides a cached geometry (besides the version),
# relative to the package (.py) or the kernels folder (.cl, .h)
GEOMETRY_SOURCES = ("io/mesh.py", "unwrap/atlas.py", "unwrap/worker.py", "unwrap/partition.py",
                    "unwrap/charts.py", "unwrap/pack.py", "unwrap/layouts.py", "unwrap/planar.py",
                    "unwrap/project.py",
                    "raster.py",
                    "texel.py", "reference/gutter.py", "cache/keys.py", "cache/entry.py",
                    "io/usd.py", "raster.cl", "baker.h")
# the sources whose code decides cached charts (cache/charts_entry.py)
CHART_SOURCES = ("unwrap/charts.py", "unwrap/worker.py", "unwrap/partition.py",
                 "unwrap/planar.py", "unwrap/project.py", "cache/charts_entry.py")


def _hash_file(h, path: str) -> None:
    with open(path, "rb") as fh:
        while True:
            chunk = fh.read(_CHUNK)
            if not chunk:
                break
            h.update(chunk)


def _gltf_buffers(path: str) -> list[str]:
    """External files a .gltf references (buffers and images), which are part
    of its content: a changed .bin must change the key."""
    try:
        with open(path, "rb") as fh:
            doc = json.load(fh)
    except (OSError, ValueError):
        return []
    folder = os.path.dirname(os.path.abspath(path))
    out = []
    for group in ("buffers", "images"):
        for item in doc.get(group, []) or []:
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and uri and not uri.startswith("data:"):
                out.append(os.path.join(folder, unquote(uri)))
    return out


def file_digest(path: str | os.PathLike) -> str:
    """sha256 hex of a mesh file's bytes (and, for .gltf, of the files it
    references; for USD, of the other layers it composes)."""
    path = os.fspath(path)
    h = hashlib.sha256()
    _hash_file(h, path)
    extras = []
    if path.lower().endswith(".gltf"):
        extras = _gltf_buffers(path)
    elif is_usd(path) and not path.lower().endswith(".usdz"):  # a package holds its layers
        extras = layer_files(path)
    for extra in extras:
        h.update(b"\0" + os.path.basename(extra).encode())
        if os.path.isfile(extra):
            _hash_file(h, extra)
    return h.hexdigest()


def arrays_digest(*arrays: np.ndarray | None) -> str:
    """sha256 hex of arrays' dtypes, shapes and bytes (any shape and dtype;
    None hashes as absent)."""
    h = hashlib.sha256()
    for a in arrays:
        if a is None:
            h.update(b"none;")
            continue
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape};".encode())
        h.update(a.data)
    return h.hexdigest()


def mesh_digest(md) -> str:
    """Content digest of a loaded MeshData (for meshes passed as objects)."""
    return arrays_digest(md.positions, md.faces, md.normals, md.uvs)


@functools.lru_cache(maxsize=4)
def sources_digest(names: tuple[str, ...] | None = None) -> str:
    """sha256 hex of the package's own source files (all .py, .cl and .h when
    names is None): a stale cache entry or batch key never outlives a code change,
    even one made without a version bump."""
    here, kdir = package_dir(), kernel_dir()
    if names is None:
        # installed, kernels/ sits inside the package with an __init__.py; in
        # a checkout beside it: leave that file out, so both digest alike
        inside = os.path.join(os.path.abspath(kdir), "")
        files = sorted(f for f in glob.glob(os.path.join(here, "**", "*.py"), recursive=True)
                       if not os.path.abspath(f).startswith(inside))
        for pattern in ("*.cl", "*.h"):
            files += sorted(glob.glob(os.path.join(kdir, pattern)))
    else:
        files = [os.path.join(kdir if n.endswith((".cl", ".h")) else here, n) for n in names]
    h = hashlib.sha256()
    for f in files:
        h.update(os.path.relpath(f, kdir if f.endswith((".cl", ".h")) else here).encode()
                 + b"\0")
        try:
            with open(f, "rb") as fh:
                h.update(fh.read())
        except OSError:
            h.update(b"missing")
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def _xatlas_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("xatlas")
    except metadata.PackageNotFoundError:
        return "unknown"


def geometry_key(mesh_id: str, params) -> str:
    """Cache key of a bake's geometry: mesh content digest + everything that
    decides the unwrap, the raster and the gutter assignment."""
    doc = {
        "format": FORMAT,
        "version": __version__,
        "sources": sources_digest(GEOMETRY_SOURCES),
        "xatlas": _xatlas_version(),
        "mesh": mesh_id,
        "uv": params.uv,
        "width": params.width,
        "height": params.height,
        "margin": params.margin,
        "unwrap_method": params.unwrap_method,
        "unwrap_attempts": [sorted(a.items()) for a in ATTEMPTS],
        "subpixel": SUBPIXEL,
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def charts_salt() -> str:
    """What cached charts depend on besides ``charts.chart_key``: the
    charting code (a digest of CHART_SOURCES), xatlas' version, the tool's."""
    return json.dumps({"sources": sources_digest(CHART_SOURCES), "xatlas": _xatlas_version(),
                       "version": __version__}, sort_keys=True)
