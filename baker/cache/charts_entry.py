"""The charts entry kind: a mesh's unpacked charts, apart from any packing.

Charts depend only on the geometry and the chart options
(``charts.chart_key``), never on the resolution, margin or texel density, so
a re-bake that changes those re-packs from this entry instead of charting
again (docs/unwrap.md).  One file per entry, ``<key>.charts.npz`` in the
geometry folder (so the folder's sweep of dead temporaries covers it),
written atomically (baker/io/files.py).  A file that fails to read, or whose
arrays do not fit the mesh it is asked for, is ignored (the bake charts
afresh and the new entry replaces it); writes never raise for a full or
read-only disk.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile

import numpy as np

from ..io.files import atomic_write
from ..unwrap.charts import Charts, charts_from_bytes, charts_to_bytes
from .size import DEFAULT_MAX, prune, touch

# Bumped whenever the entry's layout changes.
CHARTS_FORMAT = 1


def charts_problem(charts: Charts, n_faces: int, n_verts: int) -> str | None:
    """Why cached charts cannot serve a mesh of n_faces faces and n_verts
    vertices, or None.  Checked: every array's shape and dtype kind, indices
    in range, finite UVs, chart ids 0 .. n_charts - 1."""
    uvs, faces, chart, vmap = charts.uvs, charts.faces, charts.chart, charts.vmapping
    n = uvs.shape[0] if uvs.ndim == 2 else -1
    if uvs.shape != (n, 2) or uvs.dtype.kind != "f" or not np.isfinite(uvs).all():
        return "bad chart UVs"
    if faces.shape != (n_faces, 3) or chart.shape != (n_faces,) or vmap.shape != (n,):
        return "arrays that do not fit the mesh"
    if any(a.dtype.kind not in "iu" for a in (faces, chart, vmap)):
        return "non-integer indices"
    if n_faces and (faces.min() < 0 or faces.max() >= n or chart.min() < 0
                    or chart.max() >= n_faces):
        return "face indices out of range"
    if n and (vmap.min() < 0 or vmap.max() >= n_verts):
        return "a vertex mapping out of range"
    return None


class ChartsCache:
    """Cached charts in `folder` (a GeometryCache's), keyed by
    ``charts.chart_key`` combined with `salt` (the charting code's sources
    digest and xatlas' version, from baker/cache/keys.py).

    ``load`` returns None for a missing or bad entry (``last_error`` says why
    for a bad one); ``store`` returns whether the entry was written
    (``last_error`` says why not)."""

    def __init__(self, folder: str, salt: str, max_bytes: int | None = DEFAULT_MAX):
        self.folder = folder
        self.salt = salt
        self.last_error: str | None = None
        self.max_bytes = max_bytes  # the folder's size cap (baker/cache/size.py)

    def entry_key(self, chart_key: str) -> str:
        doc = {"format": CHARTS_FORMAT, "charts": chart_key, "salt": self.salt}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()

    def path(self, chart_key: str) -> str:
        return os.path.join(self.folder, f"{self.entry_key(chart_key)}.charts.npz")

    def load(self, chart_key: str, n_faces: int, n_verts: int) -> Charts | None:
        self.last_error = None
        path = self.path(chart_key)
        if not os.path.exists(path):
            return None
        try:
            with open(path, "rb") as fh:
                data = fh.read()
            with np.load(io.BytesIO(data), allow_pickle=False) as z:
                key = bytes(z["entry_key"]).decode("utf-8")
            if key != self.entry_key(chart_key):
                raise ValueError("entry does not match its key")
            charts = charts_from_bytes(data)
            problem = charts_problem(charts, n_faces, n_verts)
            if problem:
                raise ValueError(problem)
        except (OSError, ValueError, KeyError, TypeError, EOFError, UnicodeDecodeError,
                zipfile.BadZipFile) as exc:
            self.last_error = (f"ignored a corrupt charts cache entry {path} "
                               f"({type(exc).__name__}: {str(exc)[:80]}); charted afresh")
            return None
        touch(path)  # used now: the last to be evicted
        return charts

    def store(self, chart_key: str, charts: Charts) -> bool:
        """Write the entry atomically: the charts' .npz plus its own key, so a
        file renamed or copied under another name is refused on read."""
        key = np.frombuffer(self.entry_key(chart_key).encode("utf-8"), np.uint8)
        try:
            os.makedirs(self.folder, exist_ok=True)
            atomic_write(self.path(chart_key), _with_key(charts_to_bytes(charts), key))
        except OSError as exc:
            self.last_error = f"could not write the charts cache in {self.folder}: {exc}"
            return False
        prune(self.folder, self.max_bytes, keep=self.entry_key(chart_key))
        return True


def _with_key(npz: bytes, key: np.ndarray) -> bytes:
    """The .npz bytes with one more member, ``entry_key`` (uint8 UTF-8)."""
    with np.load(io.BytesIO(npz), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    buf = io.BytesIO()
    np.savez(buf, entry_key=key, **arrays)
    return buf.getvalue()
