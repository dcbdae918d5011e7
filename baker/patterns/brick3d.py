"""The 3D brick (SPEC §2, the book's section 6.4 exercise): z decides brick
or mortar in depth too.  Its parameters, kernel specialization, NumPy twin
and ground-truth integral; its OpenCL source is kernels/brick3d.cl.

Pattern space is q = P / BrickSize (P: pattern coordinates, x, y, z): one
brick cell is the unit cube, rows are y in [k, k+1), odd rows (fract(y/2) >
1/2) shifted by +1/2 in x *and* z.  In a row the weight is the product of
three pulse trains (1 on [0, p) mod 1): in y (the bed joint), in x + off and
in z + off.  On the plane z = 0 it is the book's pattern.

A texel's footprint is the parallelogram c + s*a + t*b, s, t in [-1/2, 1/2]
(c, a, b in pattern space, on a plane of any orientation).  Each coordinate
is affine in (s, t), so the filters work in the (s, t) square, whose area
is 1: the box filter is the area of the part of the square where the
pattern is brick.  Arrays: c, a, b (N, 3) float64 -> (N,) float64, unless a
docstring says otherwise.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..errors import BakeInputError
from ..reference.glsl import fract, step
from .brick import (
    BRICK_COLOR,
    BRICK_PCT,
    BRICK_SIZE,
    EDGE_MARGIN_ABS32,
    EDGE_MARGIN_REL32,
    FEATURE,  # noqa: F401
    MORTAR_COLOR,
    SIZE_FLAGS,  # noqa: F401
    _pulse_mean,
    _smooth_pulse,
    albedo,  # noqa: F401  (the same mix and hooks as the brick's: this module's contract)
    albedo_range,  # noqa: F401
    feature_size,  # noqa: F401
)

NAME = "brick3d"
SOURCE = "brick3d.cl"
# SPEC §2: a brick 0.3 long, 0.15 high, 0.15 deep, joints as thick as the bed joint
DEFAULT_SIZE_Z = 0.15
DEFAULT_PCT_Z = 0.85
PARAMS = (BRICK_COLOR, MORTAR_COLOR, BRICK_SIZE, BRICK_PCT)
# the kernel vector holds three numbers of each (kernels/brick3d.cl P_BRICK_*)
VECTOR = (BRICK_COLOR, MORTAR_COLOR, dataclasses.replace(BRICK_SIZE, vector=3),
          dataclasses.replace(BRICK_PCT, vector=3))
# analytic: footprints over more brick rows, or more joint bands of the
# banded coordinate, than this take the bounding-box filter (minified far;
# their mean is near pct.x pct.y pct.z anyway); -DAA_MAX_ROWS / -DAA_MAX_BANDS
AA_MAX_ROWS = 16
AA_MAX_BANDS = 16
# a polygon whose swept coordinate spans more cells than this integrates the
# pulse train by its closed-form second integral, else by its kinks (exact
# and free of cancellation in float32); -DKINK_CELLS
KINK_CELLS = 4
MAX_VERTS = 8  # the (s, t) square clipped by four half-planes


# ----------------------------------------------------- the pattern seam ---
def resolve(params: Any) -> Any:
    """BrickSize and BrickPct with their third (z) component: given, or the
    SPEC's default (0.15, 0.85) when two numbers were given."""
    size, pct = tuple(params.brick_size), tuple(params.brick_pct)
    if len(size) == 2:
        size = size + (DEFAULT_SIZE_Z,)
    if len(pct) == 2:
        pct = pct + (DEFAULT_PCT_Z,)
    if len(size) != 3 or len(pct) != 3:
        raise BakeInputError("brick-size and brick-pct take two or three numbers for brick3d")
    return dataclasses.replace(params, brick_size=size, brick_pct=pct)


