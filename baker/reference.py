"""Float64 NumPy reference of the whole bake: raster, shade, lighting.

This is the kernels' independent check and the ground truth's building
block.  It never imports OpenCL and shares nothing with the kernels' host
code except the texel conventions in ``baker.texel``.  It computes from
first principles: barycentrics of each texel centre in its UV triangle,
the interpolated modeling position, Listing 6.2 and Listing 6.1.
"""

from __future__ import annotations

import numpy as np

from .texel import SUBPIXEL, fixed_triangles, texel_coords, triangle_texel_bounds

FRACT_MAX64 = np.nextafter(1.0, 0.0)
# UV triangles thinner than this (height / longest edge) are slivers: see
# docs/numerical.md (the kernels' host code applies the same rule)
SLIVER_RATIO = 1e-4


# ---------------------------------------------------------------- GLSL ---
def fract(x: np.ndarray) -> np.ndarray:
    """OpenCL fract(): x - floor(x) clamped below 1 (NumPy's alone can round to 1.0)."""
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        # fmin, like OpenCL's fmin: a NaN (from an infinite x) gives FRACT_MAX
        return np.fmin(x - np.floor(x), FRACT_MAX64)


def step(edge, x):
    """GLSL step(edge, x) = x < edge ? 0 : 1."""
    return np.where(np.asarray(x) < np.asarray(edge), 0.0, 1.0)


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


def brick_mask(mc_xy: np.ndarray, brick_size, brick_pct) -> np.ndarray:
    """Listing 6.2's useBrick.x * useBrick.y: (N, 2) float64 -> (N,) float64 in {0, 1}."""
    mc_xy = np.asarray(mc_xy, dtype=np.float64)
    px = mc_xy[:, 0] / brick_size[0]
    py = mc_xy[:, 1] / brick_size[1]
    px = np.where(fract(py * 0.5) > 0.5, px + 0.5, px)
    return step(fract(px), brick_pct[0]) * step(fract(py), brick_pct[1])


