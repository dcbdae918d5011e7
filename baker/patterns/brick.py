"""The book's brick (Listing 6.2), the first pattern: its parameters, its
kernel specialization, its NumPy twin and its ground-truth integral.

Its OpenCL source is kernels/brick.cl (the pattern contract is in
baker/patterns/__init__.py).  Pattern space is q = MCposition.xy / BrickSize:
one brick cell is the unit square, rows are y in [k, k+1), odd rows
(fract(y/2) > 1/2) shifted by +1/2 in x.  A texel's footprint there is the
parallelogram c + s*a + t*b, s, t in [-1/2, 1/2].  Its filters are the
2D pulse train's (baker/patterns/_pulse.py, kernels/pulse2.h) with BrickPct
as the fractions and a row shift of 1/2.  Arrays: c, a, b (N, 2) float64 ->
(N,) float64, unless a docstring says otherwise.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import BakeInputError
from ..param_table import Param, floats
from . import _pulse

NAME = "brick"
SOURCE = "brick.cl"
# what the too-fine note (baker/notes.py) calls feature_size, and the flags that change it
FEATURE = "a brick row"
SIZE_FLAGS = ("--brick-size",)
CELL = "a brick"  # what the too-coarse note calls cell_size
# brick.cl has pattern_point_v: kernels/shade.cl may shade runs of texels
# as vectors (baker/shade.py shade_width)
VECTOR_POINT = True

# BrickSize bounds: beyond them position / BrickSize over- or underflows
# long before the pattern could mean anything (docs/numerical.md)
MIN_BRICK, MAX_BRICK = 1e-9, 1e9
SHIFT = 0.5  # odd rows shift by half a brick (the pulse train's row shift)


# ---------------------------------------------------------- parameters ---
def _check_colour(label: str, c: tuple[float, ...]) -> None:
    if len(c) != 3 or not all(math.isfinite(x) for x in c):
        raise BakeInputError(f"{label} must be three finite numbers")
    if any(x < 0 for x in c):
        raise BakeInputError(f"{label} must not be negative, got {c}")
    if any(x > 1 for x in c):
        hint = ""
        if all(x <= 255 and x == int(x) for x in c):  # an easy mistake: 8-bit code values
            hint = f"; looks like 0-255: did you mean {','.join(f'{x / 255:.3g}' for x in c)}?"
        raise BakeInputError(
            f"{label} takes display values in [0, 1], got {','.join(f'{x:g}' for x in c)}{hint}"
        )


def _check_size(size: tuple[float, ...]) -> None:
    if any(not (s > 0) for s in size):
        raise BakeInputError(f"brick-size must be numbers > 0, got {size}")
    if any(not (MIN_BRICK <= s <= MAX_BRICK) for s in size):
        raise BakeInputError(
            f"brick-size must be between {MIN_BRICK:g} and {MAX_BRICK:g} modeling units, "
            f"got {size}"
        )


def _check_pct(pct: tuple[float, ...]) -> None:
    if any(not (0.0 <= s <= 1.0) for s in pct):
        raise BakeInputError(f"brick-pct must be fractions in [0, 1], got {pct}")


def _colour(name: str, default: tuple[float, float, float], help_text: str) -> Param:
    label = name.replace("_", "-")
    return Param(name, default, floats(label, 3), help_text, type=tuple[float, float, float],
                 metavar="N", nargs="+", vector=3, check=lambda c: _check_colour(label, c))


BRICK_COLOR = _colour("brick_color", (1.0, 0.3, 0.2), "R,G,B display values")
MORTAR_COLOR = _colour("mortar_color", (0.85, 0.86, 0.84), "R,G,B")
# X,Y for brick; brick3d (baker/patterns/brick3d.py) shares them and takes a Z
# too.  Their kernel vector slots are 2 numbers here, 3 in brick3d's VECTOR.
BRICK_SIZE = Param("brick_size", (0.30, 0.15), floats("brick-size", (2, 3)),
                   "X,Y modeling units incl. mortar (brick3d: X,Y,Z, Z default 0.15)",
                   type=tuple[float, ...], metavar="N", nargs="+", vector=2,
                   check=_check_size)
BRICK_PCT = Param("brick_pct", (0.90, 0.85), floats("brick-pct", (2, 3)),
                  "X,Y brick fraction in [0,1] (brick3d: X,Y,Z, Z default 0.85)",
                  type=tuple[float, ...], metavar="N", nargs="+", vector=2,
                  check=_check_pct)
PARAMS = (BRICK_COLOR, MORTAR_COLOR, BRICK_SIZE, BRICK_PCT)


# ----------------------------------------------------- the pattern seam ---
def resolve(params: Any) -> Any:
    """The book's brick reads x and y only: a third BrickSize or BrickPct
    number is refused (it would silently change nothing)."""
    for label, value in (("brick-size", params.brick_size), ("brick-pct", params.brick_pct)):
        if len(value) != 2:
            raise BakeInputError(f"{label} takes two numbers (X,Y) for --pattern brick, "
                                 f"got {len(value)} (three are for --pattern brick3d)")
    return params


def defines(params: Any) -> dict[str, object]:
    """-D options of kernels/brick.cl beyond its vector offsets (pulse2.h's)."""
    return _pulse.defines2()


def period(params: Any) -> np.ndarray:
    """(3,) float64 whole pattern periods in modeling x, y, z (0: none):
    BrickSize.x, and 2 BrickSize.y so the row parity is kept."""
    bx, by = float(params.brick_size[0]), float(params.brick_size[1])
    return np.array([bx, 2 * by, 0.0])


def pattern_space(x: np.ndarray, params: Any) -> np.ndarray:
    """(N, 3) float64 modeling positions or footprint edges -> (N, 2) float64
    pattern space (a linear map: x, y over BrickSize)."""
    return np.asarray(x, np.float64)[:, :2] / np.asarray(params.brick_size, np.float64)


def albedo(w: np.ndarray, params: Any) -> np.ndarray:
    """(N,) float64 brick fraction -> (N, 3) float64 colour: Listing 6.2's mix."""
    brick = np.asarray(params.brick_color, np.float64)
    mortar = np.asarray(params.mortar_color, np.float64)
    return mortar + (brick - mortar) * w[:, None]


def feature_size(params: Any) -> float:
    """The smallest feature a texture must resolve to show the pattern, in
    pattern-coordinate units (before the pattern transform): a brick row or
    a brick's width, whichever is smaller (the bake's too-fine note)."""
    return float(min(params.brick_size))


def cell_size(params: Any) -> float:
    """The largest extent of one cell of the pattern, in pattern-coordinate
    units: a brick's length (the too-coarse note: an object smaller than
    this wears one blotch of brick or mortar)."""
    return float(max(params.brick_size))


def albedo_range(params: Any) -> tuple[float, float]:
    """(darkest, brightest) of the albedo's brightest channel over the
    pattern's colours: a darkest of 0 means black is a colour of the pattern,
    not only the absence of light (the bake's unlit note)."""
    peaks = (max(params.brick_color), max(params.mortar_color))
    return float(min(peaks)), float(max(peaks))


def point(q: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick.cl pattern_point, in pattern space (--aa none)."""
    return _pulse.point2(q, params.brick_pct, SHIFT)


def smooth(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick.cl pattern_smooth (--aa smooth)."""
    return _pulse.smooth2(c, a, b, params.brick_pct, SHIFT)


def analytic(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick.cl pattern_analytic (--aa analytic)."""
    return _pulse.analytic2(c, a, b, params.brick_pct, SHIFT)


def moment(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick.cl pattern_moment: (N, 4) first and second moments (of s,
    t, s^2, t^2) of the brick part of the footprint's (s, t) square about
    its centre (lit --aa analytic)."""
    return _pulse.moment2(c, a, b, params.brick_pct, SHIFT)


def analytic_moment(c: np.ndarray, a: np.ndarray, b: np.ndarray,
                    params: Any) -> tuple[np.ndarray, np.ndarray]:
    """Twin of brick.cl pattern_analytic_moment: (N,) the weight's mean over each
    footprint and (N, 4) its moments, from one clipping (lit --aa analytic)."""
    return _pulse.analytic_moment2(c, a, b, params.brick_pct, SHIFT)


def may_cross(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Twin of brick.cl pattern_may_cross (float32 margins): (N,) bool."""
    return _pulse.may_cross2(c, a, b, params.brick_pct, SHIFT)


def exact(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Ground truth: the exact brick fraction of each footprint (truth.py)."""
    return exact_coverage(c, a, b, params.brick_pct)


# ------------------------------------- the brick's filters by fractions ---
# The 2D pulse train's (baker/patterns/_pulse.py) with a shift of half a
# brick; pct: BrickPct (x, y).  The tests and the 3D brick's degenerate
# cases call them with fractions of their own.
def brick_mask(mc_xy: np.ndarray, brick_size, brick_pct) -> np.ndarray:
    """Listing 6.2's useBrick.x * useBrick.y at modeling positions (N, 2)
    float64: (N,) float64 in {0, 1}."""
    mc_xy = np.asarray(mc_xy, dtype=np.float64)
    return pattern_mask(mc_xy / np.asarray(brick_size, np.float64)[:2], brick_pct)


def pattern_mask(q: np.ndarray, pct) -> np.ndarray:
    """Listing 6.2 at pattern-space points q (N, 2): (N,) float64 in {0, 1}."""
    return _pulse.point2(q, pct, SHIFT)


def coverage_analytic(c, a, b, pct) -> np.ndarray:
    """--aa analytic: the footprint's brick fraction integrated exactly."""
    return _pulse.analytic2(c, a, b, pct, SHIFT)


def coverage_smooth(c, a, b, pct) -> np.ndarray:
    """--aa smooth: smoothstep over the footprint's bounding-box width per axis."""
    return _pulse.smooth2(c, a, b, pct, SHIFT)


def crosses_edge(c, a, b, pct) -> np.ndarray:
    """(N,) bool: may the footprint contain a brick/mortar edge or a row
    boundary (float32 margins)?  False proves it constant."""
    return _pulse.may_cross2(c, a, b, pct, SHIFT)


# ---------------------------------------------------------- ground truth ---
# The box filter of the brick indicator, integrated exactly.  Shares no code
# with the twin above (or with kernels/brick.cl): it is what they are judged by.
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
