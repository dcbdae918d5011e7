"""NumPy twins of the 3D pulse-train filters (kernels/pulse3.h), for
patterns to call with their own fractions and row shift.  Not a pattern
itself (the leading "_" keeps it out of the registry).

Pattern space: one cell is the unit cube; rows are y in [k, k+1); in row k
the weight is pulse(x + off_k, pct[0]) pulse(y, pct[1]) pulse(z + off_k,
pct[2]), pulse = 1 on [0, p) mod 1, off_k = shift on odd rows, else 0 (the
3D brick: BrickPct.xyz, shift 1/2).  A texel's footprint is the
parallelogram c + s*a + t*b, s, t in [-1/2, 1/2] (c, a, b in pattern space,
on a plane of any orientation).  Each coordinate is affine in (s, t), so
the filters work in the (s, t) square, whose area is 1.  Arrays: c, a, b
(N, 3) float64 -> (N,) float64, unless a docstring says otherwise.
"""

from __future__ import annotations

import numpy as np

from ..reference.glsl import fract, step
from ._poly import MAX_VERTS, MOMENT_MAX_CELLS, clip_polygons, polygon_areas, polygon_moments
from ._poly import next_vertex as _next
from ._poly import square as _square
from ._pulse import (
    EDGE_MARGIN_ABS32,
    EDGE_MARGIN_REL32,
    band_means,
    pieces_weight,
    point_shift,
    pulse_mean,
    row_shift,
    smooth_pulse,
)

# analytic: footprints over more rows, or more bands of the banded
# coordinate, than this take the bounding-box filter (minified far; their
# mean is near pct.x pct.y pct.z anyway); -DAA_MAX_ROWS / -DAA_MAX_BANDS
AA_MAX_ROWS = 16
AA_MAX_BANDS = 16
# a polygon whose swept coordinate spans more cells than this integrates the
# pulse train by its closed-form second integral, else by its kinks (exact
# and free of cancellation in float32); -DKINK_CELLS
KINK_CELLS = 4


def defines3() -> dict[str, object]:
    """-D options kernels/pulse3.h needs (a 3D pattern's ``defines``)."""
    return {"AA_MAX_ROWS": AA_MAX_ROWS, "AA_MAX_BANDS": AA_MAX_BANDS,
            "KINK_CELLS": KINK_CELLS}


def point3(q: np.ndarray, pct, shift) -> np.ndarray:
    """--aa none (twin of pulse3_point): the weight at pattern-space points
    q (N, 3) float64: (N,) float64 in {0, 1}."""
    q = np.asarray(q, np.float64)
    off = point_shift(q[:, 1], shift)
    return (step(fract(q[:, 0] + off), pct[0]) * step(fract(q[:, 1]), pct[1])
            * step(fract(q[:, 2] + off), pct[2]))


def smooth3(c, a, b, pct, shift) -> np.ndarray:
    """--aa smooth (twin of pulse3_smooth): the smoothstep pulse per axis
    over the footprint's bounding-box width, row shift at the centre; an
    axis the footprint has no width along (<= 1e-6 cells, the float32
    kernel's BOX_MIN_WIDTH) takes the point's step."""
    c = np.asarray(c, np.float64)
    off = point_shift(c[:, 1], shift)
    w = np.abs(a) + np.abs(b)

    def axis(f, width, p):  # no width along the axis: the point's step
        return np.where(width > 1e-6, smooth_pulse(f, width, p), step(f, p))

    return (axis(fract(c[:, 0] + off), w[:, 0], pct[0]) * axis(fract(c[:, 1]), w[:, 1], pct[1])
            * axis(fract(c[:, 2] + off), w[:, 2], pct[2]))


def box3(lo: np.ndarray, hi: np.ndarray, pct, shift) -> np.ndarray:
    """The weight's mean over axis-aligned boxes [lo, hi] (N, 3) in pattern
    space, exact (twin of pulse3_box): per row parity, the y band mean times
    the x and z pulse means with that parity's shift."""
    px, pz = float(pct[0]), float(pct[2])
    even, odd = band_means(lo[:, 1], hi[:, 1], float(pct[1]))
    out = np.zeros(len(lo))
    for off, band in ((0.0, even), (shift, odd)):
        out += (band * pulse_mean(lo[:, 0], hi[:, 0], off, px, 1e-12)
                * pulse_mean(lo[:, 2], hi[:, 2], off, pz, 1e-12))
    return out


def may_cross3(c, a, b, pct, shift, margin_abs: float = EDGE_MARGIN_ABS32,
               margin_rel: float = EDGE_MARGIN_REL32) -> np.ndarray:
    """(N,) bool: may the footprint contain a face or a row boundary (twin
    of pulse3_may_cross)?  False proves the weight constant: its bounding
    box, widened by a margin beyond any sample's rounding, lies in one row
    and either in its y gap, or in its y band and in a gap in x or z, or in
    its y band and in one interval in x and z."""
    c = np.asarray(c, np.float64)
    margin = margin_abs + margin_rel * np.abs(c).sum(axis=1)
    h = 0.5 * (np.abs(a) + np.abs(b)) + margin[:, None]
    y0, y1 = c[:, 1] - h[:, 1], c[:, 1] + h[:, 1]
    row = np.floor(y0)
    off = row_shift(row, shift)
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


