"""NumPy twins of the 2D pulse-train filters (kernels/pulse.h, pulse2.h),
for patterns to call with their own fractions and row shift.  Not a pattern
itself (the leading "_" keeps it out of the registry).

Pattern space: one cell is the unit square; rows are y in [k, k+1); in row
k the weight is pulse(x + off_k, pct[0]) * pulse(y, pct[1]), pulse = 1 on
[0, p) mod 1, off_k = shift on odd rows (fract(y/2) > 1/2), else 0.  The
book's brick is pct = BrickPct, shift 1/2.  A texel's footprint is the
parallelogram c + s*a + t*b, s, t in [-1/2, 1/2].  Arrays: c, a, b (N, 2)
float64 -> (N,) float64 unless a docstring says otherwise; pct a pair of
floats, shift a float.
"""

from __future__ import annotations

import numpy as np

from ..reference.glsl import fract, step
from ._poly import MOMENT_MAX_CELLS, clip_polygons, polygon_areas, polygon_moments, square

# footprints taller than this many rows: bounding box (minified far);
# -DAA_MAX_ROWS of kernels/pulse2.h
AA_MAX_ROWS = 16
EDGE_MARGIN_ABS32 = 1e-4  # the float32 kernels' margins (kernels/pulse.h)
EDGE_MARGIN_REL32 = 1e-5


def defines2() -> dict[str, object]:
    """-D options kernels/pulse2.h needs (a 2D pattern's ``defines``)."""
    return {"AA_MAX_ROWS": AA_MAX_ROWS}


# --------------------------------------------------------- 1D (pulse.h) ---
def pulse_integral(x, p):
    """Integral over [0, x] of the pulse train 1 on [0, p) mod 1."""
    n = np.floor(x)
    return n * p + np.minimum(x - n, p)


def pulse_mean(x0, x1, off, p, min_width):
    """Mean over [x0, x1] of the pulse train shifted by off; boxes no wider
    than min_width: the point value at their middle."""
    w = x1 - x0
    wide = w > min_width
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = (pulse_integral(x1 + off, p) - pulse_integral(x0 + off, p)) / w
    point = step(fract(0.5 * (x0 + x1) + off), p)
    return np.where(wide, mean, point)


def band_means(y0, y1, p, min_width: float = 1e-12):
    """Means over [y0, y1] of the bands [k, k + p) of even rows and of odd
    rows (period 2 in y): two (N,) arrays."""

    def bands(y):
        n = np.floor(y * 0.5)
        r = y - 2.0 * n
        return n * p + np.minimum(r, p), n * p + np.clip(r - 1.0, 0.0, p)

    h = y1 - y0
    e1, o1 = bands(y1)
    e0, o0 = bands(y0)
    with np.errstate(divide="ignore", invalid="ignore"):
        even, odd = (e1 - e0) / h, (o1 - o0) / h
    ym = 0.5 * (y0 + y1)
    in_band = step(fract(ym), p)
    odd_row = fract(ym * 0.5) > 0.5
    tall = h > min_width
    even = np.where(tall, even, np.where(odd_row, 0.0, in_band))
    odd = np.where(tall, odd, np.where(odd_row, in_band, 0.0))
    return even, odd


def pulse_integral_mean(u, v, p):
    """Mean of the pulse integral F over [u, v] (twin of pulse.h
    pulse_integral_mean: kink form for ranges up to one cell, else closed form)."""
    lo, hi = np.minimum(u, v), np.maximum(u, v)
    n = np.floor(lo)
    lo, hi = lo - n, hi - n
    d = hi - lo
    mid = 0.5 * (lo + hi)
    mean = pulse_integral(mid, p)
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


def row_shift(row, shift):
    """shift on odd rows (row a whole number), else 0: (N,) -> (N,)."""
    return np.where(row - 2.0 * np.floor(row * 0.5) > 0.5, shift, 0.0)


def point_shift(y, shift):
    """shift where the point's row is odd (fract(y / 2) > 1/2), else 0."""
    return np.where(fract(y * 0.5) > 0.5, shift, 0.0)


def smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def smooth_pulse(f, w, p, min_width=1e-12):
    """Twin of pulse.h smooth_pulse: the pulse at fract f, edges smoothed
    over width w, fading to the mean p for w beyond half a cell."""
    h = 0.5 * np.maximum(w, min_width)
    v = (1.0 - smoothstep(p - 1 - h, p - 1 + h, f) + smoothstep(-h, h, f)
         - smoothstep(p - h, p + h, f) + smoothstep(1 - h, 1 + h, f)
         - smoothstep(1 + p - h, 1 + p + h, f))
    v = np.clip(v, 0.0, 1.0)
    return v + (p - v) * smoothstep(0.5, 1.0, w)


