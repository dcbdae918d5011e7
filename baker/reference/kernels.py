"""Float64 NumPy reference of the whole bake: raster, shade, lighting.

This is the kernels' independent check and the ground truth's building
block.  It never imports OpenCL and shares nothing with the kernels' host
code except the texel conventions in ``baker.texel``.  It computes from
first principles: barycentrics of each texel centre in its UV triangle,
the interpolated modeling position (through the pattern transform,
baker/pattern_coords.py), the pattern's NumPy twin
(baker/patterns/, e.g. Listing 6.2) and Listing 6.1.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..pattern_coords import to_pattern_points, to_pattern_vectors
from ..patterns import pattern_of
from ..patterns._poly import ramp_means
from ..texel import SUBPIXEL, fixed_triangles, texel_coords, triangle_texel_bounds

# UV triangles thinner than this (height / longest edge) are slivers: see
# docs/numerical.md (the kernels' host code applies the same rule)
SLIVER_RATIO = 1e-4


def safe_normalize(v: np.ndarray) -> np.ndarray:
    """(N, 3) -> unit vectors; zero or non-finite length -> zero vector."""
    v = np.asarray(v, dtype=np.float64)
    # scaled by the largest component first (as the kernel does): no overflow
    # or underflow of the squared length for huge or tiny vectors
    with np.errstate(invalid="ignore"):
        big = np.abs(v).max(axis=1)
    ok = (big > 0) & np.isfinite(big)
    out = np.zeros_like(v)
    w = v[ok] / big[ok, None]
    out[ok] = w / np.sqrt(np.einsum("ij,ij->i", w, w))[:, None]
    return out


def light_parts(ec_position: np.ndarray, ec_normal: np.ndarray, params):
    """Listing 6.1's two parts: (N, 3) eye position, (N, 3) unnormalized eye
    normal -> (raw, spec) (N,) each: dot(lightVec, tnorm) before its clamp
    at 0, and the specular term (0 where the diffuse one is not positive).
    LightIntensity = (1 - Specular) * max(raw, 0) + Specular * spec."""
    tnorm = safe_normalize(ec_normal)
    light = np.asarray(params.light_position, dtype=np.float64)
    light_vec = safe_normalize(light - ec_position)
    raw = np.einsum("ij,ij->i", light_vec, tnorm)
    if params.specular == 0:
        return raw, np.zeros_like(raw)
    reflect = -light_vec - 2.0 * np.einsum("ij,ij->i", tnorm, -light_vec)[:, None] * tnorm
    view = safe_normalize(-ec_position)
    spec = np.maximum(np.einsum("ij,ij->i", reflect, view), 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # pow(0, 0) is undefined in GLSL: no highlight where spec == 0 (kernel too)
        spec = np.where((raw > 0) & (spec > 0), np.power(spec, params.shininess), 0.0)
    return raw, spec


def light_intensity(ec_position: np.ndarray, ec_normal: np.ndarray, params) -> np.ndarray:
    """Listing 6.1: (N, 3) eye position, (N, 3) unnormalized eye normal -> (N,)."""
    raw, spec = light_parts(ec_position, ec_normal, params)
    diffuse = np.maximum(raw, 0.0)
    if params.specular == 0:
        return diffuse
    return (1.0 - params.specular) * diffuse + params.specular * spec


def eye_space(positions: np.ndarray, normals: np.ndarray, params):
    """Modeling -> eye: (N, 3) positions and normals (normals by NormalMatrix)."""
    m = params.modelview_matrix
    ec = positions @ m[:3, :3].T + m[:3, 3]
    en = normals @ params.normal_matrix.T
    return ec, en


def vertex_light_reference(positions, normals, params) -> np.ndarray:
    """(V,) float64 LightIntensity at each vertex (the book's vertex shader)."""
    ec, en = eye_space(np.asarray(positions, np.float64), np.asarray(normals, np.float64), params)
    return light_intensity(ec, en, params)


# -------------------------------------------------------------- raster ---
def _candidates(fx: np.ndarray, width: int, height: int, chunk: int = 1 << 22):
    """Yield (tri, i, j, inside) over every texel centre in each triangle's
    bounding box, in chunks; `inside` applies the kernel's exact tie rule."""
    bounds = triangle_texel_bounds(fx)
    bounds[:, 0] = np.maximum(bounds[:, 0], 0)
    bounds[:, 1] = np.minimum(bounds[:, 1], width - 1)
    bounds[:, 2] = np.maximum(bounds[:, 2], 0)
    bounds[:, 3] = np.minimum(bounds[:, 3], height - 1)
    ni = np.maximum(bounds[:, 1] - bounds[:, 0] + 1, 0)
    nj = np.maximum(bounds[:, 3] - bounds[:, 2] + 1, 0)
    count = ni * nj
    x, y = fx[:, 0::2], fx[:, 1::2]
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (y[:, 1] - y[:, 0]) * (x[:, 2] - x[:, 0])
    count[area <= 0] = 0
    tris = np.nonzero(count)[0]
    start = 0
    while start < tris.size:
        csum = np.cumsum(count[tris[start:]])
        stop = start + max(1, int(np.searchsorted(csum, chunk)))
        sel = tris[start:stop]
        start = stop
        c = count[sel]
        t = np.repeat(sel, c)
        local = np.arange(t.size) - np.repeat(np.cumsum(c) - c, c)
        i = bounds[t, 0] + local % ni[t]
        j = bounds[t, 2] + local // ni[t]
        px = i * SUBPIXEL + SUBPIXEL // 2
        py = j * SUBPIXEL + SUBPIXEL // 2
        inside = np.ones(t.size, bool)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            ax, ay, bx, by = x[t, a], y[t, a], x[t, b], y[t, b]
            dx, dy = bx - ax, by - ay
            e = dx * (py - ay) - dy * (px - ax)
            inside &= (e > 0) | ((e == 0) & ((dx > 0) | ((dx == 0) & (dy < 0))))
        yield t[inside], i[inside], j[inside]


def raster_reference(uvs: np.ndarray, faces: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W) int32 triangle id + 1 per texel, 0 = empty, row 0 = top (largest v).

    Exact twin of kernels/raster.cl: same snapping, tie rule and
    highest-index-wins rule for overlaps."""
    fx = fixed_triangles(uvs, faces, width, height)
    ids = np.zeros((height, width), np.int32)
    for t, i, j in _candidates(fx, width, height):
        np.maximum.at(ids, (height - 1 - j, i), (t + 1).astype(np.int32))
    return ids


def raster_coverage_count(uvs: np.ndarray, faces: np.ndarray, width: int, height: int):
    """(H, W) int32 how many UV triangles contain each texel centre (overlap check)."""
    fx = fixed_triangles(uvs, faces, width, height)
    count = np.zeros((height, width), np.int32)
    for _t, i, j in _candidates(fx, width, height):
        np.add.at(count, (height - 1 - j, i), 1)
    return count


# --------------------------------------------------------------- shade ---
def barycentrics(uvs, faces, tri: np.ndarray, x: np.ndarray, y: np.ndarray, width, height):
    """(N, 3) float64 barycentrics of texel-space points (x, y) in UV triangles `tri`
    (unclamped: gutter texels lie outside their triangle)."""
    xy = texel_coords(uvs, width, height)[faces[tri]]  # (N, 3, 2)
    e1 = xy[:, 1] - xy[:, 0]
    e2 = xy[:, 2] - xy[:, 0]
    p = np.stack([x, y], axis=1)
    d = p - xy[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        b1 = (d[:, 0] * e2[:, 1] - d[:, 1] * e2[:, 0]) / det
        b2 = (e1[:, 0] * d[:, 1] - e1[:, 1] * d[:, 0]) / det
    b = np.stack([1.0 - b1 - b2, b1, b2], axis=1)
    # Slivers (height <= SLIVER_RATIO x longest edge, zero area included):
    # the point projected onto the longest edge; all three vertices at one
    # point: the centroid.  (The same documented rule as the kernel's host code.)
    lengths = np.stack([((xy[:, 1] - xy[:, 0]) ** 2).sum(1), ((xy[:, 2] - xy[:, 1]) ** 2).sum(1),
                        ((xy[:, 0] - xy[:, 2]) ** 2).sum(1)], axis=1)
    sliver = ~(np.abs(det) > SLIVER_RATIO * lengths.max(axis=1))
    if sliver.any():
        rows = np.nonzero(sliver)[0]
        which = np.argmax(lengths[rows], axis=1)
        a, c = which, (which + 1) % 3
        xa, xc = xy[rows, a], xy[rows, c]
        length2 = lengths[rows, which]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.einsum("ni,ni->n", p[rows] - xa, xc - xa) / length2
        w = np.zeros((rows.size, 3))
        w[np.arange(rows.size), a] = 1.0 - s
        w[np.arange(rows.size), c] = s
        w[~(length2 > 0)] = 1.0 / 3.0
        b[rows] = w
    return b


def clamp_barycentrics(b: np.ndarray) -> np.ndarray:
    """Nearest-ish point of the triangle: negative weights to 0, renormalized."""
    c = np.maximum(b, 0.0)
    return c / c.sum(axis=1, keepdims=True)


def shade_reference(uvmesh, ext_ids: np.ndarray, params, outputs=("color",)) -> dict:
    """Float64 twin of kernels/shade.cl, every AA mode (params.aa): the
    pattern's weight over the texel's footprint, as albedo, times the light
    at its centre.

    uvmesh: positions (V,3), normals (V,3), uvs (V,2), faces (F,3).
    ext_ids: (H, W) int32, > 0 covered (triangle + 1), < 0 gutter, 0 nothing.
    Returns {"color": (H, W, 4) float64, "light": (H, W), "position": (H, W, 3),
    "normal": (H, W, 3)} (those asked for), zero where ext_ids == 0.
    """
    height, width = ext_ids.shape
    rows, cols = np.nonzero(ext_ids)
    ids = ext_ids[rows, cols]
    tri = np.abs(ids) - 1
    x = cols + 0.5
    y = (height - 1 - rows) + 0.5
    b = barycentrics(uvmesh.uvs, uvmesh.faces, tri, x, y, width, height)
    f = uvmesh.faces[tri]
    pos = np.einsum("nk,nki->ni", b, uvmesh.positions[f])
    bc = clamp_barycentrics(b)
    bc_normal = bc
    pattern = pattern_of(params)
    # (the colour form, a pattern file's pattern_colour, is lit at the centre)
    lit_filter = (params.lighting != "none" and params.aa in ("analytic", "ssaa", "adaptive")
                  and not getattr(pattern, "colour_form", False))
    if lit_filter:
        # the lit filters' light at a covered centre off its triangle (by a
        # rounding of the fixed-point raster): unclamped, as over the rest of
        # the footprint (shade.cl lit_barycentrics)
        off = (ids > 0) & (b < 0).any(axis=1)
        bc = np.where(off[:, None], b, bc)
    c = pattern.pattern_space(to_pattern_points(pos, params), params)
    if params.aa == "none":
        edge_i = edge_j = None
    else:
        qi, qj = texel_footprint(uvmesh.uvs, uvmesh.faces, uvmesh.positions, tri, width, height)
        edge_i = pattern.pattern_space(to_pattern_vectors(qi, params), params)
        edge_j = pattern.pattern_space(to_pattern_vectors(qj, params), params)
    if getattr(pattern, "colour_form", False):  # a pattern file's pattern_colour
        albedo = aa_colour(pattern, params, c, edge_i, edge_j)
    else:
        weight = (pattern.point(c, params) if edge_i is None
                  else aa_coverage(pattern, params, c, edge_i, edge_j))
        albedo = pattern.albedo(weight, params)
    if params.lighting == "vertex":
        vi = vertex_light_reference(uvmesh.positions, uvmesh.normals, params)
        light = np.einsum("nk,nk->n", bc, vi[f])
    elif params.lighting == "texel":
        n = np.einsum("nk,nki->ni", bc, uvmesh.normals[f])
        ec, en = eye_space(pos, n, params)
        light = light_intensity(ec, en, params)
    else:
        light = np.ones(tri.size)
    lit = albedo * light[:, None]
    if lit_filter:
        dbx = barycentrics(uvmesh.uvs, uvmesh.faces, tri, x + 1, y, width, height) - b
        dby = barycentrics(uvmesh.uvs, uvmesh.faces, tri, x, y + 1, width, height) - b

        def light_at(idx, s, t, parts=False):
            bb = b[idx] + s * dbx[idx] + t * dby[idx]
            if params.lighting == "vertex":
                return np.einsum("nk,nk->n", bb, vi[f[idx]])
            nn = np.einsum("nk,nki->ni", bb, uvmesh.normals[f[idx]])
            ecs, ens = eye_space(pos[idx] + s * qi[idx] + t * qj[idx], nn, params)
            return (light_parts if parts else light_intensity)(ecs, ens, params)

        dark = None
        if params.lighting == "texel":
            m3 = params.modelview_matrix[:3, :3]
            en_vertices = uvmesh.normals[f] @ params.normal_matrix.T
            dark = (ids > 0) & dark_footprints(b, dbx, dby, en_vertices, ec, qi @ m3.T,
                                               qj @ m3.T, params)
        terms, filtered = light_terms(pattern, params, c, edge_i, edge_j, weight, light,
                                      light_at, ids < 0, dark)
        if filtered is not weight:  # crossing texels' weights from the moments' clipping
            lit = pattern.albedo(filtered, params) * light[:, None]
        a0 = pattern.albedo(np.zeros(1), params)
        d = pattern.albedo(np.ones(1), params) - a0
        lit = lit + a0 * terms[:, :1] + d * terms[:, 1:]
    out = {}
    color = np.zeros((height, width, 4))
    color[rows, cols, :3] = lit
    color[rows, cols, 3] = (ids > 0).astype(np.float64)
    out["color"] = color
    if "light" in outputs:
        out["light"] = np.zeros((height, width))
        out["light"][rows, cols] = light
    if "position" in outputs:
        out["position"] = np.zeros((height, width, 3))
        out["position"][rows, cols] = pos
    if "normal" in outputs:
        out["normal"] = np.zeros((height, width, 3))
        out["normal"][rows, cols] = safe_normalize(
            np.einsum("nk,nki->ni", bc_normal, uvmesh.normals[f])
        )
    return out


# ------------------------------------------------------------------ AA ---
# The AA plumbing of kernels/shade.cl, over the pattern's twin.  Footprints
# are in the pattern's space: the parallelogram c + s*a + t*b, s, t in
# [-1/2, 1/2].  Arrays: c, a, b (N, k) float64 -> (N,) float64.


def texel_footprint(uvs: np.ndarray, faces: np.ndarray, positions: np.ndarray, tri: np.ndarray,
                    width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact d(modeling position)/d(texel column) and d/d(texel row, +j up) of
    each texel's triangle: two (N, 3) float64 arrays (zero for zero-area UVs)."""
    xy = texel_coords(uvs, width, height)[faces[tri]]  # (N, 3, 2)
    p = np.asarray(positions, np.float64)[faces[tri]]  # (N, 3, 3)
    e = np.stack([xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]], axis=2)  # (N, 2, 2)
    d = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # (N, 3, 2)
    det = e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0]
    ok = det != 0
    einv = np.zeros_like(e)
    einv[ok] = np.linalg.inv(e[ok])
    jac = d @ einv  # (N, 3, 2)
    return jac[:, :, 0], jac[:, :, 1]


