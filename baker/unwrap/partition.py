"""Split a mesh into pieces of bounded size, and the checks made before any
unwrap (outlier vertices, a time budget that fits the mesh).

xatlas' charting cost grows much faster than the number of faces it is given
(measured: docs/unwrap.md, Measurements), so the partitioned unwrap charts
small pieces and packs all their charts at once.
"""

from __future__ import annotations

import numpy as np

from ..errors import BakeInputError

# A vertex this many robust extents from the median of the mesh is treated
# as corruption (a flipped exponent byte), not geometry: it would make
# xatlas' extent, and so its grids, absurd.
OUTLIER_EXTENTS = 1000.0


def face_components(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(F,) int64 connected component of each face (faces sharing a vertex
    are connected), numbered in order of each component's first face."""
    from .graph import connected_components

    n = faces.shape[0]
    rows = np.repeat(np.arange(n, dtype=np.int64), 3)
    cols = n + faces.reshape(-1).astype(np.int64)
    label = connected_components(n + n_vertices, rows, cols)
    # renumber by first face (the graph's nodes are the faces, then the vertices)
    _, first, inv = np.unique(label[:n], return_index=True, return_inverse=True)
    return np.argsort(np.argsort(first, kind="stable"), kind="stable")[inv].astype(np.int64)


def _split_by_components(idx: np.ndarray, comp: np.ndarray,
                         centroids: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Faces `idx` split in two without cutting a connected component: the
    components ordered along the longest axis of their centroids, cut where
    half the faces are passed.  None if `idx` is one component."""
    labels, inv, counts = np.unique(comp[idx], return_inverse=True, return_counts=True)
    if labels.size < 2:
        return None
    centre = np.stack([np.bincount(inv, centroids[idx, k], labels.size) for k in range(3)], 1)
    centre /= counts[:, None]
    axis = int(np.argmax(centre.max(axis=0) - centre.min(axis=0)))
    order = np.lexsort((labels, centre[:, axis]))
    k = int(np.searchsorted(np.cumsum(counts[order]), idx.size // 2))
    low = np.zeros(labels.size, bool)
    low[order[:min(max(k, 1), labels.size - 1)]] = True
    return idx[low[inv]], idx[~low[inv]]


def partition_faces(positions: np.ndarray, faces: np.ndarray, max_faces: int) -> list[np.ndarray]:
    """Recursive bisection of face centroids, never cutting a connected
    component that can stay whole: a set of several components is split
    between components (``_split_by_components``), a single one at the
    median of the longest axis.  Cutting a body leaves its long thin faces
    without neighbours: a set of many bodies cut by the median alone charts
    into several times the charts it gives charted whole
    (measured: docs/unwrap.md, Measurements).

    positions (V, 3) float64, faces (F, 3) int64.  Returns the pieces in a
    fixed depth-first order, each an (n,) int64 array of face indices,
    ascending, n <= max_faces; together they are every face exactly once.
    Deterministic: only the geometry decides (argpartition's introselect is
    deterministic; ties on the median go by index order within the piece).
    """
    centroids = positions[faces].mean(axis=1)
    comp = face_components(faces, positions.shape[0])
    pieces: list[np.ndarray] = []
    stack = [np.arange(faces.shape[0], dtype=np.int64)]
    while stack:
        idx = stack.pop()
        if idx.size <= max_faces:
            pieces.append(idx)
            continue
        split = _split_by_components(idx, comp, centroids)
        if split is None:
            c = centroids[idx]
            axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
            half = idx.size // 2
            order = np.argpartition(c[:, axis], half, kind="introselect")
            split = np.sort(idx[order[:half]]), np.sort(idx[order[half:]])
        # pushed high half first so the low half is split (and listed) first
        stack.append(split[1])
        stack.append(split[0])
    return pieces


def check_outliers(positions: np.ndarray, faces: np.ndarray, source: str = "the mesh") -> None:
    """Raise BakeInputError if a used vertex lies absurdly far from the rest.

    positions (V, 3) float64, faces (F, 3) int64.  The robust extent is the
    1st-99th percentile range per axis (at least 1e-12 of the largest
    coordinate, so a flat mesh is fine); a vertex more than OUTLIER_EXTENTS
    robust extents from the median, on any axis, is named with its index and
    coordinates.
    """
    from ..io.mesh import used_vertices

    used = used_vertices(faces, positions.shape[0])
    p = positions[used]
    if p.shape[0] < 8:
        return
    lo, med, hi = np.percentile(p, [1.0, 50.0, 99.0], axis=0)
    extent = max(float((hi - lo).max()), 1e-12 * float(np.abs(med).max()), 1e-300)
    far = np.abs(p - med).max(axis=1) / extent
    worst = int(np.argmax(far))
    if far[worst] > OUTLIER_EXTENTS:
        v = int(used[worst])
        x, y, z = (f"{c:.6g}" for c in positions[v])
        raise BakeInputError(
            f"{source}: vertex {v} at ({x}, {y}, {z}) is {far[worst]:.3g} times the extent "
            f"of the rest of the mesh ({extent:.6g}) from its centre: a corrupted "
            "coordinate? Fix or remove that vertex"
        )


# xatlas works in float32 with absolute epsilons (a face of UV area under
# FLT_EPSILON is degenerate, vertices within FLT_EPSILON are one), so it
# charts a mesh well only near unit scale: far below it a mesh charts into
# many times the charts and covers a fraction of the texture, or every
# piece crashes and gets planar charts; far above it the charts multiply
# too (measured: docs/unwrap.md, Measurements).  What xatlas sees (a piece,
# a whole mesh, the charts it packs) is therefore scaled by a power of two
# (exact, so nothing else changes) into [1, 2) across when it lies outside
# [XATLAS_SMALLEST, XATLAS_LARGEST]: the range is wide enough that every
# shared mesh lies inside and keeps its charts bit for bit.
XATLAS_SMALLEST = 2.0 ** -6
XATLAS_LARGEST = 2.0 ** 24


def xatlas_scale(extent: float) -> float:
    """The power of two to multiply coordinates `extent` across by before
    xatlas sees them: 1 inside [XATLAS_SMALLEST, XATLAS_LARGEST] (or for no
    extent), else the one that brings the extent into [1, 2)."""
    if not (np.isfinite(extent) and extent > 0) or XATLAS_SMALLEST <= extent <= XATLAS_LARGEST:
        return 1.0
    return float(2.0 ** -np.floor(np.log2(extent)))


def unwrap_budget(n_faces: int, limit: float) -> float:
    """Seconds one xatlas run over `n_faces` faces may take before it counts
    as a hang: 5 s plus 2 ms a face (a 100k-face whole-mesh unwrap takes
    about a minute on 2 cores), never more than `limit` (--unwrap-timeout)."""
    return float(min(limit, 5.0 + 2e-3 * n_faces))


# Meshes of at most this many faces chart and pack thoroughly (see
# unwrap.charts_for and pack.pack_charts): charting them costs ~1 s, so
# speed matters less there than the atlas.
SMALL_MESH_FACES = 10_000


# Up to this many faces xatlas charts a mesh once, with the chart merging
# on (unwrap.charts_for): on such a mesh the merging costs 1.0-1.35x the
# charting without it, not the 2x of a large scan's pieces
# (measured: docs/unwrap.md, Measurements).
MID_MESH_FACES = 50_000


# No piece is larger than a small mesh, however small the texture
# (piece_faces): xatlas' time a face grows with the piece, so a large mesh
# charted as one piece for a tiny texture costs several times the CPU of
# pieces this size (measured: docs/unwrap.md, Measurements).
MAX_PIECE_FACES = SMALL_MESH_FACES


def piece_faces(n_faces: int, width: int, height: int, margin: int, base: int,
                room: int = 16) -> int:
    """Faces per piece: `base`, unless the texture is too small for that
    many pieces.  Every piece adds chart borders, each with its gutter, so a
    piece should get at least (room * margin)^2 texels of the half of the
    texture charts typically fill, and a small mesh on a small texture stays
    one piece instead of being cut into pieces whose borders and gutters
    leave most of it empty (measured: docs/unwrap.md, Measurements).
    Crowded textures (``gutter_share``) chart with room = CROWDED_ROOM.
    Never more than MAX_PIECE_FACES (or `base`, if larger)."""
    if margin <= 0:
        return base
    most = max(1, int(0.5 * width * height / (room * margin) ** 2))
    return max(base, min(-(-n_faces // most), MAX_PIECE_FACES))


# When the charts' gutters alone would take more than this share of the
# texture (``gutter_share``), it is crowded: the mesh is charted again into
# fewer, larger charts (xatlas' chart merging on, pieces given
# CROWDED_ROOM; 1.9-2.2x the first charting's CPU), and unwrap.charts_for keeps the
# set that packs denser.  Below this share the first charting covers about
# as much as a whole-mesh unwrap; above it the gutters eat the texture and
# coverage falls away as the texture shrinks, which charting into fewer
# charts wins back (measured: docs/unwrap.md, Measurements).
CROWDED_SHARE = 0.055
CROWDED_ROOM = 24


def gutter_share(n_charts: float, width: int, height: int, margin: int) -> float:
    """The share of a width x height texture that `n_charts` charts' gutters
    would take were each chart a point: (2 * margin + 1)^2 texels each."""
    return n_charts * (2 * margin + 1) ** 2 / max(width * height, 1)
