"""Charting by projection (a prototype for issue 22): faces grouped by the
direction their smoothed normal is nearest to, each edge-connected group
projected orthographically onto the plane across its direction.

A triangle whose normal makes an angle t with its chart's direction is
squeezed by cos t across the plane, so its anisotropy (the ratio of the
singular values of its UV -> 3D Jacobian) is exactly 1 / cos t; the
directions are dense enough (DIRECTIONS) that the area-weighted mean stays
near 1.05 where Smart UV Project's 66 degree limit gives 1.19.  A triangle
facing away from its chart's direction by more than MAX_ANGLE is given the
direction its own normal is nearest to.  Small charts (noise along the
borders between directions) are merged into a neighbour whose direction
they lean from by at most MAX_ANGLE.  Pure NumPy and SciPy: no worker
process, no xatlas; the pack is the usual one (baker/unwrap/pack.py).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..io.mesh import MeshData
from .charts import Charts, _normalized

# Subdivisions of the icosahedron whose vertices are the chart directions:
# 1 gives 42 directions, every unit vector within ~20 degrees of one.
DIRECTIONS = 1
# The most a triangle may lean from its chart's direction (anisotropy
# 1 / cos: 1.41 at 45 degrees).
MAX_ANGLE = 45.0
# Charts of at most this many faces are merged into a neighbour where they can be.
SMALL_CHART = 8
MERGE_PASSES = 4


def directions(subdivisions: int = DIRECTIONS) -> np.ndarray:
    """(D, 3) float64 unit vectors: an icosphere's vertices."""
    import trimesh

    return np.asarray(trimesh.creation.icosphere(subdivisions=subdivisions).vertices,
                      np.float64)


