"""The last resort for a piece xatlas cannot chart: planar projections.

Faces are grouped by the axis their normal is closest to (six directions),
and each group split into edge-connected patches; a patch is projected onto
its axis plane (no triangle in it leans more than ~55 degrees from the axis,
so the stretch stays bounded).  A patch whose projection folds over itself is
laid out triangle by triangle instead (each one isometric: no overlap can
arise).  Pure NumPy: nothing here can crash the process.
"""

from __future__ import annotations

import numpy as np

from .graph import connected_components
from .worker import isometric

# The two in-plane axes for each dominant direction, ordered so a face that
# faces that direction stays counter-clockwise in UV.
_PLANES = {0: (1, 2), 1: (2, 0), 2: (0, 1)}


def _patches(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F,) int64 patch of each face, (F,) int64 signed axis code 0..5."""
    p = positions[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    axis = np.argmax(np.abs(n), axis=1)
    code = axis * 2 + (n[np.arange(len(n)), axis] < 0)
    # faces sharing an edge and a direction are one patch
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    fid = np.repeat(np.arange(faces.shape[0]), 3)
    key = (e[:, 0] * (positions.shape[0] + 1) + e[:, 1]) * 6 + code[fid]
    order = np.argsort(key, kind="stable")
    same = key[order][1:] == key[order][:-1]
    a, b = fid[order][:-1][same], fid[order][1:][same]
    return connected_components(faces.shape[0], a, b), code


def _folds(uv: np.ndarray) -> bool:
    """Whether projected triangles (f, 3, 2) cover a texel centre twice
    (checked at up to 256 texels across the patch)."""
    from ..reference.kernels import raster_coverage_count

    lo, hi = uv.reshape(-1, 2).min(axis=0), uv.reshape(-1, 2).max(axis=0)
    span = float((hi - lo).max()) or 1.0
    q = (uv.reshape(-1, 2) - lo) / span * 0.98 + 0.01
    faces = np.arange(q.shape[0]).reshape(-1, 3)
    return bool((raster_coverage_count(q, faces, 256, 256) > 1).any())


def planar_charts(positions: np.ndarray, faces: np.ndarray) -> dict:
    """Charts for one piece, as the worker's ``chart_one`` returns them.

    positions (V, 3) float64, faces (F, 3) int64.  Returns uvs (3F, 2)
    float64 (unscaled: the caller normalizes each chart's area), faces (F, 3)
    int64 into uvs, vmapping (3F,) int64 into positions, chart (F,) int64.
    """
    patch, code = _patches(positions, faces)
    uv = np.zeros((faces.shape[0], 3, 2))
    chart = np.empty(faces.shape[0], np.int64)
    n_chart = 0
    for k in range(int(patch.max()) + 1):
        sel = np.flatnonzero(patch == k)
        axis = int(code[sel[0]]) // 2
        i, j = _PLANES[axis]
        if code[sel[0]] % 2:  # facing -axis: mirror to keep the winding
            i, j = j, i
        proj = positions[faces[sel]][:, :, [i, j]]
        if sel.size > 1 and _folds(proj):
            uv[sel] = isometric(positions, faces[sel])
            chart[sel] = n_chart + np.arange(sel.size)
            n_chart += sel.size
        else:
            uv[sel] = proj
            chart[sel] = n_chart
            n_chart += 1
    # corners of one chart at one vertex become one UV vertex: the packer
    # tells charts apart by shared vertices
    key = np.repeat(chart, 3) * positions.shape[0] + faces.reshape(-1)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return {"uvs": uv.reshape(-1, 2)[first], "faces": inverse.reshape(-1, 3).astype(np.int64),
            "vmapping": faces.reshape(-1)[first].astype(np.int64), "chart": chart}
