"""Connected components of an undirected graph.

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