def face_adjacency(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """(E,) int64 pairs of faces sharing an edge (consecutive ones along a
    non-manifold edge)."""
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    key = e[:, 0] * np.int64(n_vertices) + e[:, 1]
    fid = np.repeat(np.arange(faces.shape[0], dtype=np.int64), 3)
    order = np.argsort(key, kind="stable")
    k = key[order]
    same = k[1:] == k[:-1]
    return fid[order][:-1][same], fid[order][1:][same]


def _components(label: np.ndarray, a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    keep = label[a] == label[b]
    g = coo_matrix((np.ones(int(keep.sum()), np.int8), (a[keep], b[keep])), shape=(n, n))
    return connected_components(g, directed=False)[1].astype(np.int64)


def project_charts(mesh: MeshData, subdivisions: int = DIRECTIONS,
                   max_angle: float = MAX_ANGLE, small: int = SMALL_CHART) -> Charts:
    """Charts of `mesh` by projection (see the module docstring)."""
    t0 = time.perf_counter()
    pos, faces = mesh.positions, mesh.faces
    n = faces.shape[0]
    tri = pos[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    fn = cross / np.maximum(np.linalg.norm(cross, axis=1), 1e-300)[:, None]
    d = directions(subdivisions)
    # the smoothed normal picks the direction (noise would split charts),
    # the face's own keeps it within max_angle of it
    smooth = mesh.normals[faces].sum(axis=1)
    label = np.argmax(smooth @ d.T, axis=1)
    cos_max = np.cos(np.radians(max_angle))
    off = (fn * d[label]).sum(axis=1) < cos_max
    label[off] = np.argmax(fn[off] @ d.T, axis=1)
    a, b = face_adjacency(faces, pos.shape[0])
    chart = _components(label, a, b, n)
    for _ in range(MERGE_PASSES):
        size = np.bincount(chart)
        small_face = size[chart] <= small
        # an edge from a small chart's face into a larger chart whose
        # direction the face can take
        moved = False
        for x, y in ((a, b), (b, a)):
            cand = small_face[x] & (size[chart[y]] > size[chart[x]])
            cand &= (fn[x] * d[label[y]]).sum(axis=1) >= cos_max
            if cand.any():
                # each small chart takes the direction of its largest neighbour
                cx, ly, sy = chart[x[cand]], label[y[cand]], size[chart[y[cand]]]
                order = np.lexsort((-sy, cx))
                first = np.concatenate([[True], cx[order][1:] != cx[order][:-1]])
                new = np.full(size.size, -1, np.int64)
                new[cx[order][first]] = ly[order][first]
                take = new[chart] >= 0
                ok = take & ((fn * d[np.maximum(new[chart], 0)]).sum(axis=1) >= cos_max)
                label[ok] = new[chart][ok]
                moved = moved or bool(ok.any())
        if not moved:
            break
        chart = _components(label, a, b, n)
    # faces that would flip (facing away from their direction) stand alone
    axis = d[label]
    # per chart, its own direction: the area-weighted mean normal of its faces
    nc = int(chart.max()) + 1
    mean = np.stack([np.bincount(chart, cross[:, k], nc) for k in range(3)], axis=1)
    mean /= np.maximum(np.linalg.norm(mean, axis=1), 1e-300)[:, None]
    good = (fn * mean[chart]).sum(axis=1) > 0.05
    axis = np.where(good[:, None], mean[chart], axis)
    # an orthonormal basis (u, v) across each face's axis, right-handed with it
    helper = np.where(np.abs(axis[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(helper, axis)
    u /= np.linalg.norm(u, axis=1)[:, None]
    v = np.cross(axis, u)
    alone = ~good | ((fn * axis).sum(axis=1) <= 0.05)
    if alone.any():
        chart[alone] = nc + np.arange(int(alone.sum()))
        u[alone] = tri[alone, 1] - tri[alone, 0]
        u[alone] /= np.maximum(np.linalg.norm(u[alone], axis=1), 1e-300)[:, None]
        v[alone] = np.cross(fn[alone], u[alone])
    chart = np.unique(chart, return_inverse=True)[1].astype(np.int64)
    chart, u, v = _unfold(tri, fn, chart, u, v)
    # one UV vertex per (chart, mesh vertex)
    key = np.repeat(chart, 3) * np.int64(pos.shape[0]) + faces.reshape(-1)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    vmap = faces.reshape(-1)[first].astype(np.int64)
    corner_face = np.repeat(np.arange(n), 3)[first]
    p = pos[vmap]
    uv = np.stack([(p * u[corner_face]).sum(axis=1), (p * v[corner_face]).sum(axis=1)], axis=1)
    uf = inverse.reshape(-1, 3).astype(np.int64)
    charts = Charts(uvs=_normalized(uv, uf, chart, p), faces=uf, chart=chart, vmapping=vmap,
                    pieces=1)
    charts.seconds = time.perf_counter() - t0
    return charts


def _folds(uv: np.ndarray) -> bool:
    """Whether projected triangles (f, 3, 2) cover a texel centre twice,
    rasterized at 256 texels across (1024 for a chart of over 2000 faces)."""
    from ..reference.kernels import raster_coverage_count

    side = 256 if uv.shape[0] <= 2000 else 1024
    lo, hi = uv.reshape(-1, 2).min(axis=0), uv.reshape(-1, 2).max(axis=0)
    span = float((hi - lo).max()) or 1.0
    q = (uv.reshape(-1, 2) - lo) / span * 0.98 + 0.01
    return bool((raster_coverage_count(q, np.arange(q.shape[0]).reshape(-1, 3), side, side)
                 > 1).any())


def _folded(uv: np.ndarray, chart: np.ndarray, charts: np.ndarray) -> list[int]:
    """Which of `charts` cover a texel centre twice, each rasterized alone at
    up to 256 texels across (planar._folds).  uv (F, 3, 2) per face corner."""

    order = np.argsort(chart, kind="stable")
    lo = np.searchsorted(chart[order], charts, side="left")
    hi = np.searchsorted(chart[order], charts, side="right")
    out = []
    for k, c in enumerate(charts):
        sel = order[lo[k]:hi[k]]
        if sel.size > 1 and _folds(uv[sel]):
            out.append(int(c))
    return out


def _unfold(tri, fn, chart, u, v):
    """Charts whose projection overlaps itself split: bisected across the
    longest axis of their face centroids (each half projected along its own
    mean normal) until no half folds; a face left alone is laid flat."""
    uv = np.stack([(tri * u[:, None]).sum(axis=2), (tri * v[:, None]).sum(axis=2)], axis=2)
    size = np.bincount(chart)
    stack = [np.flatnonzero(chart == c) for c in _folded(uv, chart, np.flatnonzero(size > 1))]
    nxt = int(chart.max()) + 1
    cen = tri.mean(axis=1)
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    while stack:
        sel = stack.pop()
        if sel.size == 1:
            e = tri[sel, 1] - tri[sel, 0]
            u[sel] = e / max(float(np.linalg.norm(e)), 1e-300)
            v[sel] = np.cross(fn[sel], u[sel])
            chart[sel] = nxt
            nxt += 1
            continue
        c = cen[sel]
        axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        half = sel.size // 2
        order = np.argpartition(c[:, axis], half)
        for part in (sel[order[:half]], sel[order[half:]]):
            ax = (fn[part] * area[part, None]).sum(axis=0)
            ax /= max(float(np.linalg.norm(ax)), 1e-300)
            helper = np.array([1.0, 0.0, 0.0]) if abs(ax[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
            uu = np.cross(helper, ax)
            uu /= np.linalg.norm(uu)
            vv = np.cross(ax, uu)
            suv = np.stack([tri[part] @ uu, tri[part] @ vv], axis=2)
            if ((fn[part] @ ax) <= 0.05).any() or (part.size > 1 and _folds(suv)):
                stack.append(part)
                continue
            chart[part] = nxt
            nxt += 1
            u[part], v[part] = uu, vv
    return np.unique(chart, return_inverse=True)[1].astype(np.int64), u, v