# ------------------------------------------------------- 2D (pulse2.h) ---
def point2(q, pct, shift) -> np.ndarray:
    """--aa none (twin of pulse2_point): the weight at points q (N, 2),
    (N,) float64 in {0, 1}."""
    q = np.asarray(q, np.float64)
    qx = np.where(fract(q[:, 1] * 0.5) > 0.5, q[:, 0] + shift, q[:, 0])
    return step(fract(qx), pct[0]) * step(fract(q[:, 1]), pct[1])


def box2(x0, x1, y0, y1, pct, shift, min_width: float = 1e-12) -> np.ndarray:
    """Twin of pulse2_box: the weight's mean over the axis-aligned boxes
    [x0, x1] x [y0, y1], exact (the row parities integrated apart).
    x0, x1, y0, y1: (N,) float64 -> (N,) float64 in [0, 1]."""
    px, py = float(pct[0]), float(pct[1])
    even, odd = band_means(y0, y1, py, min_width)
    return (pulse_mean(x0, x1, 0.0, px, min_width) * even
            + pulse_mean(x0, x1, shift, px, min_width) * odd)


def _chain_x(e, first, second):
    """Twin of pulse2.h chain_x: (N,) heights, (N, 2) upward edges."""
    # both np.where branches are evaluated: the unused one may divide by ~0
    # (below the first edge t is negative, as large as the division makes it,
    # and the second branch, unused there, may overflow)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        up = first[:, 0] * (e / first[:, 1])
        t = np.where(second[:, 1] > 0, (e - first[:, 1]) / second[:, 1], 0.0)
        later = first[:, 0] + second[:, 0] * np.minimum(t, 1.0)
    return np.where(e < first[:, 1], up, later)


def analytic2(c, a, b, pct, shift) -> np.ndarray:
    """--aa analytic (twin of pulse2_analytic): the footprint's mean weight
    integrated exactly, piece by piece (band x vertex interval);
    axis-aligned footprints in one box; collapsed or very tall ones: bounding box."""
    c = np.asarray(c, np.float64).copy()
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    c[:, 0] -= np.floor(c[:, 0])
    c[:, 1] -= 2.0 * np.floor(c[:, 1] * 0.5)
    ax, ay, bx, by = np.abs(a[:, 0]), np.abs(a[:, 1]), np.abs(b[:, 0]), np.abs(b[:, 1])
    W, H = ax + bx, ay + by
    adet = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    out = box2(c[:, 0] - 0.5 * W, c[:, 0] + 0.5 * W, c[:, 1] - 0.5 * H, c[:, 1] + 0.5 * H,
               pct, shift)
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
        x0 = lo[:, 0] + row_shift(row, shift)
        for s in range(3):
            e0 = np.maximum(row - lo[:, 1], ys[s])
            e1 = np.minimum(row + py - lo[:, 1], ys[s + 1])
            live = live_row & (e1 > e0)
            if not live.any():
                continue
            ua0, ua1 = _chain_x(e0, A, B), _chain_x(e1, A, B)
            ub0, ub1 = _chain_x(e0, B, A), _chain_x(e1, B, A)
            sgn = np.where(ua0 + ua1 >= ub0 + ub1, 1.0, -1.0)
            piece = sgn * (e1 - e0) * (pulse_integral_mean(x0 + ua0, x0 + ua1, px)
                                       - pulse_integral_mean(x0 + ub0, x0 + ub1, px))
            total += np.where(live, piece, 0.0)
    out[ok] = np.clip(total / adet, 0.0, 1.0)
    return out


def moment2(c, a, b, pct, shift) -> np.ndarray:
    """Twin of pulse2_moment: (N, 4) first and second moments about the
    footprint's centre of the part of the (s, t) square where the weight is
    1 (the integrals of s, t, s^2 and t^2 over it; the square's area is 1).  The square is
    cut at each row's band, then at each brick's x interval; each convex
    piece's moments by the shoelace formulas.  Footprints over more than
    MOMENT_MAX_CELLS cells (bounding-box count): 0."""
    return _moment_area2(c, a, b, pct, shift)[0]


def analytic_moment2(c, a, b, pct, shift) -> tuple[np.ndarray, np.ndarray]:
    """Twin of pulse2_analytic_moment: (N,) the weight's mean over each
    footprint, the sum of the moment pass's piece areas (analytic2's value:
    both exact), and its (N, 4) moments (moment2); footprints over more than
    MOMENT_MAX_CELLS cells take analytic2, moments 0."""
    m, area, ok = _moment_area2(c, a, b, pct, shift)
    return pieces_weight(area, ok, analytic2, c, a, b, pct, shift), m


