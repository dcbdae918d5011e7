"""Convex polygons in a footprint's (s, t) square, vectorized: the NumPy
twins of kernels/poly.h (clip_poly, poly_moment: first and second moments), for the pulse-train
filters (_pulse.py, _pulse3.py).  Not a pattern itself (the leading "_"
keeps it out of the registry).

A polygon is padded: s, t (N, MAX_VERTS) float64 and its vertex count
(N,) int, counter-clockwise.
"""

from __future__ import annotations

import numpy as np

MAX_VERTS = 10  # the (s, t) square clipped by six half-planes (moment3: y band, x and z intervals)
# the first moment of a footprint over more pattern cells than this is
# taken as 0 (minified far: the brick is spread evenly over it);
# MOMENT_MAX_CELLS of kernels/poly.h
MOMENT_MAX_CELLS = 64


def square(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n copies of the (s, t) square [-1/2, 1/2]^2, counter-clockwise, as
    padded polygons: s, t (n, MAX_VERTS) float64 and vertex counts (n,) int."""
    s = np.zeros((n, MAX_VERTS))
    t = np.zeros((n, MAX_VERTS))
    s[:, :4] = [-0.5, 0.5, 0.5, -0.5]
    t[:, :4] = [-0.5, -0.5, 0.5, 0.5]
    return s, t, np.full(n, 4)


def next_vertex(i: int, count: np.ndarray) -> np.ndarray:
    """Index of the vertex after vertex i of polygons with `count` vertices."""
    return np.where(i + 1 >= count, 0, i + 1)


def clip_polygons(s, t, count, f0, fs, ft):
    """Twin of poly.h clip_poly (Sutherland-Hodgman): the padded convex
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
        j = next_vertex(i, count)
        si, ti, sj, tj = s[:, i], t[:, i], s[rows, j], t[rows, j]
        fi = f0 + fs * si + ft * ti
        fj = f0 + fs * sj + ft * tj
        put(live & (fi >= 0), si, ti)
        cross = live & ((fi >= 0) != (fj >= 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            h = fi / (fi - fj)
            put(cross, si + h * (sj - si), ti + h * (tj - ti))
    return out_s, out_t, m


def ramp_means(d0, ds, dt) -> np.ndarray:
    """Twin of poly.h poly_ramp_mean: (N,) the mean of max(d0 + ds*s + dt*t, 0)
    over the (s, t) square: the square cut to the half-plane d >= 0, and
    d integrated over that polygon (its area and first moments, shoelace)."""
    d0, ds, dt = (np.asarray(v, np.float64) for v in (d0, ds, dt))
    s, t, n = square(len(d0))
    s, t, n = clip_polygons(s, t, n, d0, ds, dt)
    m = polygon_moments(s, t, n)
    return np.maximum(d0 * polygon_areas(s, t, n) + ds * m[:, 0] + dt * m[:, 1], 0.0)


def polygon_areas(s, t, count) -> np.ndarray:
    """(N,) areas of the padded counter-clockwise polygons (shoelace; 0 for
    fewer than 3 vertices): poly.h poly_moment_area's *area term."""
    rows = np.arange(len(count))
    area = np.zeros(len(count))
    for i in range(MAX_VERTS):
        live = (i < count) & (count >= 3)
        j = next_vertex(i, count)
        area += np.where(live, s[:, i] * t[rows, j] - s[rows, j] * t[:, i], 0.0)
    return 0.5 * area


def polygon_moments(s, t, count) -> np.ndarray:
    """Twin of poly.h poly_moment: (N, 4) first and second moments (the
    integrals of s, t, s^2 and t^2) of the padded counter-clockwise
    polygons, by the shoelace formulas; 0 for fewer than 3 vertices."""
    rows = np.arange(len(count))
    m = np.zeros((len(count), 4))
    for i in range(MAX_VERTS):
        live = (i < count) & (count >= 3)
        j = next_vertex(i, count)
        si, ti, sj, tj = s[:, i], t[:, i], s[rows, j], t[rows, j]
        cross = np.where(live, si * tj - sj * ti, 0.0)
        m[:, 0] += (si + sj) * cross
        m[:, 1] += (ti + tj) * cross
        m[:, 2] += (si * si + si * sj + sj * sj) * cross
        m[:, 3] += (ti * ti + ti * tj + tj * tj) * cross
    return m / np.array([6.0, 6.0, 12.0, 12.0])
