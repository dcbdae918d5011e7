"""Connected components of an undirected graph, chart vertices (one per
chart and mesh vertex: ``chart_vertices``, shared by the projection's
charts and the copies of repeated faces) and each chart vertex's chart
(``vertex_charts``).

scipy.sparse.csgraph finds them, but importing it imports scipy.sparse,
scipy.sparse.linalg and scipy.linalg (0.3-0.5 s), a fixed cost a cold bake
of a 100k-face mesh would pay for a few milliseconds of work.  Small graphs
are labelled in NumPy here; big ones (SCIPY_EDGES edges and more), where
scipy's traversal is faster by more than its import (0.45 s against 0.25 s
on the 1.3M-face icosphere's face graph, and a charting labels it several
times), go to scipy.  Both number the components the same way.
"""

from __future__ import annotations

import numpy as np

SCIPY_EDGES = 500_000


def connected_components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) int64 component of each node, numbered in the order of each
    component's smallest node (as scipy.sparse.csgraph.connected_components
    numbers them, for directed=False).  a, b: (E,) int edges a[k] -- b[k].

    Min-label hooking with pointer jumping: each round every edge whose ends
    sit in two trees hooks the larger root under the smaller, then every
    node jumps to its root; a few rounds of vectorized passes (O(log n) on
    the meshes' face graphs).  A root is always its component's smallest
    node, which gives scipy's numbering."""
    if np.size(a) >= SCIPY_EDGES:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components as scipy_components

        # (float entries, as csgraph reads them: duplicate edges of a
        # coo_matrix are summed, and an int8 sum could wrap to 0)
        graph = coo_matrix((np.ones(np.size(a)), (a, b)), shape=(n, n))
        return scipy_components(graph, directed=False)[1].astype(np.int64)
    labels = np.arange(n, dtype=np.int64)
    a = np.asarray(a, np.int64)
    b = np.asarray(b, np.int64)
    while a.size:
        la, lb = labels[a], labels[b]
        apart = la != lb
        if not apart.any():
            break
        a, b, la, lb = a[apart], b[apart], la[apart], lb[apart]  # the rest are done
        np.minimum.at(labels, np.maximum(la, lb), np.minimum(la, lb))
        while True:  # every node to its root
            up = labels[labels]
            if np.array_equal(up, labels):
                break
            labels = up
    root = labels == np.arange(n)
    return (np.cumsum(root) - 1)[labels]  # roots numbered in order


def compact(labels: np.ndarray) -> np.ndarray:
    """(N,) int64 np.unique(labels, return_inverse=True)[1] of (N,) int64
    labels (the rank of each label among the distinct ones): by a mask over
    0 .. max when the labels are non-negative and not much larger than N
    (no sort), else by np.unique."""
    labels = np.asarray(labels).reshape(-1)
    if labels.size == 0:
        return labels.astype(np.int64)
    top = int(labels.max())
    if int(labels.min()) < 0 or top > 4 * labels.size + 1024:
        return np.unique(labels, return_inverse=True)[1].reshape(-1).astype(np.int64)
    present = np.zeros(top + 1, bool)
    present[labels] = True
    return (np.cumsum(present) - 1)[labels]


def chart_vertices(faces: np.ndarray, chart: np.ndarray,
                    n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """One chart vertex per (chart, mesh vertex): ((F, 3) int64 chart-vertex
    faces, (N,) int64 index of each chart vertex's first corner in
    faces.reshape(-1))."""
    corner_v = faces.reshape(-1)
    corner_c = np.repeat(chart, 3)
    n = corner_v.size
    if n == 0:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    # np.unique of the keys chart * n_vertices + vertex, without sorting
    # every corner: a vertex whose corners all lie in one chart (most) is one
    # key; only the corners of vertices on a chart border are sorted
    lo = np.full(n_vertices, np.iinfo(np.int64).max)
    hi = np.full(n_vertices, -1, np.int64)
    np.minimum.at(lo, corner_v, corner_c)
    np.maximum.at(hi, corner_v, corner_c)
    first_corner = np.full(n_vertices, n, np.int64)
    np.minimum.at(first_corner, corner_v, np.arange(n))
    single = np.flatnonzero((hi >= 0) & (lo == hi))  # used, one chart (ascending)
    border = np.flatnonzero(lo[corner_v] != hi[corner_v])  # corners of the others
    bkey = corner_c[border] * np.int64(n_vertices) + corner_v[border]
    bkeys, bfirst, binv = np.unique(bkey, return_index=True, return_inverse=True)
    keys = np.concatenate([lo[single] * np.int64(n_vertices) + single, bkeys])
    order = np.argsort(keys)  # (distinct keys: no ties)
    rank = np.empty(keys.size, np.int64)
    rank[order] = np.arange(keys.size)
    first = np.concatenate([first_corner[single], border[bfirst]])[order]
    vertex_rank = np.zeros(n_vertices, np.int64)
    vertex_rank[single] = rank[:single.size]
    inverse = vertex_rank[corner_v]
    inverse[border] = rank[single.size + binv.reshape(-1)]
    return inverse.reshape(-1, 3), first


def vertex_charts(n_uv: int, faces: np.ndarray, chart: np.ndarray) -> np.ndarray:
    """(N,) int64 the chart of each of `n_uv` chart vertices (0 for one no
    face uses).  faces (F, 3) int64 into them, chart (F,) int64 each face's
    (a chart vertex belongs to the one chart of the faces that use it)."""
    vchart = np.zeros(n_uv, np.int64)
    vchart[faces.reshape(-1)] = np.repeat(chart, 3)
    return vchart