def defines(params: Any) -> dict[str, object]:
    """-D options of kernels/brick3d.cl beyond its vector offsets."""
    return {"AA_MAX_ROWS": AA_MAX_ROWS, "AA_MAX_BANDS": AA_MAX_BANDS,
            "KINK_CELLS": KINK_CELLS}


def period(params: Any) -> np.ndarray:
    """(3,) float64 whole periods in pattern x, y, z: BrickSize.x,
    2 BrickSize.y (the row parity) and BrickSize.z."""
    bx, by, bz = (float(v) for v in params.brick_size)
    return np.array([bx, 2 * by, bz])


def pattern_space(x: np.ndarray, params: Any) -> np.ndarray:
    """(N, 3) float64 pattern coordinates or footprint edges -> (N, 3)
    float64 pattern space (over BrickSize)."""
    return np.asarray(x, np.float64) / np.asarray(params.brick_size, np.float64)


def point(q: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick3d.cl pattern_point: SPEC §2 at pattern-space points q (N, 3)."""
    return brick3d_mask(q, params.brick_pct)


def smooth(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick3d.cl pattern_smooth (--aa smooth)."""
    return coverage_smooth3(c, a, b, params.brick_pct)


def analytic(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick3d.cl pattern_analytic (--aa analytic)."""
    return coverage_analytic3(c, a, b, params.brick_pct)


def may_cross(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick3d.cl pattern_may_cross (float32 margins): (N,) bool."""
    return crosses_edge3(c, a, b, params.brick_pct)


def exact(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Ground truth: the exact brick fraction of each footprint (truth.py)."""
    return exact_coverage3(c, a, b, params.brick_pct)


# ------------------------------------------------------------ NumPy twin ---
def _row_offset(y: np.ndarray) -> np.ndarray:
    """1/2 on odd rows (fract(y / 2) > 1/2), else 0: (N,) -> (N,)."""
    return np.where(fract(y * 0.5) > 0.5, 0.5, 0.0)


def brick3d_mask(q: np.ndarray, pct) -> np.ndarray:
    """SPEC §2's useBrick.x * useBrick.y * useBrick.z at pattern-space points
    q (N, 3) float64: (N,) float64 in {0, 1}."""
    q = np.asarray(q, np.float64)
    off = _row_offset(q[:, 1])
    return (step(fract(q[:, 0] + off), pct[0]) * step(fract(q[:, 1]), pct[1])
            * step(fract(q[:, 2] + off), pct[2]))


def coverage_smooth3(c, a, b, pct) -> np.ndarray:
    """--aa smooth (twin of brick3d.cl smooth3): the brick's smoothstep pulse
    per axis over the footprint's bounding-box width, row offset at the
    centre; an axis the footprint has no width along (<= 1e-6 cells, the
    float32 kernel's BOX_MIN_WIDTH) takes the point's step."""
    c = np.asarray(c, np.float64)
    off = _row_offset(c[:, 1])
    w = np.abs(a) + np.abs(b)

    def axis(f, width, p):  # no width along the axis: the point's step
        return np.where(width > 1e-6, _smooth_pulse(f, width, p), step(f, p))

    return (axis(fract(c[:, 0] + off), w[:, 0], pct[0]) * axis(fract(c[:, 1]), w[:, 1], pct[1])
            * axis(fract(c[:, 2] + off), w[:, 2], pct[2]))


def box_coverage3(lo: np.ndarray, hi: np.ndarray, pct) -> np.ndarray:
    """Brick fraction of axis-aligned boxes [lo, hi] (N, 3) in pattern space,
    exact (twin of brick3d.cl box3): per row parity, the y band mean times
    the x and z pulse means with that parity's offset."""
    px, py, pz = (float(v) for v in pct)

    def bands(y):
        n = np.floor(y * 0.5)
        r = y - 2.0 * n
        return n * py + np.minimum(r, py), n * py + np.clip(r - 1.0, 0.0, py)

    h = hi[:, 1] - lo[:, 1]
    e1, o1 = bands(hi[:, 1])
    e0, o0 = bands(lo[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        even, odd = (e1 - e0) / h, (o1 - o0) / h
    ym = 0.5 * (lo[:, 1] + hi[:, 1])
    in_band = step(fract(ym), py)
    odd_row = fract(ym * 0.5) > 0.5
    tall = h > 1e-12
    even = np.where(tall, even, np.where(odd_row, 0.0, in_band))
    odd = np.where(tall, odd, np.where(odd_row, in_band, 0.0))
    out = np.zeros(len(lo))
    for off, band in ((0.0, even), (0.5, odd)):
        out += (band * _pulse_mean(lo[:, 0], hi[:, 0], off, px, 1e-12)
                * _pulse_mean(lo[:, 2], hi[:, 2], off, pz, 1e-12))
    return out


def crosses_edge3(c, a, b, pct, margin_abs: float = EDGE_MARGIN_ABS32,
                  margin_rel: float = EDGE_MARGIN_REL32) -> np.ndarray:
    """(N,) bool: may the footprint contain a brick/mortar face or a row
    boundary (twin of brick3d.cl crosses_edge3)?  False proves it constant:
    its bounding box, widened by a margin beyond any sample's rounding, lies
    in one row and either in one bed-joint band, or in the brick band and in
    mortar in x or z, or in the brick band and in one interval in x and z."""
    c = np.asarray(c, np.float64)
    margin = margin_abs + margin_rel * np.abs(c).sum(axis=1)
    h = 0.5 * (np.abs(a) + np.abs(b)) + margin[:, None]
    y0, y1 = c[:, 1] - h[:, 1], c[:, 1] + h[:, 1]
    row = np.floor(y0)
    off = np.where(row - 2.0 * np.floor(row * 0.5) > 0.5, 0.5, 0.0)
    one_row = y1 < row + 1
    in_mortar_y = one_row & (y0 - row > pct[1])
    in_brick_y = one_row & (y1 - row < pct[1])

    def axis(k, p):
        x0, x1 = c[:, k] - h[:, k] + off, c[:, k] + h[:, k] + off
        col = np.floor(x0)
        one = x1 < col + 1
        return one & (x0 - col > p), one & ((x1 - col < p) | (x0 - col > p))

    mortar_x, const_x = axis(0, pct[0])
    mortar_z, const_z = axis(2, pct[2])
    constant = in_mortar_y | (in_brick_y & (mortar_x | mortar_z | (const_x & const_z)))
    return ~constant


def _square(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n copies of the (s, t) square [-1/2, 1/2]^2, counter-clockwise, as
    padded polygons: s, t (n, MAX_VERTS) float64 and vertex counts (n,) int."""
    s = np.zeros((n, MAX_VERTS))
    t = np.zeros((n, MAX_VERTS))
    s[:, :4] = [-0.5, 0.5, 0.5, -0.5]
    t[:, :4] = [-0.5, -0.5, 0.5, 0.5]
    return s, t, np.full(n, 4)


def _next(i: int, count: np.ndarray) -> np.ndarray:
    """Index of the vertex after vertex i of polygons with `count` vertices."""
    return np.where(i + 1 >= count, 0, i + 1)


def clip_polygons(s, t, count, f0, fs, ft):
    """Twin of brick3d.cl clip_poly (Sutherland-Hodgman): the padded convex
    polygons (s, t (N, MAX_VERTS), count (N,)) cut to f0 + fs*s + ft*t >= 0
    (f0, fs, ft (N,)).  Returns the new (s, t, count), same layout."""
    n = len(count)
    rows = np.arange(n)
    out_s, out_t = np.zeros_like(s), np.zeros_like(t)
    m = np.zeros(n, np.int64)

    def put(mask, ps, pt):
        mask = mask & (m < MAX_VERTS)
        out_s[rows[mask], m[mask]] = ps[mask]
        out_t[rows[mask], m[mask]] = pt[mask]
        m[mask] += 1

    for i in range(MAX_VERTS):
        live = i < count
        j = _next(i, count)
        si, ti, sj, tj = s[:, i], t[:, i], s[rows, j], t[rows, j]
        fi = f0 + fs * si + ft * ti
        fj = f0 + fs * sj + ft * tj
        put(live & (fi >= 0), si, ti)
        cross = live & ((fi >= 0) != (fj >= 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            h = fi / (fi - fj)
            put(cross, si + h * (sj - si), ti + h * (tj - ti))
    return out_s, out_t, m


def _ramp_mean(lo, hi, d, mid, k):
    """Mean of (u - k)_+ over [lo, hi] (d = hi - lo, mid its centre)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        part = (hi - k) ** 2 / (2.0 * d)
    return np.where(hi <= k, 0.0, np.where(lo >= k, mid - k, part))


def _mean_g(up, uq, umin, p):
    """Twin of brick3d.cl mean_g: the mean over [up, uq] of G(u), the
    integral from umin of (pulse - its value just above umin), as the sum
    of its kinks' ramps (falling edges at j + p, rising at j + 1, > umin)."""
    lo, hi = np.minimum(up, uq), np.maximum(up, uq)
    d, mid = hi - lo, 0.5 * (lo + hi)
    total = np.zeros_like(lo)
    for j in range(KINK_CELLS + 2):
        for k, sign in ((j + p, -1.0), (j + 1.0, 1.0)):
            total += np.where(k > umin, sign * _ramp_mean(lo, hi, d, mid, k), 0.0)
    return total


def _f2(x, p):
    """Integral over [0, x] of the pulse integral F (closed form)."""
    n = np.floor(x)
    r = x - n
    tail = np.where(r < p, 0.5 * r * r, p * (r - 0.5 * p))
    return p * n * (n - 1) * 0.5 + n * (p - 0.5 * p * p) + n * p * r + tail


def _mean_f(up, uq, p):
    """Twin of brick3d.cl mean_f: the mean of F over [up, uq] (wide polygons)."""
    d = uq - up
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = (_f2(uq, p) - _f2(up, p)) / d
    mid = 0.5 * (up + uq)
    n = np.floor(mid)
    return np.where(np.abs(d) > 1e-12, mean, n * p + np.minimum(mid - n, p))


def _poly_frame(s, t, count, u0, us, ut):
    """Per padded polygon: its area, the affine u at every vertex less the
    whole cells n0 = floor(min u), and min u, max u less n0."""
    valid = np.arange(MAX_VERTS)[None, :] < count[:, None]
    u = u0[:, None] + us[:, None] * s + ut[:, None] * t
    umin = np.where(valid, u, np.inf).min(axis=1)
    umax = np.where(valid, u, -np.inf).max(axis=1)
    n0 = np.where(count > 0, np.floor(umin), 0.0)  # empty polygons: no infinities
    rows = np.arange(len(count))
    area = np.zeros(len(count))
    for i in range(MAX_VERTS):
        j = _next(i, count)
        cross = s[:, i] * t[rows, j] - s[rows, j] * t[:, i]
        area += np.where(i < count, cross, 0.0)
    return 0.5 * area, u - n0[:, None], umin - n0, umax - n0


def poly_pulse_area(s, t, count, u0, us, ut, p):
    """Twin of brick3d.cl poly_pulse: the area of the part of each padded
    polygon (counter-clockwise) where the pulse train of u = u0 + us s + ut t
    is 1, exactly, by the divergence theorem: with G' = pulse - k,
        area = k * A + sum over edges PQ of (us e_t - ut e_s) / |g|^2 * mean G
    (the field G(u) g / |g|^2 has divergence pulse - k).  (N,) arrays -> (N,)."""
    area, u, umin, umax = _poly_frame(s, t, count, u0, us, ut)
    with np.errstate(invalid="ignore"):  # empty polygons (count 0): discarded below
        k = np.where(umin - np.floor(umin) < p, 1.0, 0.0)
    g2 = us * us + ut * ut
    with np.errstate(invalid="ignore"):
        wide = umax - umin > KINK_CELLS
        flat = ~(umax - umin > 0) | ~(g2 > 0) | (count < 3)
    rows = np.arange(len(count))
    total = np.zeros(len(count))
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(MAX_VERTS):
            j = _next(i, count)
            coef = (us * (t[rows, j] - t[:, i]) - ut * (s[rows, j] - s[:, i])) / g2
            up, uq = u[:, i], u[rows, j]
            mean = np.where(wide, _mean_f(up, uq, p), _mean_g(up, uq, umin, p))
            total += np.where((i < count) & ~flat, coef * mean, 0.0)
    out = np.where(wide, total, k * area + total)
    # u constant on it: the point value, GLSL's step (fract(u) == p is brick)
    with np.errstate(invalid="ignore"):
        k_point = np.where(umin - np.floor(umin) <= p, 1.0, 0.0)
    return np.where(count < 3, 0.0, np.where(flat, k_point * area, out))


def coverage_analytic3(c, a, b, pct) -> np.ndarray:
    """--aa analytic (twin of brick3d.cl analytic3): the brick fraction of
    each footprint, exact.  The (s, t) square is cut at every brick row's
    bed joint (the row offset changes there), then at the joint bands of
    the coordinate (x or z) that spans fewer cells; on each piece the pulse
    train of the other coordinate is integrated exactly (poly_pulse_area).
    Footprints over more than AA_MAX_ROWS rows or AA_MAX_BANDS bands: the
    bounding box's exact mean (box_coverage3)."""
    c = np.asarray(c, np.float64).copy()
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    c -= np.stack([np.floor(c[:, 0]), 2.0 * np.floor(c[:, 1] * 0.5), np.floor(c[:, 2])], 1)
    h = 0.5 * (np.abs(a) + np.abs(b))
    row0 = np.floor(c[:, 1] - h[:, 1])
    band_z = h[:, 2] <= h[:, 0]
    wk = np.where(band_z, 2, 0)  # the banded coordinate; the swept one is the other
    uk = 2 - wk
    hw = np.where(band_z, h[:, 2], h[:, 0])
    many = ((np.floor(c[:, 1] + h[:, 1]) - row0 >= AA_MAX_ROWS)
            | (2.0 * hw + 1.0 >= AA_MAX_BANDS))
    out = box_coverage3(c - h, c + h, pct)
    ok = np.nonzero(~many)[0]
    if ok.size:
        out[ok] = np.clip(_rows_integral(c[ok], a[ok], b[ok], row0[ok], wk[ok], uk[ok],
                                         hw[ok], pct), 0.0, 1.0)
    return out


def _pick(v: np.ndarray, k: np.ndarray) -> np.ndarray:
    """v (N, 3), k (N,) int -> (N,) v[i, k[i]]."""
    return v[np.arange(len(k)), k]


def _rows_integral(c, a, b, row0, wk, uk, hw, pct) -> np.ndarray:
    """coverage_analytic3's sum over rows and bands (all arrays (N, ...))."""
    px, py, pz = (float(v) for v in pct)
    pw = np.where(wk == 2, pz, px)
    pu = np.where(uk == 2, pz, px)
    cw, aw, bw = _pick(c, wk), _pick(a, wk), _pick(b, wk)
    cu, au, bu = _pick(c, uk), _pick(a, uk), _pick(b, uk)
    ytop = c[:, 1] + 0.5 * (np.abs(a[:, 1]) + np.abs(b[:, 1]))
    total = np.zeros(len(c))
    for r in range(AA_MAX_ROWS):
        row = row0 + r
        live = np.nonzero(row <= ytop)[0]
        if not live.size:
            break
        rw = row[live]
        off = np.where(rw - 2.0 * np.floor(rw * 0.5) > 0.5, 0.5, 0.0)
        s, t, n = _square(live.size)
        s, t, n = clip_polygons(s, t, n, c[live, 1] - rw, a[live, 1], b[live, 1])
        s, t, n = clip_polygons(s, t, n, rw + py - c[live, 1], -a[live, 1], -b[live, 1])
        w0 = cw[live] + off
        m0 = np.floor(w0 - hw[live])
        m1 = np.floor(w0 + hw[live])
        for k in range(AA_MAX_BANDS):
            m = m0 + k
            sel = np.nonzero((m <= m1) & (n >= 3))[0]
            if not sel.size:
                continue
            li = live[sel]
            zs, zt, zn = clip_polygons(s[sel], t[sel], n[sel], w0[sel] - m[sel], aw[li], bw[li])
            zs, zt, zn = clip_polygons(zs, zt, zn, m[sel] + pw[li] - w0[sel], -aw[li], -bw[li])
            total[li] += poly_pulse_area(zs, zt, zn, cu[li] + off[sel], au[li], bu[li], pu[li])
    return total


# ---------------------------------------------------------- ground truth ---
# The box filter of the 3D brick indicator, integrated exactly by another
# route: every brick cell's part of the footprint is the convex polygon of
# the (s, t) square and six half-planes (its row's bed band, its x and z
# bands); its vertices are the pairwise crossings of the ten lines that
# satisfy every constraint, its area the shoelace of them sorted by angle.
# Shares no code with the twin above or with kernels/brick3d.cl.
_TRUTH_CHUNK = 8192
_SLACK = 1e-12


def dense_coverage3(c, a, b, pct, n: int = 64) -> np.ndarray:
    """Brick fraction of footprints by n x n stratum-centre point samples
    (the box filter's Riemann sum).  c, a, b (N, 3) -> (N,) float64."""
    g = (np.arange(n) + 0.5) / n - 0.5
    out = np.zeros(len(c))
    for t in g:
        q = c[:, None, :] + g[None, :, None] * a[:, None, :] + t * b[:, None, :]
        x, y, z = q[..., 0], q[..., 1], q[..., 2]
        odd = (y * 0.5 - np.floor(y * 0.5)) > 0.5
        x = np.where(odd, x + 0.5, x)
        z = np.where(odd, z + 0.5, z)
        inside = ((x - np.floor(x) <= pct[0]) & (y - np.floor(y) <= pct[1])
                  & (z - np.floor(z) <= pct[2]))
        out += inside.mean(axis=1)
    return out / n


def _polygon_area(lines: np.ndarray) -> np.ndarray:
    """Area of {(s, t): l0 + l1 s + l2 t >= 0 for every line} for lines
    (K, L, 3) float64 (bounded sets) -> (K,)."""
    L = lines.shape[1]
    i, j = np.triu_indices(L, 1)
    A, B = lines[:, i], lines[:, j]  # (K, P, 3)
    det = A[..., 1] * B[..., 2] - A[..., 2] * B[..., 1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        s = (A[..., 2] * B[..., 0] - A[..., 0] * B[..., 2]) / det
        t = (A[..., 0] * B[..., 1] - A[..., 1] * B[..., 0]) / det
        f = (lines[:, None, :, 0] + lines[:, None, :, 1] * s[..., None]
             + lines[:, None, :, 2] * t[..., None])
    scale = np.abs(lines).sum(axis=2)[:, None, :]
    ok = (det != 0) & np.isfinite(s) & np.isfinite(t) & np.all(f >= -_SLACK * scale, axis=2)
    cnt = ok.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cs = np.where(ok, s, 0).sum(1) / cnt
        ct = np.where(ok, t, 0).sum(1) / cnt
    ang = np.where(ok, np.arctan2(t - ct[:, None], s - cs[:, None]), np.inf)
    order = np.argsort(ang, axis=1)
    ss, tt = np.take_along_axis(s, order, 1), np.take_along_axis(t, order, 1)
    oks = np.take_along_axis(ok, order, 1)
    ss = np.where(oks, ss, ss[:, :1])  # the invalid tail repeats the first vertex
    tt = np.where(oks, tt, tt[:, :1])
    area = 0.5 * (ss * np.roll(tt, -1, 1) - np.roll(ss, -1, 1) * tt).sum(axis=1)
    return np.where(cnt >= 3, np.abs(area), 0.0)


def _cell_lines(c, a, b, row, n, m, pct) -> np.ndarray:
    """(K, 10, 3) half-planes of brick cell (row, x band n, z band m) of
    each footprint, cut with the (s, t) square."""
    off = np.where(row - 2.0 * np.floor(row * 0.5) > 0.5, 0.5, 0.0)
    K = len(row)
    lines = np.zeros((K, 10, 3))
    lines[:, :4] = [[0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1], [0.5, 0, -1]]
    for k, (axis, lo, p, shift) in enumerate(((1, row, pct[1], 0.0), (0, n, pct[0], off),
                                              (2, m, pct[2], off))):
        base = c[:, axis] + shift
        lines[:, 4 + 2 * k] = np.stack([base - lo, a[:, axis], b[:, axis]], 1)
        lines[:, 5 + 2 * k] = np.stack([lo + p - base, -a[:, axis], -b[:, axis]], 1)
    return lines


def _cells(c: np.ndarray, h: np.ndarray):
    """Every (texel, row, x band, z band) brick cell that the bounding boxes
    c +- h (N, 3) may touch: four (K,) arrays (texel index int, row, band
    starts float64).  Band ranges are taken for either row offset (a
    superset: cells the footprint misses have no area)."""
    y0 = np.floor(c[:, 1] - h[:, 1])
    nr = (np.floor(c[:, 1] + h[:, 1]) - y0 + 1).astype(np.int64)
    x0, z0 = np.floor(c[:, 0] - h[:, 0]), np.floor(c[:, 2] - h[:, 2])
    nx = (np.floor(c[:, 0] + 0.5 + h[:, 0]) - x0 + 1).astype(np.int64)
    nz = (np.floor(c[:, 2] + 0.5 + h[:, 2]) - z0 + 1).astype(np.int64)
    per = nr * nx * nz
    idx = np.repeat(np.arange(len(c)), per)
    local = np.arange(idx.size) - np.repeat(np.cumsum(per) - per, per)
    nz_i, nxz = nz[idx], nx[idx] * nz[idx]
    return (idx, y0[idx] + local // nxz, x0[idx] + (local % nxz) // nz_i,
            z0[idx] + local % nz_i)


def exact_coverage3(c, a, b, pct) -> np.ndarray:
    """Exact brick fraction of the footprints c + s a + t b, s, t in
    [-1/2, 1/2] (pattern space): the sum over the brick cells they touch of
    the cells' polygon areas in the (s, t) square (whose area is 1).
    c, a, b: (N, 3) float64 -> (N,) float64."""
    c = np.asarray(c, np.float64)
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    c = c - np.stack([np.floor(c[:, 0]), 2 * np.floor(c[:, 1] / 2), np.floor(c[:, 2])], 1)
    h = 0.5 * (np.abs(a) + np.abs(b))
    idx, rows, xs, zs = _cells(c, h)
    out = np.zeros(len(c))
    for lo in range(0, len(idx), _TRUTH_CHUNK):
        sl = slice(lo, lo + _TRUTH_CHUNK)
        k = idx[sl]
        area = _polygon_area(_cell_lines(c[k], a[k], b[k], rows[sl], xs[sl], zs[sl], pct))
        np.add.at(out, k, area)
    return np.clip(out, 0.0, 1.0)
