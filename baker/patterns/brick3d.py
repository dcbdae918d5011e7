"""The 3D brick (docs/conventions.md "The 3D brick", the book's section 6.4
exercise): z decides brick or mortar in depth too.  Its parameters, kernel
specialization, NumPy twin and ground-truth integral; its OpenCL source is
kernels/brick3d.cl.

Pattern space is q = P / BrickSize (P: pattern coordinates, x, y, z): one
brick cell is the unit cube, rows are y in [k, k+1), odd rows (fract(y/2) >
1/2) shifted by +1/2 in x *and* z.  In a row the weight is the product of
three pulse trains (1 on [0, p) mod 1): in y (the bed joint), in x + off and
in z + off, so its filters are the 3D pulse train's (baker/patterns/_pulse3.py,
kernels/pulse3.h) with BrickPct.xyz and a shift of 1/2.  On the plane z = 0
it is the book's pattern.

A texel's footprint is the parallelogram c + s*a + t*b, s, t in [-1/2, 1/2]
(c, a, b in pattern space, on a plane of any orientation).  Arrays: c, a, b
(N, 3) float64 -> (N,) float64, unless a docstring says otherwise.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..errors import BakeInputError
from . import _pulse3
from .brick import (
    BRICK_COLOR,
    BRICK_PCT,
    BRICK_SIZE,
    CELL,  # noqa: F401
    FEATURE,  # noqa: F401
    MORTAR_COLOR,
    SHIFT,
    SIZE_FLAGS,  # noqa: F401
    albedo,  # noqa: F401  (the same mix and hooks as the brick's: this module's contract)
    albedo_range,  # noqa: F401
    cell_size,  # noqa: F401
    feature_size,  # noqa: F401
)

NAME = "brick3d"
SOURCE = "brick3d.cl"
# docs/conventions.md: a brick 0.3 long, 0.15 high, 0.15 deep, joints as thick as the bed joint
DEFAULT_SIZE_Z = 0.15
DEFAULT_PCT_Z = 0.85
PARAMS = (BRICK_COLOR, MORTAR_COLOR, BRICK_SIZE, BRICK_PCT)
# the kernel vector holds three numbers of each (kernels/brick3d.cl P_BRICK_*)
VECTOR = (BRICK_COLOR, MORTAR_COLOR, dataclasses.replace(BRICK_SIZE, vector=3),
          dataclasses.replace(BRICK_PCT, vector=3))


# ----------------------------------------------------- the pattern seam ---
def resolve(params: Any) -> Any:
    """BrickSize and BrickPct with their third (z) component: given, or the
    default (0.15, 0.85) when two numbers were given."""
    size, pct = tuple(params.brick_size), tuple(params.brick_pct)
    if len(size) == 2:
        size = size + (DEFAULT_SIZE_Z,)
    if len(pct) == 2:
        pct = pct + (DEFAULT_PCT_Z,)
    if len(size) != 3 or len(pct) != 3:
        raise BakeInputError("brick-size and brick-pct take two or three numbers for brick3d")
    return dataclasses.replace(params, brick_size=size, brick_pct=pct)


def defines(params: Any) -> dict[str, object]:
    """-D options of kernels/brick3d.cl beyond its vector offsets (pulse3.h's)."""
    return _pulse3.defines3()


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
    """Twin of brick3d.cl pattern_point at pattern-space points q (N, 3)."""
    return brick3d_mask(q, params.brick_pct)


def smooth(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick3d.cl pattern_smooth (--aa smooth)."""
    return _pulse3.smooth3(c, a, b, params.brick_pct, SHIFT)


def analytic(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick3d.cl pattern_analytic (--aa analytic)."""
    return coverage_analytic3(c, a, b, params.brick_pct)


def moment(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick3d.cl pattern_moment: (N, 4) first and second moments (of s,
    t, s^2, t^2) of the brick part of the footprint's (s, t) square about
    its centre (lit --aa analytic)."""
    return _pulse3.moment3(c, a, b, params.brick_pct, SHIFT)


def analytic_moment(c: np.ndarray, a: np.ndarray, b: np.ndarray,
                    params: Any) -> tuple[np.ndarray, np.ndarray]:
    """Twin of brick3d.cl pattern_analytic_moment: (N,) the weight's mean over each
    footprint and (N, 4) its moments, from one clipping (lit --aa analytic)."""
    return _pulse3.analytic_moment3(c, a, b, params.brick_pct, SHIFT)


def may_cross(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick3d.cl pattern_may_cross (float32 margins): (N,) bool."""
    return crosses_edge3(c, a, b, params.brick_pct)


def exact(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Ground truth: the exact brick fraction of each footprint (truth.py)."""
    return exact_coverage3(c, a, b, params.brick_pct)


# ------------------------------------------- the 3D brick's filters by pct ---
def brick3d_mask(q: np.ndarray, pct) -> np.ndarray:
    """useBrick.x * useBrick.y * useBrick.z at pattern-space points q (N, 3)
    float64 for fractions pct: (N,) float64 in {0, 1}."""
    return _pulse3.point3(q, pct, SHIFT)


def coverage_analytic3(c, a, b, pct) -> np.ndarray:
    """--aa analytic for fractions pct: the exact brick fraction of each footprint."""
    return _pulse3.analytic3(c, a, b, pct, SHIFT)


def crosses_edge3(c, a, b, pct) -> np.ndarray:
    """(N,) bool: may the footprint meet a brick face or a row boundary
    (float32 margins)?  False proves it constant."""
    return _pulse3.may_cross3(c, a, b, pct, SHIFT)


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