def stratum_mean(sample, c: np.ndarray, a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """The mean of sample(points) (N, ...) over the n x n stratum centres of
    the footprints c + s*a + t*b, in shade.cl's order (rows t, then s)."""
    total = 0.0
    for l in range(n):
        t = (l + 0.5) / n - 0.5
        for k in range(n):
            s = (k + 0.5) / n - 0.5
            total = total + sample(c + s * a + t * b)
    return total / (n * n)


def coverage_ssaa(pattern: Any, params: Any, c: np.ndarray, a: np.ndarray, b: np.ndarray,
                  n: int) -> np.ndarray:
    """--aa ssaa:n: mean of the pattern's point weight at the n x n stratum
    centres of the footprint (twin of shade.cl supersample)."""
    return stratum_mean(lambda q: pattern.point(q, params), c, a, b, n)


def coverage_adaptive(pattern: Any, params: Any, c: np.ndarray, a: np.ndarray, b: np.ndarray,
                      n: int) -> np.ndarray:
    """--aa adaptive:n: ssaa:n where the pattern may change, one centre sample elsewhere."""
    out = pattern.point(c, params)
    x = pattern.may_cross(c, a, b, params)
    if x.any():
        out[x] = coverage_ssaa(pattern, params, c[x], a[x], b[x], n)
    return out


def aa_colour(pattern: Any, params: Any, c: np.ndarray, a: np.ndarray | None,
              b: np.ndarray | None) -> np.ndarray:
    """A colour-form pattern's albedo per texel (shade.cl texel_albedo with
    -DPATTERN_COLOUR): its colour at the centre (none), the mean of its
    colours at the n x n stratum centres (ssaa:n), those only where it may
    change (adaptive:n).  -> (N, 3) float64."""
    if params.aa == "none":
        return pattern.colour(c, params)
    n = params.aa_samples

    def mean(c, a, b):
        return stratum_mean(lambda q: pattern.colour(q, params), c, a, b, n)

    if params.aa == "ssaa":
        return mean(c, a, b)
    if params.aa == "adaptive":
        out = pattern.colour(c, params)
        x = pattern.may_cross(c, a, b, params)
        if x.any():
            out[x] = mean(c[x], a[x], b[x])
        return out
    raise ValueError(f"--aa {params.aa}: a colour-form pattern has none, ssaa and adaptive")


def aa_coverage(pattern: Any, params: Any, c: np.ndarray, a: np.ndarray,
                b: np.ndarray) -> np.ndarray:
    """The pattern's weight per texel for params.aa / params.aa_samples:
    footprints c, a, b (N, k) float64 in its space -> (N,) float64 in [0, 1]."""
    if params.aa == "none":
        return pattern.point(c, params)
    if params.aa == "smooth":
        return pattern.smooth(c, a, b, params)
    if params.aa == "analytic":
        return pattern.analytic(c, a, b, params)
    if params.aa == "ssaa":
        return coverage_ssaa(pattern, params, c, a, b, params.aa_samples)
    if params.aa == "adaptive":
        return coverage_adaptive(pattern, params, c, a, b, params.aa_samples)
    raise ValueError(f"unknown aa mode {params.aa!r}")


def dark_footprints(b: np.ndarray, dbx: np.ndarray, dby: np.ndarray, en: np.ndarray,
                    ec: np.ndarray, es: np.ndarray, et: np.ndarray, params: Any) -> np.ndarray:
    """Twin of shade.cl dark_texel: (N,) bool, the footprints on which
    Listing 6.1's dot is provably negative (the light 0 all over): g = n . l,
    n the interpolated eye normal and l = LightPosition - position, both
    affine in the footprint offset (s, t), is a quadratic, below g0 +
    (|g_s| + |g_t|) / 2 + (|g_ss| + |g_tt| + |g_st|) / 4 on the square; dark
    where that is under -1e-4 |n0| |l0|.

    b, dbx, dby: (N, 3) barycentrics at the centre (unclamped) and their
    change per texel column and row; en: (N, 3, 3) the triangles' eye
    vertex normals; ec: (N, 3) the eye position at the centre; es, et: (N, 3)
    its change per texel column and row."""
    n0 = np.einsum("nk,nki->ni", b, en)
    ns = np.einsum("nk,nki->ni", dbx, en)
    nt = np.einsum("nk,nki->ni", dby, en)
    l0 = np.asarray(params.light_position, np.float64) - ec
    dot = lambda u, v: np.einsum("ij,ij->i", u, v)  # noqa: E731
    g0 = dot(n0, l0)
    gs = dot(ns, l0) - dot(n0, es)
    gt = dot(nt, l0) - dot(n0, et)
    k = 0.25 * (np.abs(dot(ns, es)) + np.abs(dot(nt, et)) + np.abs(dot(ns, et) + dot(nt, es)))
    hi = g0 + 0.5 * (np.abs(gs) + np.abs(gt)) + k
    with np.errstate(invalid="ignore", over="ignore"):
        return (hi < 0) & (hi * hi > 1e-8 * dot(n0, n0) * dot(l0, l0))


def light_terms(pattern: Any, params: Any, c: np.ndarray, a: np.ndarray, b: np.ndarray,
                weight: np.ndarray, light: np.ndarray, light_at,
                gutter: np.ndarray, dark: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """Twin of shade.cl's lit filters (lit_weight): (N, 2) light terms (X, Y)
    of lit analytic / ssaa / adaptive bakes, the colour being
    albedo(w) * I + albedo(0) * X + (albedo(1) - albedo(0)) * Y with I the
    centre light, X the footprint's mean light less I and Y the mean of
    weight x light less w * I.

    Vertex light is affine: its gradient (gs, gt) comes from central
    differences (exact), X = 0 and Y is the mean of weight x (gs*s + gt*t):
    analytic's from the pattern's first moment (``moment``; 0 for a pattern
    without one), ssaa's and adaptive's from their samples, 0 where the
    footprint is one colour (analytic, adaptive).

    Texel light is taken to second order on every lit texel from its values
    at the centre and the footprint's four edge midpoints (shade.cl
    light_model): I + gs*s + gt*t + 2*hs*s^2 + 2*ht*t^2, with hs, ht the
    second differences (ls1 + ls0 - 2I, lt1 + lt0 - 2I), which takes those
    five values.  Its mean is I + (hs + ht) / 6 (Simpson's rule), so X =
    (hs + ht) / 6 and, with (Ms, Mt, Mss, Mtt) the brick part's first and
    second moments (``moment``), Y = gs*Ms + gt*Mt + 2*(hs*Mss + ht*Mtt) for
    analytic (w * X where the pattern is constant on the footprint), and
    the samples' mean of w_k * (model - I) for ssaa and adaptive (whose N x N samples'
    mean s^2 is (1 - 1/N^2) / 12: X = (hs + ht) (1 - 1/N^2) / 6 there, the
    same for a texel the pattern is constant on, which takes one sample).

    Returns the terms and the weight: the same array, or for analytic with
    the pattern's ``analytic_moment`` (shade.cl pattern_analytic_moment) a
    copy whose crossing texels take that pass's weight (exact, as the
    filter's: they differ by rounding).

    Texel light's dark footprints (``dark``, dark_footprints: the light 0
    over the whole footprint) keep terms 0 and take no model.

    weight, light: (N,) the filter's weight and the centre light;
    light_at(idx, s, t, parts=False): the light at footprint offset (s, t)
    (texel units) of texels idx, barycentrics unclamped (parts: its
    light_parts, raw dot and specular term); gutter: (N,) bool (terms 0).
    Where the diffuse dot, affine over the footprint from the midpoints,
    changes sign inside it (the terminator), X and Y gain delta and w *
    delta: DiffuseContribution times the ramp's exact mean (ramp_means)
    less Simpson's of the clamped dot (shade.cl terminator_delta)."""
    terms = np.zeros((len(c), 2))
    # a dark footprint (dark_footprints: texel light 0 all over it) keeps
    # terms 0, exactly its box filter's
    skip = gutter if dark is None else gutter | dark
    lit = np.nonzero(~skip)[0]
    if params.aa == "ssaa":
        x = lit
    else:
        x = np.nonzero(pattern.may_cross(c, a, b, params) & ~skip)[0]
    curved = params.lighting == "texel"
    delta = np.zeros(len(c))
    if curved and lit.size:
        ks = params.specular
        parts = [light_at(lit, s, t, parts=True)
                 for s, t in ((-0.5, 0.0), (0.5, 0.0), (0.0, -0.5), (0.0, 0.5))]
        ls0, ls1, lt0, lt1 = ((1.0 - ks) * np.maximum(d, 0.0) + ks * sp for d, sp in parts)
        i0 = light[lit]
        hs_all = (ls1 + ls0) - 2.0 * i0
        ht_all = (lt1 + lt0) - 2.0 * i0
        k = 1.0 if params.aa == "analytic" else 1.0 - 1.0 / params.aa_samples ** 2
        X = (hs_all + ht_all) * (k / 6.0)
        # the terminator: where the diffuse term's dot (affine from the
        # midpoints) changes sign over the footprint, its kink at 0 is no
        # quadratic: its mean there is the ramp's, exact for the affine dot
        raw = [d for d, _ in parts]
        d0 = 0.25 * ((raw[0] + raw[1]) + (raw[2] + raw[3]))
        ds, dt = raw[1] - raw[0], raw[3] - raw[2]
        kink = np.abs(d0) < 0.5 * (np.abs(ds) + np.abs(dt))
        if kink.any():
            kx = lit[kink]
            dc = np.maximum(light_at(kx, 0.0, 0.0, parts=True)[0], 0.0)
            dm = sum(np.maximum(d[kink], 0.0) for d in raw)
            simpson = dc + (dm - 4.0 * dc) / 6.0
            delta[kx] = (1.0 - ks) * (ramp_means(d0[kink], ds[kink], dt[kink]) - simpson)
        X = X + delta[lit]
        terms[lit, 0] = X
        terms[lit, 1] = weight[lit] * X
        where = np.full(len(c), -1)
        where[lit] = np.arange(lit.size)
        at = where[x]
        gs, gt = (ls1 - ls0)[at], (lt1 - lt0)[at]
        hs, ht = hs_all[at], ht_all[at]
    elif x.size:
        gs = light_at(x, 0.5, 0.0) - light_at(x, -0.5, 0.0)
        gt = light_at(x, 0.0, 0.5) - light_at(x, 0.0, -0.5)
        hs = ht = np.zeros(x.size)
    if not x.size or (params.aa == "analytic" and not hasattr(pattern, "moment")
                      and not hasattr(pattern, "analytic_moment")):
        return terms, weight
    cx, ax, bx = c[x], a[x], b[x]
    if params.aa == "analytic":
        if hasattr(pattern, "analytic_moment"):  # the weight from the moments' clipping
            weight = weight.copy()
            weight[x], m = pattern.analytic_moment(cx, ax, bx, params)
        else:
            m = pattern.moment(cx, ax, bx, params)
        terms[x, 1] = ((gs * m[:, 0] + gt * m[:, 1]) + 2.0 * (hs * m[:, 2] + ht * m[:, 3])
                       + weight[x] * delta[x])
        return terms, weight
    n = params.aa_samples
    sum_wl = np.zeros(x.size)
    for l in range(n):
        t = (l + 0.5) / n - 0.5
        for k in range(n):
            s = (k + 0.5) / n - 0.5
            dl = (gs * s + gt * t) + 2.0 * (hs * (s * s) + ht * (t * t))
            sum_wl += pattern.point(cx + s * ax + t * bx, params) * dl
    terms[x, 1] = sum_wl / (n * n) + weight[x] * delta[x]
    return terms, weight
