"""Ground truth: the continuous brick function box-filtered over each texel's
footprint, in float64.  Never imports OpenCL; shares no AA code with the
kernels or their NumPy twins (baker.reference's coverage_* functions).

Footprint.  Texel (i, j) is the square [i, i+1] x [j, j+1] in texel space;
the triangle that owns the texel (for gutter texels: the triangle whose plane
the gutter extends) maps it affinely onto the surface, so in pattern space
q = MCposition.xy / BrickSize it is the parallelogram c + s*a + t*b,
s, t in [-1/2, 1/2], with c the texel centre's position and a, b the exact
derivatives of q along a texel column and row.

Unlit truth (lighting none): albedo is affine in the brick indicator, so the
box-filtered colour is mortar + (brick - mortar) * coverage, where coverage is
the brick area fraction of the parallelogram, integrated **exactly**
(:func:`exact_coverage`: cut at the vertices' heights and at every brick band
of every row crossed, each piece integrated in closed form).  Collapsed
footprints (zero area) are dense-supersampled (the limit of the box filter).

Lit truth (lighting vertex or texel): the box filter of the *lit* colour,
albedo(p) * LightIntensity(p), where LightIntensity(p) is what the mode
computes at p (vertex: the vertices' Listing 6.1 values interpolated with the
owning triangle's barycentrics; texel: Listing 6.1 at p with the interpolated,
renormalized normal).  Points of the footprint off the triangle continue its
affine maps, light included (the barycentrics are clamped only for gutter
texels, whose centre is off the triangle, as the kernel clamps them).  The pattern
is integrated exactly on each of S x S sub-parallelograms and the (smooth)
light taken at each one's centre (midpoint product quadrature; S =
``light_samples``); texels whose footprint is all brick or all mortar need
only the light's S x S mean.
"""

from __future__ import annotations

import numpy as np

from .reference import (
    barycentrics,
    clamp_barycentrics,
    eye_space,
    light_intensity,
    texel_footprint,
    vertex_light_reference,
)

LIGHT_SAMPLES = 8
_MIDPOINT_BELOW = 1e-7  # mean of F over narrower intervals: F at the midpoint


def _F(x, p):
    """Integral over [0, x] of the pulse train 1 on [0, p) mod 1."""
    n = np.floor(x)
    return n * p + np.minimum(x - n, p)


def _F2(x, p):
    """Integral over [0, x] of _F (closed form, piecewise quadratic)."""
    n = np.floor(x)
    r = x - n
    tail = np.where(r < p, 0.5 * r * r, 0.5 * p * p + p * (r - p))
    return p * n * (n - 1) * 0.5 + n * (p - 0.5 * p * p) + n * p * r + tail


def _mean_F(u, v, p):
    """Mean of _F over [u, v] (either order), in a numerically kind form:
    shifted by whole periods (F(x + n) = F(x) + n p) before differencing."""
    n = np.floor(np.minimum(u, v))
    u0, v0 = u - n, v - n
    d = v0 - u0
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = (_F2(v0, p) - _F2(u0, p)) / d
    mid = _F(0.5 * (u0 + v0), p)
    return n * p + np.where(np.abs(d) > _MIDPOINT_BELOW, mean, mid)


