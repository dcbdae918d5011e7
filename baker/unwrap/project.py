"""Charting by projection: the unwrap of big meshes (``--unwrap-method
project``, and the default's choice above PROJECT_FACES faces; see
docs/unwrap.md for where each path is used and why).

Faces are grouped by the direction their smoothed normal is nearest to
(an icosphere's vertices, fitted to the mesh's normals by a few Lloyd
rounds: ``fitted_directions``; a flat quad's two triangles by their own
normal: ``labelling_normals``); each edge-connected group is a chart
projected orthographically along its area-weighted mean normal.  A triangle whose
normal makes an angle t with its chart's axis is squeezed by cos t across
the plane, so its anisotropy (the ratio of the singular values of its
UV -> 3D Jacobian) is exactly 1 / cos t; the directions are dense enough
(DIRECTIONS) that the area-weighted mean stays near 1.07 where Smart UV
Project's 66 degree limit gives 1.19.  Small charts (noise along the borders
between directions) are merged into a neighbour whose direction they lean
from by at most MAX_ANGLE.

A projection may overlap itself (a fold, a curl, a surface that wraps
around its axis).  ``overlapping`` decides it exactly for every chart at
once (crossings of the projected boundary edges found through a grid hash,
edges shared the wrong way round, boundary loops nested the same way); a
chart that fails is cut in half across the longest extent of its face
centroids, each half re-projected along its own mean normal, until none
fails.  Every decision of these rounds is a chart's own, so whole charts
go through them on two threads (``_chart_groups``: NumPy lets the GIL go
for most of their time) with the charts of one pass.  Each chart is then
turned in its plane to its smallest-area bounding box (``box_rotation``),
so the skyline of boxes
(baker/unwrap/layouts.py) wastes less.  Pure NumPy and SciPy: no worker
process, no xatlas, and nothing here depends on the resolution.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..io.mesh import MeshData
from .charts import Charts, _normalized
from .graph import chart_vertices, compact, connected_components, vertex_charts

# Subdivisions of the icosahedron whose vertices are the chart directions:
# 0 gives 12 directions, every unit vector within ~37 degrees of one; 1 (42
# directions) gives about twice the charts and half the coverage on a scan
# (measured: docs/unwrap.md, Measurements).
DIRECTIONS = 0
# The most a triangle may lean from its chart's direction (anisotropy
# 1 / cos: 1.41 at 45 degrees).
MAX_ANGLE = 50.0
# An atlas whose area-weighted mean anisotropy passes MEAN_ANISOTROPY (a
# mesh whose faces lean far from all twelve directions: a 13,890-face bunny
# averages 1.102) is charted again with faces leaning at most TIGHT_ANGLE
# from theirs (that bunny: 1.089, and 18 % more charts; a tighter limit for
# every mesh would cost the meshes under it up to 15 % of their coverage at
# 1024^2: measured, docs/unwrap.md, Measurements).
MEAN_ANISOTROPY = 1.10
TIGHT_ANGLE = 45.0
# The directions are fitted to the mesh's normals by FIT_ROUNDS Lloyd rounds
# over at most FIT_FACES of its faces (fitted_directions).
FIT_ROUNDS = 10
FIT_FACES = 65_536
# Two faces sharing an edge whose normals' dot passes COPLANAR_COS (under
# 0.001 degrees apart: a flat quad's two triangles, never two faces of a
# scan) take their direction from their own normal (labelling_normals).
COPLANAR_COS = 1.0 - 1e-10
# Charts of at most this many faces are merged into a neighbour where they can be.
SMALL_CHART = 128
MERGE_PASSES = 4
# A face leaning from its chart's axis by more than acos(FLAT_COS) (87
# degrees) is laid flat alone: projected, it would be a sliver.
FLAT_COS = 0.05
# Halvings of the charts that overlap themselves (each round halves every
# failing chart; a chart of one face never fails, so 2^ROUNDS faces suffice).
ROUNDS = 40
# The rounds run on this many threads, each over whole charts, on meshes of
# PARALLEL_FACES faces and more (the charts do not depend on it).
ROUND_GROUPS = 2
PARALLEL_FACES = 20_000
# Relative tolerance of the orientation tests: a pair of boundary edges
# closer than this (times the chart's squared extent) counts as touching,
# so rounding never lets a crossing through.
TOUCH = 1e-12
# The box search: every BOX_STEP degrees over the quarter turn (a box's
# area repeats every 90 degrees), then BOX_FINE around the best.
BOX_STEP = 2.0
BOX_FINE = 0.1
# A chart filling less than SPLIT_FILL of its box (a ring, a bent strip: the
# 102k torus' top fills 36 % of it) is cut into halves, quarters, ... up to
# 2^SPLIT_LEVELS parts, where the parts' boxes take less than SPLIT_GAIN of
# its own ...
SPLIT_FILL = 0.5
SPLIT_GAIN = 0.95
# ... each box counted with a gutter of SPLIT_GUTTER times the square root
# of the charts' area around it (about a 1024^2 texture's at margin 8): a
# cut adds a gutter, which small charts cannot afford.
SPLIT_GUTTER = 0.025
SPLIT_LEVELS = 3


def directions(subdivisions: int = DIRECTIONS) -> np.ndarray:
    """(D, 3) float64 unit vectors: an icosphere's vertices (trimesh's
    icosphere, in its order; subdivision 0, the default, is the icosahedron,
    written here so that charting a mesh does not import trimesh)."""
    if subdivisions == 0:
        phi = (1.0 + np.sqrt(5.0)) / 2.0
        a, b = 1.0 / np.sqrt(1.0 + phi * phi), phi / np.sqrt(1.0 + phi * phi)
        return np.array([[-a, b, 0], [a, b, 0], [-a, -b, 0], [a, -b, 0],
                         [0, -a, b], [0, a, b], [0, -a, -b], [0, a, -b],
                         [b, 0, -a], [b, 0, a], [-b, 0, -a], [-b, 0, a]], np.float64)
    import trimesh

    return np.asarray(trimesh.creation.icosphere(subdivisions=subdivisions).vertices,
                      np.float64)


def face_adjacency(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """(E,) int64 pairs of faces sharing an edge (consecutive ones along a
    non-manifold edge).  faces (F, 3) int64."""
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    key = e[:, 0] * np.int64(n_vertices) + e[:, 1]
    fid = np.repeat(np.arange(faces.shape[0], dtype=np.int64), 3)
    order = np.argsort(key, kind="stable")
    k = key[order]
    same = k[1:] == k[:-1]
    return fid[order][:-1][same], fid[order][1:][same]


def _components(label: np.ndarray, a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """(n,) int64 connected groups of faces of one label (a, b: adjacency)."""
    keep = label[a] == label[b]
    return connected_components(n, a[keep], b[keep])


def _basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u, v), each (K, 3) float64: an orthonormal basis across each unit
    `axis` (K, 3), (u, v, axis) right-handed, so a face whose normal leans
    towards its axis projects counter-clockwise."""
    helper = np.where(np.abs(axis[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(helper, axis)
    u /= np.linalg.norm(u, axis=1)[:, None]
    return u, np.cross(axis, u)


def fitted_directions(normals: np.ndarray, area: np.ndarray,
                      subdivisions: int = DIRECTIONS) -> np.ndarray:
    """(D, 3) float64 unit chart directions fitted to a mesh: ``directions``
    moved by FIT_ROUNDS Lloyd rounds, each direction to the area-weighted
    mean of the normals nearest to it (spherical k-means, seeded with the
    icosahedron; a direction no normal is nearest to stays).  Each round
    lowers the area-weighted lean of the faces from their directions, and on
    a mesh with an axis the directions turn to it: a capsule's body is cut
    along its length, not across its grain (measured: docs/unwrap.md,
    Measurements).  normals (F, 3) float64, not necessarily unit (each is
    normalized); area (F,) float64 weights.  At most FIT_FACES faces, every
    k-th, take part: the fit of a 1.3M-face mesh costs 0.1 s, not 1.6.
    Deterministic."""
    d = directions(subdivisions)
    step = max(1, -(-normals.shape[0] // FIT_FACES))
    nrm, w = normals[::step], area[::step]
    nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1), 1e-300)[:, None]
    for _ in range(FIT_ROUNDS):
        near = np.argmax(nrm @ d.T, axis=1)
        mean = np.stack([np.bincount(near, nrm[:, k] * w, d.shape[0]) for k in range(3)],
                        axis=1)
        norm = np.linalg.norm(mean, axis=1)
        d = np.where(norm[:, None] > 0, mean / np.maximum(norm, 1e-300)[:, None], d)
    return d


def labelling_normals(smooth: np.ndarray, fn: np.ndarray, a: np.ndarray,
                      b: np.ndarray) -> np.ndarray:
    """(F, 3) float64 the normal that picks each face's direction: `smooth`,
    the sum of its vertices' smoothed normals (noise would split charts;
    changed in place and returned), but its own
    where it lies in one plane with a neighbour (COPLANAR_COS): the two
    triangles of a flat quad then always take one direction.  A quad whose
    corners' normals lean apart (a cylinder's quad between two caps: one
    triangle has two corners on the bottom rim, the other two on the top)
    would otherwise split along its diagonal wherever it faces between two
    directions, and its chart become a comb of half quads.  fn (F, 3) unit
    face normals; a, b (E,) int64 faces sharing an edge."""
    flat = (fn[a] * fn[b]).sum(axis=1) > COPLANAR_COS
    own = np.zeros(fn.shape[0], bool)
    own[a[flat]] = True
    own[b[flat]] = True
    smooth[own] = fn[own]
    return smooth


def _direction_labels(normals: np.ndarray, fn: np.ndarray, d: np.ndarray,
                      max_angle: float) -> np.ndarray:
    """(F,) int64 the direction (index into d (D, 3)) each face takes:
    nearest to its labelling normal (normals (F, 3)), or to its own where
    that leaves it more than max_angle from the direction."""
    label = np.argmax(normals @ d.T, axis=1)
    cos_max = np.cos(np.radians(max_angle))
    off = (fn * d[label]).sum(axis=1) < cos_max
    label[off] = np.argmax(fn[off] @ d.T, axis=1)
    return label


def _initial_labels(n: int, fn: np.ndarray, a: np.ndarray, b: np.ndarray, d: np.ndarray,
                    max_angle: float, small: int, label: np.ndarray) -> np.ndarray:
    """(n,) int64 direction-connected groups of faces, small ones merged
    (label: _direction_labels' answer, changed in place; d (D, 3) the
    directions)."""
    cos_max = np.cos(np.radians(max_angle))
    chart = _components(label, a, b, n)
    for _ in range(MERGE_PASSES):
        size = np.bincount(chart)
        small_face = size[chart] <= small
        moved = False
        # an edge from a small chart's face into a larger chart whose
        # direction the face can take
        for x, y in ((a, b), (b, a)):
            # (the cheap tests first, the direction only where they pass)
            cand = np.flatnonzero(small_face[x])
            cand = cand[size[chart[y[cand]]] > size[chart[x[cand]]]]
            cand = cand[(fn[x[cand]] * d[label[y[cand]]]).sum(axis=1) >= cos_max]
            if cand.size:
                # each small chart takes the direction of its largest neighbour
                cx, ly, sy = chart[x[cand]], label[y[cand]], size[chart[y[cand]]]
                order = np.lexsort((ly, -sy, cx))
                first = np.concatenate([[True], cx[order][1:] != cx[order][:-1]])
                new = np.full(size.size, -1, np.int64)
                new[cx[order][first]] = ly[order][first]
                to = new[chart]
                take = np.flatnonzero(to >= 0)
                ok = take[(fn[take] * d[to[take]]).sum(axis=1) >= cos_max]
                label[ok] = to[ok]
                moved = moved or bool(ok.size)
        if not moved:
            break
        chart = _components(label, a, b, n)
    return chart


def _project(tri: np.ndarray, fn: np.ndarray, area: np.ndarray,
             chart: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each face projected along its chart's area-weighted mean normal:
    ((F, 3, 2) float64 corner UVs, (F,) bool faces leaning more than
    acos(FLAT_COS) from that axis).  tri (F, 3, 3), fn (F, 3) unit normals,
    area (F,) float64, chart (F,) int64 compact labels."""
    nc = int(chart.max()) + 1
    mean = np.stack([np.bincount(chart, fn[:, k] * area, nc) for k in range(3)], axis=1)
    norm = np.linalg.norm(mean, axis=1)
    mean = np.where(norm[:, None] > 0, mean / np.maximum(norm, 1e-300)[:, None], [[0, 0, 1.0]])
    axis = mean[chart]
    flat = (fn * axis).sum(axis=1) <= FLAT_COS
    u, v = _basis(axis)
    # a flat face is laid in its own plane, its first edge along u
    if flat.any():
        e = tri[flat, 1] - tri[flat, 0]
        u[flat] = e / np.maximum(np.linalg.norm(e, axis=1), 1e-300)[:, None]
        v[flat] = np.cross(fn[flat], u[flat])
    uv = np.stack([np.einsum("fkj,fj->fk", tri, u), np.einsum("fkj,fj->fk", tri, v)], axis=2)
    return uv, flat


def overlapping(uv: np.ndarray, faces: np.ndarray, chart: np.ndarray) -> np.ndarray:
    """(C,) bool: which charts' triangles overlap (share any point but the
    edges and vertices they share in `faces`), decided exactly in float64
    with a touching tolerance (TOUCH) that errs towards "overlap".

    uv (N, 2) float64 chart-vertex positions; faces (F, 3) int64 into uv,
    each triangle counter-clockwise (a clockwise or degenerate one fails
    its chart); chart (F,) int64 compact labels, C = chart.max() + 1.

    Triangles that all turn one way form a map that is one-to-one exactly
    when (1) every interior edge has its two triangles on opposite sides,
    (2) no two boundary edges cross or touch (but at a shared vertex), and
    (3) the boundary's loops wind once: exactly one loop (the outer one)
    runs counter-clockwise and the holes clockwise (by the degree of the
    map: with simple, disjoint loops the number of triangles over a point
    is the number of loops around it counted by their turn), and (4) the
    triangles around each vertex turn once about it (an inner vertex's
    corner angles sum to 2 pi, not 4 pi; a boundary vertex's to less)."""
    nc = int(chart.max()) + 1
    bad = np.zeros(nc, bool)
    t = uv[faces]
    # the corner angles (for (4)) on a thread while the edges are sorted
    pool = ThreadPoolExecutor(1)
    angles = pool.submit(_corner_angles, t)
    pool.shutdown(wait=False)
    signed = ((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
              - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    lo = np.full((nc, 2), np.inf)
    hi = np.full((nc, 2), -np.inf)
    vchart = vertex_charts(uv.shape[0], faces, chart)
    np.minimum.at(lo, vchart, uv)
    np.maximum.at(hi, vchart, uv)
    extent2 = np.maximum(((hi - lo) ** 2).sum(axis=1), 1e-300)  # (C,) squared diagonal
    bad[chart[~(signed > TOUCH * extent2[chart])]] = True
    # (1) directed edges; an undirected edge used twice must run both ways
    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    ech = np.repeat(chart, 3)
    und = np.sort(e, axis=1)
    key = und[:, 0] * np.int64(uv.shape[0]) + und[:, 1]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    start = np.concatenate([[True], ks[1:] != ks[:-1]])
    gid = np.cumsum(start) - 1
    count = np.bincount(gid)
    fwd = np.bincount(gid, (e[order, 0] < e[order, 1]).astype(np.float64))
    wrong = (count > 2) | ((count == 2) & (fwd != 1))
    bad[ech[order][wrong[gid]]] = True
    boundary = order[(count == 1)[gid]]  # directed boundary edges, by undirected key
    be, bch = e[boundary], ech[boundary]
    # (4) the triangles around a vertex turn once: an inner vertex's angles
    # sum to 2 pi (not 4 pi: a fan wrapped twice), a boundary vertex's to less
    on_boundary = np.zeros(uv.shape[0], bool)
    on_boundary[be.reshape(-1)] = True
    turn = np.bincount(faces.reshape(-1), angles.result().reshape(-1), uv.shape[0])
    limit = np.where(on_boundary, 2.0 * np.pi * (1.0 - 1e-9), 3.0 * np.pi)
    bad[vchart[turn > limit]] = True
    if be.size == 0:
        return bad
    # (3) the boundary's loops (connected through their vertices) and their
    # signed areas: exactly one counter-clockwise per chart
    nv = uv.shape[0]
    loop = connected_components(nv, be[:, 0], be[:, 1])[be[:, 0]]
    pa, pb = uv[be[:, 0]], uv[be[:, 1]]
    larea = np.bincount(loop, pa[:, 0] * pb[:, 1] - pb[:, 0] * pa[:, 1])
    lchart = np.zeros(larea.size, np.int64)
    lchart[loop] = bch
    ccw = np.bincount(lchart, (larea > 0).astype(np.int64), nc)
    has = np.bincount(bch, minlength=nc) > 0
    bad |= has & (ccw != 1)
    # (2) boundary edges that cross or touch, candidates from a grid hash
    bad[_crossing_charts(pa, pb, be, bch, lo, extent2)] = True
    return bad


def _corner_angles(t: np.ndarray) -> np.ndarray:
    """(F, 3) float64 the angle at each corner of triangles t (F, 3, 2)."""
    nxt, prv = t[:, [1, 2, 0]] - t, t[:, [2, 0, 1]] - t  # (np.roll's values, without its copies)
    cr = nxt[..., 0] * prv[..., 1] - nxt[..., 1] * prv[..., 0]
    return np.abs(np.arctan2(cr, (nxt * prv).sum(axis=2)))


def _crossing_charts(pa: np.ndarray, pb: np.ndarray, be: np.ndarray, bch: np.ndarray,
                     lo: np.ndarray, extent2: np.ndarray) -> np.ndarray:
    """(K,) int64 charts with two boundary edges that cross or touch (not at
    a shared vertex; sharing one, lying along each other).  pa, pb (E, 2)
    float64 the edges' ends, be (E, 2) int64 their vertices, bch (E,) int64
    their charts; lo (C, 2) float64 each chart's lower-left corner, extent2
    (C,) its squared diagonal."""
    n_e = be.shape[0]
    length = np.sqrt(((pb - pa) ** 2).sum(axis=1))
    cell = 2.0 * float(np.median(length)) or 1.0
    emin = np.minimum(pa, pb) - lo[bch]
    emax = np.maximum(pa, pb) - lo[bch]
    while True:  # coarser cells while long edges would span too many
        c0 = np.floor(emin / cell).astype(np.int64)
        c1 = np.floor(emax / cell).astype(np.int64)
        span = c1 - c0 + 1
        cells = span[:, 0] * span[:, 1]
        if cells.sum() <= 16 * n_e + 1024:
            break
        cell *= 2.0
    # every (edge, cell) its box covers
    eid = np.repeat(np.arange(n_e), cells)
    k = np.arange(eid.size) - np.repeat(np.cumsum(cells) - cells, cells)
    cx = c0[eid, 0] + k % span[eid, 0]
    cy = c0[eid, 1] + k // span[eid, 0]
    ny = int(c1[:, 1].max()) + 2
    nx = int(c1[:, 0].max()) + 2
    ckey = (bch[eid] * nx + cx) * ny + cy
    order = np.argsort(ckey, kind="stable")
    ks, eo = ckey[order], eid[order]
    start = np.flatnonzero(np.concatenate([[True], ks[1:] != ks[:-1]]))
    size = np.diff(np.append(start, ks.size))
    pos = np.arange(ks.size)
    grp_end = np.repeat(start + size, size)
    partners = grp_end - pos - 1  # later members of its cell
    i = np.repeat(pos, partners)
    j = i + 1 + (np.arange(i.size) - np.repeat(np.cumsum(partners) - partners, partners))
    e1, e2 = eo[i], eo[j]
    e1, e2 = np.minimum(e1, e2), np.maximum(e1, e2)
    pair = np.unique(e1 * np.int64(n_e) + e2)
    e1, e2 = pair // n_e, pair % n_e
    tol = TOUCH * extent2[bch[e1]]
    p1, p2, q1, q2 = pa[e1], pb[e1], pa[e2], pb[e2]

    def orient(a, b, c):
        return ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))

    def sign(x):
        return np.where(x > tol, 1, np.where(x < -tol, -1, 0))

    d1, d2 = sign(orient(q1, q2, p1)), sign(orient(q1, q2, p2))
    d3, d4 = sign(orient(p1, p2, q1)), sign(orient(p1, p2, q2))
    collinear = (d1 == 0) & (d2 == 0)
    # collinear: the two intervals along the first edge overlap
    d = p2 - p1
    tq1 = ((q1 - p1) * d).sum(axis=1)
    tq2 = ((q2 - p1) * d).sum(axis=1)
    dd = (d * d).sum(axis=1)
    slack = np.sqrt(tol * dd)
    along = (np.maximum(tq1, tq2) >= -slack) & (np.minimum(tq1, tq2) <= dd + slack)
    hit = np.where(collinear, along, (d1 * d2 <= 0) & (d3 * d4 <= 0))
    shared = ((be[e1, 0] == be[e2, 0]) | (be[e1, 0] == be[e2, 1])
              | (be[e1, 1] == be[e2, 0]) | (be[e1, 1] == be[e2, 1]))
    both = ((be[e1, 0] == be[e2, 0]) & (be[e1, 1] == be[e2, 1])) | (
        (be[e1, 0] == be[e2, 1]) & (be[e1, 1] == be[e2, 0]))
    # edges meeting at one shared vertex touch there by construction: they
    # overlap only when they lie along each other, away from it
    v = np.where((be[e1, 0] == be[e2, 0]) | (be[e1, 0] == be[e2, 1]), 0, 1)
    s = be[e1][np.arange(e1.size), v]
    ps = np.where((v == 0)[:, None], p1, p2)
    pe = np.where((v == 0)[:, None], p2, p1)
    qe = np.where((be[e2, 0] == s)[:, None], q2, q1)
    folded = collinear & (((pe - ps) * (qe - ps)).sum(axis=1) > 0)
    hit = np.where(shared, folded | both, hit)
    return np.unique(bch[e1[hit]])


def _halves(cen: np.ndarray, chart: np.ndarray, split: np.ndarray) -> np.ndarray:
    """(F,) int64 labels with every chart in `split` (C,) bool cut in two
    across the longest extent of its faces' centroids cen (F, 3): the
    lower half of the faces by that coordinate keep label 2c, the rest 2c+1."""
    nc = split.size
    lo = np.full((nc, cen.shape[1]), np.inf)
    hi = np.full((nc, cen.shape[1]), -np.inf)
    np.minimum.at(lo, chart, cen)
    np.maximum.at(hi, chart, cen)
    axis = np.argmax(hi - lo, axis=1)
    coord = cen[np.arange(chart.size), axis[chart]]
    order = np.lexsort((np.arange(chart.size), coord, chart))
    size = np.bincount(chart, minlength=nc)
    first = np.cumsum(size) - size
    rank = np.empty(chart.size, np.int64)
    rank[order] = np.arange(chart.size) - first[chart[order]]
    upper = split[chart] & (rank >= size[chart] // 2)
    return 2 * chart + upper


def project_charts(mesh: MeshData, subdivisions: int = DIRECTIONS,
                   max_angle: float = MAX_ANGLE, small: int = SMALL_CHART,
                   max_charts: float | None = None, fit: bool = True) -> Charts | None:
    """Charts of `mesh` by projection (see the module docstring): no two of
    a chart's triangles overlap, each chart turned to its smallest box.
    Deterministic: the same mesh gives the same charts.  None when the
    first labelling already gives more than `max_charts` charts: the
    overlap rounds and the box splits only ever cut charts, so the answer
    would have more (a CAD model's thousands of facets are known after
    0.01-0.05 s of the 0.2-0.3 s the whole charting takes).

    Where the charts' area-weighted mean anisotropy passes MEAN_ANISOTROPY,
    the mesh is charted again with its faces leaning at most TIGHT_ANGLE
    from their direction, and the atlas with the lower mean is kept (its
    seconds are both chartings').

    `fit`: the directions fitted to the mesh's normals (fitted_directions);
    False keeps the icosahedron's, for a part of a mesh whose normals span
    a narrow cone (without_overlaps' charts), which twelve fitted
    directions would cut into more charts."""
    t0 = time.perf_counter()
    setup = _face_setup(mesh, subdivisions, fit)  # what both chartings start from
    setup_seconds = time.perf_counter() - t0
    got = _project_charts(mesh, subdivisions, max_angle, small, max_charts, fit, setup)
    if got is None:
        return None
    got[0].seconds += setup_seconds
    if got[1] <= MEAN_ANISOTROPY or max_angle <= TIGHT_ANGLE:
        return got[0]
    tight = _project_charts(mesh, subdivisions, TIGHT_ANGLE, small, max_charts, fit, setup)
    if tight is None:
        return got[0]
    keep = tight[0] if tight[1] < got[1] else got[0]
    keep.seconds = got[0].seconds + tight[0].seconds
    return keep


def _face_setup(mesh: MeshData, subdivisions: int, fit: bool) -> tuple:
    """What a charting at any max_angle starts from: (tri (F, 3, 3) the
    faces' corners, fn (F, 3) unit face normals, area (F,) twice their
    areas, a, b (E,) int64 faces sharing an edge, the labelling normals
    (F, 3) (labelling_normals) and the directions d (D, 3))."""
    pos, faces = mesh.positions, mesh.faces
    tri = pos[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(cross, axis=1)
    fn = cross / np.maximum(area, 1e-300)[:, None]
    # the face graph (a sort) on a thread while the directions are chosen:
    # NumPy lets go of the GIL in both
    with ThreadPoolExecutor(1) as pool:
        graph = pool.submit(face_adjacency, faces, pos.shape[0])
        smooth = mesh.normals[faces].sum(axis=1)
        d = fitted_directions(smooth, area, subdivisions) if fit else directions(subdivisions)
        a, b = graph.result()
    return tri, fn, area, a, b, labelling_normals(smooth, fn, a, b), d


def _project_charts(mesh: MeshData, subdivisions: int, max_angle: float, small: int,
                    max_charts: float | None, fit: bool = True,
                    setup: tuple | None = None) -> tuple[Charts, float] | None:
    """project_charts' one charting at `max_angle`: (charts, their
    area-weighted mean anisotropy), or None (see there); `setup`:
    _face_setup's answer for this mesh, made here when None (its seconds
    then count in the charts')."""
    t0 = time.perf_counter()
    pos, faces = mesh.positions, mesh.faces
    n = faces.shape[0]
    tri, fn, area, a, b, normals, d = (setup if setup is not None
                                       else _face_setup(mesh, subdivisions, fit))
    label = _direction_labels(normals, fn, d, max_angle)
    chart = _initial_labels(n, fn, a, b, d, max_angle, small, label)
    if max_charts is not None and np.unique(chart).size > max_charts:
        return None
    cen = tri.mean(axis=1)
    group, groups = _chart_groups(chart)
    if len(groups) == 1:
        final, uv_final = _rounds(tri, fn, area, faces, pos.shape[0], cen, chart, a, b)
    else:
        # each group of whole charts on a thread of its own: every decision
        # of the rounds is a chart's own (its faces in mesh order), so the
        # charts are those of one pass over all, and NumPy lets the GIL go
        # for most of their time
        def run(sel: np.ndarray):
            local = np.zeros(n, np.int64)
            local[sel] = np.arange(sel.size)
            g = group[sel[0]]
            inside = (group[a] == g) & (group[b] == g)  # (across groups: two charts)
            return _rounds(tri[sel], fn[sel], area[sel], faces[sel], pos.shape[0], cen[sel],
                           chart[sel], local[a[inside]], local[b[inside]])

        with ThreadPoolExecutor(len(groups)) as pool:
            parts = list(pool.map(run, groups))
        final = np.zeros(n, np.int64)
        uv_final = np.zeros((n, 3, 2))
        offset = 0
        for sel, (f, uv) in zip(groups, parts, strict=True):
            final[sel] = offset + f
            uv_final[sel] = uv
            offset += int(f.max()) + 1 if f.size else 0
    # a face projected along an axis it leans from by t keeps its extent
    # along the axis' plane and is squeezed by cos t across: its anisotropy
    # is its area over its projected area (1 where it is laid flat alone)
    t = uv_final
    projected = np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                       - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    ok = (area > 0) & (projected > 0)
    lean = float((area[ok] ** 2 / projected[ok]).sum() / max(area[ok].sum(), 1e-300))
    final = _by_first_face(final)
    uf, first = chart_vertices(faces, final, pos.shape[0])
    uvv = box_rotation(uv_final.reshape(-1, 2)[first], uf, final)
    final, uvf, split = _split_boxes(uvv[uf], faces, final, pos.shape[0], a, b)
    if split:
        final = _by_first_face(final)
        uf, first = chart_vertices(faces, final, pos.shape[0])
        uvv = uvf.reshape(-1, 2)[first]
    vmap = faces.reshape(-1)[first].astype(np.int64)
    charts = Charts(uvs=_normalized(uvv, uf, final, pos[vmap]), faces=uf, chart=final,
                    vmapping=vmap, pieces=1, method="project")
    charts.seconds = time.perf_counter() - t0
    return charts, lean


def _chart_groups(chart: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Whole charts `chart` (F,) int64 in ROUND_GROUPS groups of about equal
    faces, by chart label: ((F,) int64 each face's group, the faces of each
    non-empty group, ascending); one group below PARALLEL_FACES faces (a
    thread would cost more than it saves)."""
    n = chart.size
    if n < PARALLEL_FACES or ROUND_GROUPS < 2:
        return np.zeros(n, np.int64), [np.arange(n)]
    size = np.bincount(chart)
    mid = np.cumsum(size) - 0.5 * size  # each chart's middle face, in label order
    of_chart = np.minimum((mid * ROUND_GROUPS / n).astype(np.int64), ROUND_GROUPS - 1)
    group = of_chart[chart]
    groups = [np.flatnonzero(group == g) for g in range(ROUND_GROUPS)]
    return group, [g for g in groups if g.size]


def _rounds(tri: np.ndarray, fn: np.ndarray, area: np.ndarray, faces: np.ndarray,
            n_vertices: int, cen: np.ndarray, chart: np.ndarray, a: np.ndarray,
            b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The projection's rounds over F faces (a mesh's, or whole charts of
    it): each chart projected along its mean normal and kept where it does
    not overlap itself, the others cut in halves (each half's connected
    parts apart) and projected again.  tri (F, 3, 3), fn (F, 3), area (F,),
    faces (F, 3) int64 mesh vertices, cen (F, 3) centroids, chart (F,)
    int64 labels, a, b (E,) int64 adjacency among these faces.  Returns
    ((F,) int64 compact final labels, (F, 3, 2) float64 corner UVs)."""
    n = faces.shape[0]
    done = np.zeros(n, bool)
    final = np.zeros(n, np.int64)
    uv_final = np.zeros((n, 3, 2))
    n_final = 0
    for _ in range(ROUNDS):
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        ch = compact(chart[act])
        uv, flat = _project(tri[act], fn[act], area[act], ch)
        # a flat face is its own chart (it cannot overlap anything alone)
        if flat.any():
            ch = np.where(flat, ch.max() + 1 + np.arange(act.size), ch)
            ch = compact(ch)
        uf, first = chart_vertices(faces[act], ch, n_vertices)
        uvv = uv.reshape(-1, 2)[first]
        bad = overlapping(uvv, uf, ch)
        ok = ~bad[ch]
        keep = act[ok]
        kept = compact(ch[ok])
        final[keep] = n_final + kept
        n_final += int(kept.max()) + 1 if kept.size else 0
        uv_final[keep] = uv[ok]
        done[keep] = True
        if not bad.any():
            break
        # the failing charts in halves, each half's connected parts apart
        rest = act[~ok]
        rch = compact(ch[~ok])
        half = _halves(cen[rest], rch, np.ones(int(rch.max()) + 1, bool))
        label = np.full(n, -1, np.int64)
        label[rest] = half
        # components among the remaining faces only (done faces are -1 and
        # never joined: an edge needs both ends with one label, and -1 is
        # shared, so the done faces are excluded from the graph explicitly)
        live = (label[a] >= 0) & (label[b] >= 0)
        comp = _components(label, a[live], b[live], n)
        chart = np.where(label >= 0, comp, chart)
    else:  # past ROUNDS (never seen): what is left, one face a chart
        act = np.flatnonzero(~done)
        final[act] = n_final + np.arange(act.size)
        n_final += act.size
        e = tri[act, 1] - tri[act, 0]
        u = e / np.maximum(np.linalg.norm(e, axis=1), 1e-300)[:, None]
        v = np.cross(fn[act], u)
        uv_final[act] = np.stack([np.einsum("fkj,fj->fk", tri[act], u),
                                  np.einsum("fkj,fj->fk", tri[act], v)], axis=2)
    return final, uv_final


def _by_first_face(chart: np.ndarray) -> np.ndarray:
    """(F,) int64 the compact labels `chart` renumbered by their first face:
    the order never depends on how they were made."""
    inverse = compact(chart)
    firstface = np.full(int(inverse.max()) + 1 if inverse.size else 0, inverse.size, np.int64)
    np.minimum.at(firstface, inverse, np.arange(inverse.size))
    rank = np.empty(firstface.size, np.int64)
    rank[np.argsort(firstface, kind="stable")] = np.arange(firstface.size)
    return rank[inverse]


def _boxes(uvf: np.ndarray, chart: np.ndarray, nc: int,
           gutter: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """((C,) UV area, (C,) area of the bounding box grown by `gutter`) of
    each chart: uvf (F, 3, 2) float64 corner UVs, chart (F,) int64 compact
    labels."""
    t = uvf
    a2 = np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    # one sort by chart serves the four reductions (max and min, u and v);
    # a label without faces has a side of 0
    order = np.argsort(chart, kind="stable")
    sorted_chart = chart[order]
    starts = np.flatnonzero(np.concatenate([[True], sorted_chart[1:] != sorted_chart[:-1]]))
    present = sorted_chart[starts]
    side = []
    for k in (0, 1):
        extent = np.zeros(nc)
        extent[present] = (np.maximum.reduceat(t[order, :, k].max(axis=1), starts)
                           - np.minimum.reduceat(t[order, :, k].min(axis=1), starts))
        side.append(extent)
    return 0.5 * np.bincount(chart, a2, nc), (side[0] + gutter) * (side[1] + gutter)


def _cut(uvf: np.ndarray, faces: np.ndarray, label: np.ndarray, n_vertices: int,
         sel: np.ndarray, a: np.ndarray, b: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Every chart `label` (K,) int64 compact, of faces sel (K,) of the mesh,
    cut in half across the longest extent of its corner UVs' centroids
    uvf (K, 3, 2), each half's edge-connected parts apart and turned to
    their smallest box: ((K,) int64 compact part labels, (K, 3, 2) UVs)."""
    half = _halves(uvf.mean(axis=1), label, np.ones(int(label.max()) + 1, bool))
    full = np.full(n, -1, np.int64)
    full[sel] = half
    live = (full[a] >= 0) & (full[b] >= 0)
    part = compact(_components(full, a[live], b[live], n)[sel])
    uf, first = chart_vertices(faces[sel], part, n_vertices)
    return part, box_rotation(uvf.reshape(-1, 2)[first], uf, part)[uf]


def _split_boxes(uvf: np.ndarray, faces: np.ndarray, chart: np.ndarray, n_vertices: int,
                 a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Charts that fill less than SPLIT_FILL of their box (a bent strip, a
    ring) cut in halves, quarters, ... (up to 2^SPLIT_LEVELS parts, each
    cut across the longest extent of its faces' UV centroids, each part
    turned to its own smallest box), at the level whose boxes take the
    least room, each level kept only where it saves a further 1 -
    SPLIT_GAIN of the room; a chart is cut only where its parts' boxes
    take less than SPLIT_GAIN of its own.  A part of a chart is laid as the
    chart was, so it cannot overlap itself.  uvf (F, 3, 2) float64 corner
    UVs, each chart turned to its smallest box; faces (F, 3) int64 mesh
    faces, chart (F,) int64 compact labels, a, b face adjacency.  Returns
    (chart, uvf, whether any chart was cut)."""
    n = chart.size
    nc = int(chart.max()) + 1
    area, box = _boxes(uvf, chart, nc)
    gutter = SPLIT_GUTTER * np.sqrt(area.sum())
    cand = (area < SPLIT_FILL * box) & (np.bincount(chart, minlength=nc) >= 2)
    if not cand.any():
        return chart, uvf, False
    sel = np.flatnonzero(cand[chart])
    parent = chart[sel]
    box = _boxes(uvf[sel], parent, nc, gutter)[1]  # (the candidates' alone)
    best = box.copy()
    best_part = compact(parent)
    best_uv = uvf[sel]
    part, uv = best_part, best_uv
    for _ in range(SPLIT_LEVELS):
        part, uv = _cut(uv, faces, part, n_vertices, sel, a, b, n)
        npart = int(part.max()) + 1
        pparent = np.zeros(npart, np.int64)
        pparent[part] = parent
        room = np.bincount(pparent, _boxes(uv, part, npart, gutter)[1], nc)
        better = room < SPLIT_GAIN * best
        best = np.where(better, room, best)
        take = better[parent]
        best_part = np.where(take, part + nc * (1 + _), best_part)
        best_uv = np.where(take[:, None, None], uv, best_uv)
    if not (best < box).any():
        return chart, uvf, False
    chart = chart.copy()
    chart[sel] = nc + best_part
    uvf = uvf.copy()
    uvf[sel] = best_uv
    return compact(chart), uvf, True


def box_rotation(uv: np.ndarray, faces: np.ndarray, chart: np.ndarray) -> np.ndarray:
    """uv (N, 2) float64 with each chart turned about the origin to the
    angle (to BOX_FINE degrees) of its smallest-area bounding box, wider
    than tall.  Only boundary vertices are looked at (the convex hull's are
    among them).  faces (F, 3) int64 into uv, chart (F,) int64 compact."""
    nc = int(chart.max()) + 1
    vchart = vertex_charts(uv.shape[0], faces, chart)
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    key = e[:, 0] * np.int64(uv.shape[0]) + e[:, 1]
    uk, count = np.unique(key, return_counts=True)
    bnd = uk[count == 1]
    bv = np.unique(np.concatenate([bnd // uv.shape[0], bnd % uv.shape[0]]))
    # charts without a boundary edge (none here) keep their vertices all
    has = np.zeros(nc, bool)
    has[vchart[bv]] = True
    if not has.all():
        bv = np.union1d(bv, np.flatnonzero(~has[vchart]))
    bc = vchart[bv]
    order = np.argsort(bc, kind="stable")
    bv, bc = bv[order], bc[order]
    starts = np.flatnonzero(np.concatenate([[True], bc[1:] != bc[:-1]]))
    p = uv[bv]

    def box_area(theta: np.ndarray) -> np.ndarray:
        """(C,) the box area with chart c turned by -theta[c] (radians)."""
        c, s = np.cos(theta)[bc], np.sin(theta)[bc]
        x = p[:, 0] * c + p[:, 1] * s
        y = p[:, 1] * c - p[:, 0] * s
        w = np.maximum.reduceat(x, starts) - np.minimum.reduceat(x, starts)
        h = np.maximum.reduceat(y, starts) - np.minimum.reduceat(y, starts)
        return w * h

    best = np.zeros(nc)
    best_area = box_area(best)
    for step, span in ((BOX_STEP, 90.0), (BOX_FINE, BOX_STEP)):
        centre = best.copy()
        for off in np.arange(-span / 2, span / 2 + 1e-9, step):
            theta = centre + np.radians(off)
            got = box_area(theta)
            better = got < best_area * (1 - 1e-12)
            best = np.where(better, theta, best)
            best_area = np.where(better, got, best_area)
    # wider than tall (the skyline stacks the tallest first: flat boxes
    # leave fewer steps)
    c, s = np.cos(best)[bc], np.sin(best)[bc]
    x = p[:, 0] * c + p[:, 1] * s
    y = p[:, 1] * c - p[:, 0] * s
    w = np.maximum.reduceat(x, starts) - np.minimum.reduceat(x, starts)
    h = np.maximum.reduceat(y, starts) - np.minimum.reduceat(y, starts)
    best = np.where(h > w, best + np.pi / 2, best)
    c, s = np.cos(best)[vchart], np.sin(best)[vchart]
    return np.stack([uv[:, 0] * c + uv[:, 1] * s, uv[:, 1] * c - uv[:, 0] * s], axis=1)


def without_overlaps(mesh: MeshData, charts: Charts) -> Charts:
    """xatlas' `charts` of `mesh` (charts.chart_mesh) with every chart of
    two or more faces that overlaps itself charted again by projection
    (``project_charts``, whose rounds cut a chart until it does not).
    xatlas' charts may overlap: with its chart merging on,
    demosthenes-low-res.obj gives one of 405 faces whose boundary runs over
    itself (281 texel centres claimed twice at 4096², no triangle flipped),
    and other scans a few more.  ``overlapping`` is the exact test; it
    wants counter-clockwise triangles, and xatlas turns a chart either way,
    so a clockwise chart is tested mirrored.  Charts that pass are kept as
    they are, to the bit, and with none to redo `charts` itself is
    returned."""
    n = charts.n_charts
    if n == 0:
        return charts
    t = charts.uvs[charts.faces]
    signed = ((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
              - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    turn = np.bincount(charts.chart, signed, n)
    vchart = vertex_charts(charts.uvs.shape[0], charts.faces, charts.chart)
    uv = charts.uvs.copy()
    uv[turn[vchart] < 0, 0] *= -1.0
    bad = overlapping(uv, charts.faces, charts.chart)
    bad &= np.bincount(charts.chart, minlength=n) > 1  # one triangle cannot overlap itself
    if not bad.any():
        return charts
    redo = np.flatnonzero(bad[charts.chart])  # faces charted again, in mesh order
    used, inverse = np.unique(mesh.faces[redo], return_inverse=True)
    part = MeshData(positions=mesh.positions[used], faces=inverse.reshape(-1, 3),
                    normals=mesh.normals[used], source=mesh.source)
    projected = project_charts(part, fit=False)
    keep = np.flatnonzero(~bad[charts.chart])
    kept_v, kept_faces = np.unique(charts.faces[keep], return_inverse=True)
    kept_chart = compact(charts.chart[keep])
    n_kept = int(kept_chart.max()) + 1 if kept_chart.size else 0
    faces = np.empty_like(charts.faces)
    chart = np.empty_like(charts.chart)
    faces[keep] = kept_faces.reshape(-1, 3)
    chart[keep] = kept_chart
    faces[redo] = projected.faces + kept_v.size
    chart[redo] = projected.chart + n_kept
    return Charts(uvs=np.concatenate([charts.uvs[kept_v], projected.uvs]), faces=faces,
                  chart=chart,
                  vmapping=np.concatenate([charts.vmapping[kept_v], used[projected.vmapping]]),
                  pieces=charts.pieces, fallbacks=charts.fallbacks, seconds=charts.seconds)