def pieces_weight(area, ok, analytic, c, a, b, pct, shift) -> np.ndarray:
    """The weight a moment pass gives (pulse2/3_analytic_moment): its pieces'
    areas (N,) clipped to [0, 1], and `analytic`'s (analytic2 or analytic3)
    for the footprints it did not take (ok (N,) False: over
    MOMENT_MAX_CELLS cells)."""
    w = np.clip(area, 0.0, 1.0)
    if not ok.all():
        w[~ok] = analytic(np.asarray(c)[~ok], np.asarray(a)[~ok], np.asarray(b)[~ok], pct,
                          shift)
    return w


def _moment_area2(c, a, b, pct, shift) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """pulse2_moment_area: (N, 4) moments, (N,) piece areas summed, (N,) bool
    taken (False: over MOMENT_MAX_CELLS, moments and area 0)."""
    c = np.asarray(c, np.float64).copy()
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    c[:, 0] -= np.floor(c[:, 0])
    c[:, 1] -= 2.0 * np.floor(c[:, 1] * 0.5)
    hx = 0.5 * (np.abs(a[:, 0]) + np.abs(b[:, 0]))
    hy = 0.5 * (np.abs(a[:, 1]) + np.abs(b[:, 1]))
    px, py = float(pct[0]), float(pct[1])
    row0 = np.floor(c[:, 1] - hy)
    rows = np.floor(c[:, 1] + hy) - row0 + 1.0
    ok = rows * (2.0 * hx + 2.0) <= MOMENT_MAX_CELLS
    out = np.zeros((len(c), 4))
    area = np.zeros(len(c))
    r = 0
    while True:
        row = row0 + r
        live = np.nonzero(ok & (row <= c[:, 1] + hy))[0]
        if not live.size:
            break
        r += 1
        rw = row[live]
        s, t, n = square(live.size)
        s, t, n = clip_polygons(s, t, n, c[live, 1] - rw, a[live, 1], b[live, 1])
        s, t, n = clip_polygons(s, t, n, rw + py - c[live, 1], -a[live, 1], -b[live, 1])
        x0 = c[live, 0] + row_shift(rw, shift)
        m0, m1 = np.floor(x0 - hx[live]), np.floor(x0 + hx[live])
        k = 0
        while True:
            m = m0 + k
            sel = np.nonzero((m <= m1) & (n >= 3))[0]
            if not sel.size:
                break
            k += 1
            li = live[sel]
            zs, zt, zn = clip_polygons(s[sel], t[sel], n[sel], x0[sel] - m[sel], a[li, 0],
                                       b[li, 0])
            zs, zt, zn = clip_polygons(zs, zt, zn, m[sel] + px - x0[sel], -a[li, 0], -b[li, 0])
            out[li] += polygon_moments(zs, zt, zn)
            area[li] += polygon_areas(zs, zt, zn)
    return out, area, ok


def smooth2(c, a, b, pct, shift) -> np.ndarray:
    """--aa smooth (twin of pulse2_smooth): smoothstep over the footprint's
    bounding-box width per axis, row shift at the centre."""
    c = np.asarray(c, np.float64)
    qx = np.where(fract(c[:, 1] * 0.5) > 0.5, c[:, 0] + shift, c[:, 0])
    wx = np.abs(a[:, 0]) + np.abs(b[:, 0])
    wy = np.abs(a[:, 1]) + np.abs(b[:, 1])
    return smooth_pulse(fract(qx), wx, pct[0]) * smooth_pulse(fract(c[:, 1]), wy, pct[1])


def may_cross2(c, a, b, pct, shift, margin_abs: float = EDGE_MARGIN_ABS32,
               margin_rel: float = EDGE_MARGIN_REL32) -> np.ndarray:
    """(N,) bool: may the footprint contain an edge or a row boundary (twin
    of pulse2_may_cross)?  False proves the weight constant on it."""
    c = np.asarray(c, np.float64)
    margin = margin_abs + margin_rel * (np.abs(c[:, 0]) + np.abs(c[:, 1]))
    hw = 0.5 * (np.abs(a[:, 0]) + np.abs(b[:, 0])) + margin
    hh = 0.5 * (np.abs(a[:, 1]) + np.abs(b[:, 1])) + margin
    y0, y1 = c[:, 1] - hh, c[:, 1] + hh
    row = np.floor(y0)
    px, py = pct[0], pct[1]
    off = row_shift(row, shift)
    x0, x1 = c[:, 0] - hw + off, c[:, 0] + hw + off
    col = np.floor(x0)
    in_x = (x1 < col + 1) & ((x1 - col < px) | (x0 - col > px))
    interior = (y1 < row + 1) & ((y0 - row > py) | ((y1 - row < py) & in_x))
    return ~interior