def _cross_section(verts, y):
    """x extent [xl, xr] of convex quads `verts` (N, 4, 2) at heights y (N,)."""
    xl = np.full(y.shape, np.inf)
    xr = np.full(y.shape, -np.inf)
    for k in range(4):
        p, q = verts[:, k], verts[:, (k + 1) % 4]
        dy = q[:, 1] - p[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (y - p[:, 1]) / dy
        ok = (dy != 0) & (t >= -1e-12) & (t <= 1 + 1e-12)
        x = p[:, 0] + np.clip(t, 0.0, 1.0) * (q[:, 0] - p[:, 0])
        xl = np.where(ok, np.minimum(xl, x), xl)
        xr = np.where(ok, np.maximum(xr, x), xr)
    return xl, xr


def _pattern_samples(q, pct):
    """Listing 6.2 at pattern-space points q (..., 2): 1 brick, 0 mortar."""
    x, y = q[..., 0], q[..., 1]
    fy2 = y * 0.5 - np.floor(y * 0.5)
    x = np.where(fy2 > 0.5, x + 0.5, x)
    fx, fy = x - np.floor(x), y - np.floor(y)
    return ((fx <= pct[0]) & (fy <= pct[1])).astype(np.float64)


def dense_coverage(c, a, b, pct, n: int = 64) -> np.ndarray:
    """Brick fraction of footprints by n x n stratum-centre point samples
    (the box filter's Riemann sum).  c, a, b (N, 2) -> (N,) float64."""
    s = (np.arange(n) + 0.5) / n - 0.5
    ss, tt = np.meshgrid(s, s, indexing="ij")
    q = (c[:, None, None, :] + ss[None, :, :, None] * a[:, None, None, :]
         + tt[None, :, :, None] * b[:, None, None, :])
    return _pattern_samples(q, pct).mean(axis=(1, 2))


def exact_coverage(c, a, b, pct) -> np.ndarray:
    """Exact brick area fraction of the parallelograms c + s a + t b,
    s, t in [-1/2, 1/2], in pattern space.  c, a, b: (N, 2) float64 -> (N,).

    Only brick bands y in [k, k + pct.y) contribute; in a band of row k the
    pattern is the x pulse train shifted by 1/2 when k is odd.  Between the
    vertices' heights the cross-section [xl(y), xr(y)] is linear in y, so
    each piece (band x vertex interval) integrates in closed form:
    (y1 - y0) * (mean F over xr's range - mean F over xl's range)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return _exact_coverage(np.asarray(c, np.float64), np.asarray(a, np.float64),
                               np.asarray(b, np.float64), float(pct[0]), float(pct[1]))


def _exact_coverage(c, a, b, px, py):
    pct = (px, py)
    # whole periods (1 in x, 2 in y) change nothing: keep the numbers small
    base = np.stack([np.floor(c[:, 0]), 2.0 * np.floor(c[:, 1] * 0.5)], axis=1)
    c = c - base
    adet = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    size = (np.abs(a) + np.abs(b)).prod(axis=1)
    flat = ~(adet > 1e-9 * size) | ~(adet > 0)
    out = np.zeros(len(c))
    if flat.any():
        out[flat] = dense_coverage(c[flat], a[flat], b[flat], pct, 256)
    ok = ~flat
    if not ok.any():
        return out
    c, a, b, adet = c[ok], a[ok], b[ok], adet[ok]
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], np.float64) * 0.5
    verts = (c[:, None, :] + signs[None, :, 0, None] * a[:, None, :]
             + signs[None, :, 1, None] * b[:, None, :])  # (N, 4, 2), in order
    ys = np.sort(verts[:, :, 1], axis=1)
    y_lo, y_hi = ys[:, 0], ys[:, 3]
    row0 = np.floor(y_lo)
    rows = int((np.floor(y_hi) - row0).max()) + 1
    total = np.zeros(len(c))
    for k in range(rows):
        row = row0 + k
        off = np.where(row - 2.0 * np.floor(row * 0.5) > 0.5, 0.5, 0.0)
        for seg in range(3):
            y0 = np.maximum(row, ys[:, seg])
            y1 = np.minimum(row + py, ys[:, seg + 1])
            live = y1 > y0
            if not live.any():
                continue
            xl0, xr0 = _cross_section(verts, y0)
            xl1, xr1 = _cross_section(verts, y1)
            piece = (y1 - y0) * (_mean_F(xr0 + off, xr1 + off, px)
                                 - _mean_F(xl0 + off, xl1 + off, px))
            total += np.where(live & np.isfinite(piece), piece, 0.0)
    out[ok] = np.clip(total / adet, 0.0, 1.0)
    return out


def texel_footprints(uvmesh, ext_ids: np.ndarray, params) -> dict[str, np.ndarray]:
    """Footprints of the texels to judge (ext_ids != 0), from first principles.

    Returns rows, cols (N,) int, tri (N,) int triangle per texel, bary (N, 3)
    barycentrics of the texel centre and dbx, dby (N, 3) their change per
    texel column / row, pos (N, 3) modeling centres, qi, qj (N, 3) modeling
    footprint edges, off (N,) bool gutter texel (centre off its triangle), and
    c, a, b (N, 2) the pattern-space footprints."""
    height, width = ext_ids.shape
    rows, cols = np.nonzero(ext_ids)
    tri = np.abs(ext_ids[rows, cols]) - 1
    x = cols + 0.5
    y = (height - 1 - rows) + 0.5
    bary = barycentrics(uvmesh.uvs, uvmesh.faces, tri, x, y, width, height)
    dbx = barycentrics(uvmesh.uvs, uvmesh.faces, tri, x + 1, y, width, height) - bary
    dby = barycentrics(uvmesh.uvs, uvmesh.faces, tri, x, y + 1, width, height) - bary
    pos = np.einsum("nk,nki->ni", bary, uvmesh.positions[uvmesh.faces[tri]])
    qi, qj = texel_footprint(uvmesh.uvs, uvmesh.faces, uvmesh.positions, tri, width, height)
    bs = np.asarray(params.brick_size, np.float64)
    return dict(rows=rows, cols=cols, tri=tri, bary=bary, dbx=dbx, dby=dby, pos=pos,
                qi=qi, qj=qj, off=ext_ids[rows, cols] < 0,
                c=pos[:, :2] / bs, a=qi[:, :2] / bs, b=qj[:, :2] / bs)


def _light_at(params, bary, off, corner, pos):
    """The mode's LightIntensity at footprint points with barycentrics bary
    (N, 3) and modeling positions pos (N, 3); corner: (N, 3) vertex
    intensities (vertex lighting) or (N, 3, 3) vertex normals (texel).

    A footprint's points off its triangle continue the triangle's affine maps,
    as the position does (for vertex lighting the light is then exactly linear
    over the footprint); only gutter texels (off), whose centre is off the
    triangle, use clamped barycentrics, as the kernel does (a covered texel's
    centre can lie a rounding off its float64 triangle: the raster decides
    coverage on fixed-point vertices, so that is not a test here)."""
    bc = np.where(off[:, None], clamp_barycentrics(bary), bary)
    if params.lighting == "vertex":
        return np.einsum("nk,nk->n", bc, corner)
    n = np.einsum("nk,nki->ni", bc, corner)
    ec, en = eye_space(pos, n, params)
    return light_intensity(ec, en, params)


def truth_color(uvmesh, ext_ids: np.ndarray, params, light_samples: int = LIGHT_SAMPLES,
                chunk: int = 1 << 16) -> np.ndarray:
    """(H, W, 3) float64 ground-truth display colour of every texel with
    ext_ids != 0 (zero elsewhere): the box filter of the continuous lit
    colour over the texel's footprint (see the module docstring).

    uvmesh: positions (V, 3), normals (V, 3), uvs (V, 2), faces (F, 3);
    ext_ids: (H, W) int32 (> 0 covered, < 0 gutter, 0 skipped)."""
    height, width = ext_ids.shape
    fp = texel_footprints(uvmesh, ext_ids, params)
    brick = np.asarray(params.brick_color, np.float64)
    mortar = np.asarray(params.mortar_color, np.float64)
    pct = params.brick_pct
    n = fp["rows"].size
    out = np.zeros((height, width, 3))
    if params.lighting == "vertex":
        corners = vertex_light_reference(uvmesh.positions, uvmesh.normals, params)
    else:
        corners = uvmesh.normals
    s_off = (np.arange(light_samples) + 0.5) / light_samples - 0.5
    for lo in range(0, n, chunk):
        sl = slice(lo, min(n, lo + chunk))
        c, a, b = fp["c"][sl], fp["a"][sl], fp["b"][sl]
        cov = exact_coverage(c, a, b, pct)
        if params.lighting == "none":
            col = mortar + (brick - mortar) * cov[:, None]
        else:
            m = len(cov)
            corner = corners[uvmesh.faces[fp["tri"][sl]]]
            mixed = (cov > 1e-12) & (cov < 1 - 1e-12)
            light = np.zeros(m)
            lit_albedo = np.zeros((m, 3))
            for t in s_off:
                for s in s_off:
                    bary = fp["bary"][sl] + s * fp["dbx"][sl] + t * fp["dby"][sl]
                    pos = fp["pos"][sl] + s * fp["qi"][sl] + t * fp["qj"][sl]
                    li = _light_at(params, bary, fp["off"][sl], corner, pos)
                    light += li
                    if mixed.any():
                        sub = exact_coverage(c[mixed] + s * a[mixed] + t * b[mixed],
                                             a[mixed] / light_samples,
                                             b[mixed] / light_samples, pct)
                        lit_albedo[mixed] += li[mixed, None] * (
                            mortar + (brick - mortar) * sub[:, None])
            k = light_samples * light_samples
            col = (mortar + (brick - mortar) * cov[:, None]) * (light / k)[:, None]
            col[mixed] = lit_albedo[mixed] / k
        out[fp["rows"][sl], fp["cols"][sl]] = col
    return out