def _ramp_mean(lo, hi, d, mid, k):
    """Mean of (u - k)_+ over [lo, hi] (d = hi - lo, mid its centre)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        part = (hi - k) ** 2 / (2.0 * d)
    return np.where(hi <= k, 0.0, np.where(lo >= k, mid - k, part))


def _mean_g(up, uq, umin, p):
    """Twin of pulse3.h mean_g: the mean over [up, uq] of G(u), the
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
    """Twin of pulse3.h mean_f: the mean of F over [up, uq] (wide polygons)."""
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
    """Twin of pulse3.h poly_pulse: the area of the part of each padded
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


def analytic3(c, a, b, pct, shift) -> np.ndarray:
    """--aa analytic (twin of pulse3_analytic): the weight's mean over each
    footprint, exact.  The (s, t) square is cut at every row's y band (the
    row shift changes there), then at the bands of the coordinate (x or z)
    that spans fewer cells; on each piece the pulse train of the other
    coordinate is integrated exactly (poly_pulse_area).  Footprints over
    more than AA_MAX_ROWS rows or AA_MAX_BANDS bands: the bounding box's
    exact mean (box3)."""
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
    out = box3(c - h, c + h, pct, shift)
    ok = np.nonzero(~many)[0]
    if ok.size:
        out[ok] = np.clip(_rows_integral(c[ok], a[ok], b[ok], row0[ok], wk[ok], uk[ok],
                                         hw[ok], pct, shift), 0.0, 1.0)
    return out


def _pick(v: np.ndarray, k: np.ndarray) -> np.ndarray:
    """v (N, 3), k (N,) int -> (N,) v[i, k[i]]."""
    return v[np.arange(len(k)), k]


def _rows_integral(c, a, b, row0, wk, uk, hw, pct, shift) -> np.ndarray:
    """analytic3's sum over rows and bands (all arrays (N, ...))."""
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
        off = row_shift(rw, shift)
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


def moment3(c, a, b, pct, shift) -> np.ndarray:
    """Twin of pulse3_moment: (N, 4) first and second moments about the
    footprint's centre of the part of the (s, t) square where the weight is
    1: the integrals of s, t, s^2 and t^2 over it.  The square is cut at each row's y band,
    then at each x and z cell's brick interval; each convex piece's moments
    by the shoelace formulas (polygon_moments).  Footprints over more than
    MOMENT_MAX_CELLS cells (bounding-box count): 0."""
    return _moment_area3(c, a, b, pct, shift)[0]


def analytic_moment3(c, a, b, pct, shift) -> tuple[np.ndarray, np.ndarray]:
    """Twin of pulse3_analytic_moment: (N,) the weight's mean over each
    footprint, the sum of the moment pass's piece areas (analytic3's value:
    both exact), and its (N, 4) moments (moment3); footprints over more than
    MOMENT_MAX_CELLS cells take analytic3, moments 0."""
    m, area, ok = _moment_area3(c, a, b, pct, shift)
    return pieces_weight(area, ok, analytic3, c, a, b, pct, shift), m


def _moment_area3(c, a, b, pct, shift) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """pulse3_moment_area: (N, 4) moments, (N,) piece areas summed, (N,) bool
    taken (False: over MOMENT_MAX_CELLS, moments and area 0)."""
    c = np.asarray(c, np.float64).copy()
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    c -= np.stack([np.floor(c[:, 0]), 2.0 * np.floor(c[:, 1] * 0.5), np.floor(c[:, 2])], 1)
    h = 0.5 * (np.abs(a) + np.abs(b))
    px, py, pz = (float(v) for v in pct)
    row0 = np.floor(c[:, 1] - h[:, 1])
    rows = np.floor(c[:, 1] + h[:, 1]) - row0 + 1.0
    cells = rows * (2.0 * h[:, 0] + 2.0) * (2.0 * h[:, 2] + 2.0)
    out = np.zeros((len(c), 4))
    area = np.zeros(len(c))
    ok = cells <= MOMENT_MAX_CELLS
    r = 0
    while True:
        row = row0 + r
        live = np.nonzero(ok & (row <= c[:, 1] + h[:, 1]))[0]
        if not live.size:
            break
        r += 1
        rw = row[live]
        off = row_shift(rw, shift)
        s, t, n = _square(live.size)
        s, t, n = clip_polygons(s, t, n, c[live, 1] - rw, a[live, 1], b[live, 1])
        s, t, n = clip_polygons(s, t, n, rw + py - c[live, 1], -a[live, 1], -b[live, 1])
        x0 = c[live, 0] + off
        z0 = c[live, 2] + off
        mx0, mx1 = np.floor(x0 - h[live, 0]), np.floor(x0 + h[live, 0])
        mz0, mz1 = np.floor(z0 - h[live, 2]), np.floor(z0 + h[live, 2])
        i = 0
        while True:
            mx = mx0 + i
            selx = np.nonzero((mx <= mx1) & (n >= 3))[0]
            if not selx.size:
                break
            i += 1
            li = live[selx]
            xs, xt, xn = clip_polygons(s[selx], t[selx], n[selx], x0[selx] - mx[selx],
                                       a[li, 0], b[li, 0])
            xs, xt, xn = clip_polygons(xs, xt, xn, mx[selx] + px - x0[selx], -a[li, 0],
                                       -b[li, 0])
            k = 0
            while True:
                mz = mz0[selx] + k
                sel = np.nonzero((mz <= mz1[selx]) & (xn >= 3))[0]
                if not sel.size:
                    break
                k += 1
                lj = li[sel]
                zs, zt, zn = clip_polygons(xs[sel], xt[sel], xn[sel], z0[selx][sel] - mz[sel],
                                           a[lj, 2], b[lj, 2])
                zs, zt, zn = clip_polygons(zs, zt, zn, mz[sel] + pz - z0[selx][sel], -a[lj, 2],
                                           -b[lj, 2])
                out[lj] += polygon_moments(zs, zt, zn)
                area[lj] += polygon_areas(zs, zt, zn)
    return out, area, ok