def light_intensity(ec_position: np.ndarray, ec_normal: np.ndarray, params) -> np.ndarray:
    """Listing 6.1: (N, 3) eye position, (N, 3) unnormalized eye normal -> (N,)."""
    tnorm = safe_normalize(ec_normal)
    light = np.asarray(params.light_position, dtype=np.float64)
    light_vec = safe_normalize(light - ec_position)
    diffuse = np.maximum(np.einsum("ij,ij->i", light_vec, tnorm), 0.0)
    if params.specular == 0:
        return diffuse
    reflect = -light_vec - 2.0 * np.einsum("ij,ij->i", tnorm, -light_vec)[:, None] * tnorm
    view = safe_normalize(-ec_position)
    spec = np.maximum(np.einsum("ij,ij->i", reflect, view), 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # pow(0, 0) is undefined in GLSL: no highlight where spec == 0 (kernel too)
        spec = np.where((diffuse > 0) & (spec > 0), np.power(spec, params.shininess), 0.0)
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
    """Float64 twin of kernels/brick.cl, every AA mode (params.aa): the
    brick fraction over the texel's footprint times the light at its centre.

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
    if params.aa == "none":
        mask = brick_mask(pos[:, :2], params.brick_size, params.brick_pct)
    else:
        qi, qj = texel_footprint(uvmesh.uvs, uvmesh.faces, uvmesh.positions, tri, width, height)
        bs = np.asarray(params.brick_size, np.float64)
        mask = aa_coverage(params, pos[:, :2] / bs, qi[:, :2] / bs, qj[:, :2] / bs)
    brick = np.asarray(params.brick_color, np.float64)
    mortar = np.asarray(params.mortar_color, np.float64)
    albedo = mortar + (brick - mortar) * mask[:, None]
    if params.lighting == "vertex":
        vi = vertex_light_reference(uvmesh.positions, uvmesh.normals, params)
        light = np.einsum("nk,nk->n", bc, vi[f])
    elif params.lighting == "texel":
        n = np.einsum("nk,nki->ni", bc, uvmesh.normals[f])
        ec, en = eye_space(pos, n, params)
        light = light_intensity(ec, en, params)
    else:
        light = np.ones(tri.size)
    out = {}
    color = np.zeros((height, width, 4))
    color[rows, cols, :3] = albedo * light[:, None]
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
            np.einsum("nk,nki->ni", bc, uvmesh.normals[f])
        )
    return out


# ------------------------------------------------------------------ AA ---
# Twins of the antialiasing helpers in kernels/baker.h, in float64.  They
# work in pattern space q = MCposition / BrickSize (one brick cell = the
# unit square); a texel's footprint is the parallelogram c + s*a + t*b,
# s, t in [-1/2, 1/2].  Arrays: c, a, b (N, 2) float64 -> (N,) float64.

EDGE_MARGIN_ABS32 = 1e-4  # the float32 kernel's margins (see baker.h)
EDGE_MARGIN_REL32 = 1e-5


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


def pattern_mask(q: np.ndarray, pct) -> np.ndarray:
    """Listing 6.2 at pattern-space points q (N, 2): (N,) float64 in {0, 1}."""
    q = np.asarray(q, np.float64)
    qx = np.where(fract(q[:, 1] * 0.5) > 0.5, q[:, 0] + 0.5, q[:, 0])
    return step(fract(qx), pct[0]) * step(fract(q[:, 1]), pct[1])


def _pulse_integral(x, p):
    n = np.floor(x)
    return n * p + np.minimum(x - n, p)


def _pulse_mean(x0, x1, off, p, min_width):
    w = x1 - x0
    wide = w > min_width
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = (_pulse_integral(x1 + off, p) - _pulse_integral(x0 + off, p)) / w
    point = step(fract(0.5 * (x0 + x1) + off), p)
    return np.where(wide, mean, point)


def box_coverage(x0, x1, y0, y1, pct, min_width: float = 1e-12) -> np.ndarray:
    """Brick fraction of axis-aligned boxes [x0, x1] x [y0, y1] (pattern space),
    exact: the two row parities are integrated apart (period 2 in y).
    x0, x1, y0, y1: (N,) float64 -> (N,) float64 in [0, 1]."""
    px, py = float(pct[0]), float(pct[1])

    def bands(y):
        n = np.floor(y * 0.5)
        r = y - 2.0 * n
        return n * py + np.minimum(r, py), n * py + np.clip(r - 1.0, 0.0, py)

    h = y1 - y0
    e1, o1 = bands(y1)
    e0, o0 = bands(y0)
    with np.errstate(divide="ignore", invalid="ignore"):
        even, odd = (e1 - e0) / h, (o1 - o0) / h
    ym = 0.5 * (y0 + y1)
    in_band = step(fract(ym), py)
    odd_row = fract(ym * 0.5) > 0.5
    tall = h > min_width
    even = np.where(tall, even, np.where(odd_row, 0.0, in_band))
    odd = np.where(tall, odd, np.where(odd_row, in_band, 0.0))
    return (_pulse_mean(x0, x1, 0.0, px, min_width) * even
            + _pulse_mean(x0, x1, 0.5, px, min_width) * odd)


def _pulse_integral_mean(u, v, p):
    """Mean of the pulse integral F over [u, v] (twin of baker.h
    pulse_integral_mean: kink form for ranges up to one cell, else closed form)."""
    lo, hi = np.minimum(u, v), np.maximum(u, v)
    n = np.floor(lo)
    lo, hi = lo - n, hi - n
    d = hi - lo
    mid = 0.5 * (lo + hi)
    mean = _pulse_integral(mid, p)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, ds in ((p, -1.0), (1.0, 1.0), (1.0 + p, -1.0)):
            inside = (k >= lo) & (k <= hi) & (d > 1e-12)
            term = (hi - k) ** 2 / (2.0 * d) - np.maximum(mid - k, 0.0)
            mean = mean + np.where(inside, ds * term, 0.0)
        nh = np.floor(hi)
        rh = hi - nh

        def tail(r):
            return np.where(r < p, 0.5 * r * r, p * (r - 0.5 * p))

        f2h = p * nh * (nh - 1) * 0.5 + nh * (p - 0.5 * p * p) + nh * p * rh + tail(rh)
        wide = (f2h - tail(lo)) / d
    return n * p + np.where(d > 1.0, wide, mean)


def _chain_x(e, first, second):
    """Twin of baker.h chain_x: (N,) heights, (N, 2) upward edges."""
    # both np.where branches are evaluated: the unused one may divide by ~0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        up = first[:, 0] * (e / first[:, 1])
        t = np.where(second[:, 1] > 0, (e - first[:, 1]) / second[:, 1], 0.0)
    return np.where(e < first[:, 1], up, first[:, 0] + second[:, 0] * np.minimum(t, 1.0))


AA_MAX_ROWS = 16


def coverage_analytic(c, a, b, pct) -> np.ndarray:
    """--aa analytic (twin of baker.h analytic_coverage): the footprint's brick
    fraction integrated exactly, piece by piece (brick band x vertex interval);
    axis-aligned footprints in one box; collapsed or very tall ones: bounding box."""
    c = np.asarray(c, np.float64).copy()
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    c[:, 0] -= np.floor(c[:, 0])
    c[:, 1] -= 2.0 * np.floor(c[:, 1] * 0.5)
    ax, ay, bx, by = np.abs(a[:, 0]), np.abs(a[:, 1]), np.abs(b[:, 0]), np.abs(b[:, 1])
    W, H = ax + bx, ay + by
    adet = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    out = box_coverage(c[:, 0] - 0.5 * W, c[:, 0] + 0.5 * W, c[:, 1] - 0.5 * H,
                       c[:, 1] + 0.5 * H, pct)
    eps = 1e-6
    aligned = ((ay <= eps * H) & (bx <= eps * W)) | ((ax <= eps * W) & (by <= eps * H))
    tall = np.floor(c[:, 1] + 0.5 * H) - np.floor(c[:, 1] - 0.5 * H) >= AA_MAX_ROWS
    ok = ~aligned & (adet > 1e-4 * W * H) & ~tall
    if not ok.any():
        return out
    c, a, b, H, adet = c[ok], a[ok], b[ok], H[ok], adet[ok]
    px, py = float(pct[0]), float(pct[1])
    A = np.where(a[:, 1:] < 0, -a, a)
    B = np.where(b[:, 1:] < 0, -b, b)
    lo = c - 0.5 * (A + B)
    ys = [np.zeros(len(c)), np.minimum(A[:, 1], B[:, 1]), np.maximum(A[:, 1], B[:, 1]), H]
    total = np.zeros(len(c))
    row0 = np.floor(lo[:, 1])
    for r in range(AA_MAX_ROWS):
        row = row0 + r
        live_row = row <= lo[:, 1] + H
        if not live_row.any():
            break
        off = np.where(row - 2.0 * np.floor(row * 0.5) > 0.5, 0.5, 0.0)
        x0 = lo[:, 0] + off
        for s in range(3):
            e0 = np.maximum(row - lo[:, 1], ys[s])
            e1 = np.minimum(row + py - lo[:, 1], ys[s + 1])
            live = live_row & (e1 > e0)
            if not live.any():
                continue
            ua0, ua1 = _chain_x(e0, A, B), _chain_x(e1, A, B)
            ub0, ub1 = _chain_x(e0, B, A), _chain_x(e1, B, A)
            sgn = np.where(ua0 + ua1 >= ub0 + ub1, 1.0, -1.0)
            piece = sgn * (e1 - e0) * (_pulse_integral_mean(x0 + ua0, x0 + ua1, px)
                                       - _pulse_integral_mean(x0 + ub0, x0 + ub1, px))
            total += np.where(live, piece, 0.0)
    out[ok] = np.clip(total / adet, 0.0, 1.0)
    return out


def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _smooth_pulse(f, w, p, min_width=1e-12):
    h = 0.5 * np.maximum(w, min_width)
    v = (1.0 - _smoothstep(p - 1 - h, p - 1 + h, f) + _smoothstep(-h, h, f)
         - _smoothstep(p - h, p + h, f) + _smoothstep(1 - h, 1 + h, f)
         - _smoothstep(1 + p - h, 1 + p + h, f))
    v = np.clip(v, 0.0, 1.0)
    return v + (p - v) * _smoothstep(0.5, 1.0, w)


def coverage_smooth(c, a, b, pct) -> np.ndarray:
    """--aa smooth (twin of baker.h smooth_coverage): smoothstep over the
    footprint's bounding-box width per axis, row offset at the centre."""
    c = np.asarray(c, np.float64)
    qx = np.where(fract(c[:, 1] * 0.5) > 0.5, c[:, 0] + 0.5, c[:, 0])
    wx = np.abs(a[:, 0]) + np.abs(b[:, 0])
    wy = np.abs(a[:, 1]) + np.abs(b[:, 1])
    return _smooth_pulse(fract(qx), wx, pct[0]) * _smooth_pulse(fract(c[:, 1]), wy, pct[1])


def coverage_ssaa(c, a, b, pct, n: int) -> np.ndarray:
    """--aa ssaa:n: mean of Listing 6.2 at the n x n stratum centres of the
    footprint.  c, a, b: (N, 2) float64 -> (N,) float64."""
    total = np.zeros(len(c))
    for l in range(n):
        t = (l + 0.5) / n - 0.5
        for k in range(n):
            s = (k + 0.5) / n - 0.5
            total += pattern_mask(c + s * a + t * b, pct)
    return total / (n * n)


def crosses_edge(c, a, b, pct, margin_abs: float = EDGE_MARGIN_ABS32,
                 margin_rel: float = EDGE_MARGIN_REL32) -> np.ndarray:
    """(N,) bool: may the footprint contain a brick/mortar edge or a row
    boundary (twin of baker.h crosses_edge)?  False proves it constant."""
    c = np.asarray(c, np.float64)
    margin = margin_abs + margin_rel * (np.abs(c[:, 0]) + np.abs(c[:, 1]))
    hw = 0.5 * (np.abs(a[:, 0]) + np.abs(b[:, 0])) + margin
    hh = 0.5 * (np.abs(a[:, 1]) + np.abs(b[:, 1])) + margin
    y0, y1 = c[:, 1] - hh, c[:, 1] + hh
    row = np.floor(y0)
    px, py = pct
    off = np.where(row - 2.0 * np.floor(row * 0.5) > 0.5, 0.5, 0.0)
    x0, x1 = c[:, 0] - hw + off, c[:, 0] + hw + off
    col = np.floor(x0)
    in_x = (x1 < col + 1) & ((x1 - col < px) | (x0 - col > px))
    interior = (y1 < row + 1) & ((y0 - row > py) | ((y1 - row < py) & in_x))
    return ~interior


def coverage_adaptive(c, a, b, pct, n: int) -> np.ndarray:
    """--aa adaptive:n: ssaa:n where crosses_edge, one centre sample elsewhere."""
    out = pattern_mask(c, pct)
    x = crosses_edge(c, a, b, pct)
    if x.any():
        out[x] = coverage_ssaa(c[x], a[x], b[x], pct, n)
    return out


def aa_coverage(params, c, a, b) -> np.ndarray:
    """Brick fraction per texel for params.aa / params.aa_samples: footprints
    c, a, b (N, 2) float64 in pattern space -> (N,) float64 in [0, 1]."""
    pct = params.brick_pct
    if params.aa == "none":
        return pattern_mask(c, pct)
    if params.aa == "smooth":
        return coverage_smooth(c, a, b, pct)
    if params.aa == "analytic":
        return coverage_analytic(c, a, b, pct)
    if params.aa == "ssaa":
        return coverage_ssaa(c, a, b, pct, params.aa_samples)
    if params.aa == "adaptive":
        return coverage_adaptive(c, a, b, pct, params.aa_samples)
    raise ValueError(f"unknown aa mode {params.aa!r}")
