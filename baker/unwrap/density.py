"""--texel-density: the resolution that gives every chart T texels per
modeling unit.

The texture is square, its side a multiple of SIDE_STEP (4: block-compressed
formats need it): the smallest such side found that holds every chart at T
texels per unit, by the skyline of chart boxes at that fixed density or one
xatlas pack at it (``pack_at_density``).  The density is T (docs/unwrap.md).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import BakeInputError
from .charts import Charts
from .pack import Packed

SIDE_STEP = 4
MAX_SIDE = 32768
# The covered fraction assumed for the first guess (the partitioned unwrap
# covers 50-60 % of the texture on meshes with few charts).
FIRST_GUESS_FILL = 0.5
# Charts that fill this much of their boxes (strips, quads, cards) pack as
# well by their boxes as by their shapes: at a density xatlas' pack is not
# tried for them.  Measured (docs/unwrap.md, Texel density): its side lost
# to the skyline's on the one such mesh (1,500 bent strips, fill 0.92; its
# pack was most of their re-pack's time) and won on 10 of the 12 shared
# meshes, whose fill is 0.61-0.79.
BOX_FILL_SKYLINE = 0.85


def round_side(side: float) -> int:
    """`side` rounded up to a multiple of SIDE_STEP (at least SIDE_STEP)."""
    return max(SIDE_STEP, SIDE_STEP * math.ceil(side / SIDE_STEP - 1e-9))


def surface_area(positions: np.ndarray, faces: np.ndarray) -> float:
    """Total triangle area; positions (V, 3) float64, faces (F, 3) int64."""
    p = positions[faces]
    return float(0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]),
                                      axis=1).sum())


def check_side(side: float, density: float, why: str) -> None:
    """Refuse a side past MAX_SIDE (exit 2), with the numbers."""
    if side > MAX_SIDE:
        raise BakeInputError(
            f"--texel-density {density:g} needs {math.ceil(side)} texels a side ({why}); "
            f"at most {MAX_SIDE}: lower --texel-density")


def first_side(area: float, density: float) -> int:
    """The first guess of the side for `area` square units at `density`
    texels per unit; refuses a density that cannot fit even with every
    texel covered (before any charting)."""
    check_side(density * math.sqrt(area), density,
               f"{area:.4g} square units with every texel covered")
    return round_side(density * math.sqrt(area / FIRST_GUESS_FILL))


def pack_at_density(charts: Charts, density: float, margin: int, side: int,
                    timeout: float, xatlas: bool = True) -> tuple[int, Packed]:
    """The smallest square side (a multiple of SIDE_STEP) found that holds
    every chart at `density` texels per unit with `margin`-texel gutters,
    and its pack at that density.

    Two packers, as pack_charts: the skyline of chart boxes at this fixed
    density (NumPy: the side bisected), and one xatlas pack at it (past
    XATLAS_MAX_CHARTS charts, or for charts whose ``box_fill`` reaches
    BOX_FILL_SKYLINE, not tried), xatlas sizing its atlas itself;
    the smaller side wins, the skyline on a tie.  Neither searches the
    density: a re-pack of cached charts costs one xatlas pack beside a few
    skyline layouts.
    `side` (the first guess) bounds the bisection.  `xatlas`: whether
    xatlas' pack competes (the projection's charts are packed by the NumPy
    layouts alone: baker/unwrap/project.py).  Deterministic."""
    from concurrent.futures import ThreadPoolExecutor

    from .layouts import charts_area
    from .pack import XATLAS_MAX_CHARTS, _Running, coarse_factor, xatlas_pack_at

    # one chart: its box is all there is to place (pack.pack_charts)
    if (not (xatlas and 1 < charts.n_charts <= XATLAS_MAX_CHARTS)
            or box_fill(charts) >= BOX_FILL_SKYLINE):
        return skyline_at_density(charts, density, margin, side)
    # xatlas' pack depends on the skyline's side only through its grid
    # (coarse_factor), so it starts at once on the first guess' grid, its
    # worker beside the skyline search, and packs again after the search
    # only when the skyline's side gives another grid: the same answer as
    # one pack after the search, most often in the search's time
    running = _Running()
    with ThreadPoolExecutor(1) as pool:
        early = pool.submit(xatlas_pack_at, charts, density, margin, side, timeout, running)
        try:
            sky_side, sky = skyline_at_density(charts, density, margin, side)
            got = early.result()
        except BaseException:  # interrupted: the worker killed, not waited for
            running.stop()
            raise
    if coarse_factor(charts, sky_side, sky_side, margin) != coarse_factor(charts, side, side,
                                                                          margin):
        got = xatlas_pack_at(charts, density, margin, sky_side, timeout)
    if got is not None and round_side(got[0]) < sky_side:
        side, packed = round_side(got[0]), got[1]
        # of the square texture, not of xatlas' own atlas (as the skyline's)
        packed.utilization = density ** 2 * charts_area(charts) / (side * side)
        return side, packed
    return sky_side, sky


def box_fill(charts: Charts) -> float:
    """The charts' area over the area of their boxes (layouts.chart_sides):
    1 for rectangles, 0.5 for right triangles alone."""
    from .layouts import chart_sides

    sides, area = chart_sides(charts)
    boxes = float((sides[:, 0] * sides[:, 1]).sum())
    return float(area.sum()) / boxes if boxes > 0 else 0.0


def skyline_at_density(charts: Charts, density: float, margin: int,
                       side: int) -> tuple[int, Packed]:
    """The smallest multiple of SIDE_STEP whose skyline (baker/unwrap/layouts.py)
    holds every chart box at `density` texels per unit, 2 * margin texels
    apart, and that layout: the charts as they lie and every chart turned a
    quarter (as skyline_pack tries them), the turned layout kept where its
    side is smaller.  Each side bisected between the one the boxes' area
    needs (with their gaps) and `side` or more."""
    from .layouts import _edge, chart_sides, place_boxes, turned_uvs

    t0 = time.perf_counter()
    sides, area = chart_sides(charts)
    best, at = _skyline_side(sides, density, margin, side, charts.n_charts)
    uvs = charts.uvs
    turned = np.ascontiguousarray(sides[:, ::-1])
    t_side, t_at = _skyline_side(turned, density, margin, side, charts.n_charts, below=best)
    if t_at is not None:
        best, at, uvs, sides = t_side, t_at, turned_uvs(charts, sides), turned
    placed = place_boxes(charts, sides, at + _edge(best, best), density, uvs)
    return best, Packed(uvs=np.clip(placed / best, 0.0, 1.0), texels_per_unit=density,
                        utilization=density ** 2 * float(area.sum()) / (best * best), coarse=1,
                        packs=0, packer="skyline", seconds=time.perf_counter() - t0, notes=[])


def _skyline_side(sides: np.ndarray, density: float, margin: int, side: int, n_charts: int,
                  below: int | None = None) -> tuple[int, np.ndarray | None]:
    """skyline_at_density's search for chart boxes of `sides` (C, 2) float64:
    (the smallest side, (C, 2) int64 lower-left cells of its layout inside
    the texture's edge).  With `below` (a side already found) only sides
    under it are tried: none holding the boxes gives (below, None)."""
    from .layouts import _edge, chart_cells, skyline_layout

    nx, ny = chart_cells(sides[:, 0] * density), chart_cells(sides[:, 1] * density)
    gap = 2 * margin

    tried: dict[int, np.ndarray | None] = {}  # (the search ends on a side it tried)

    def layout(s: int) -> np.ndarray | None:
        if s not in tried:
            e = _edge(s, s)
            tried[s] = skyline_layout(nx, ny, s - 2 * e, s - 2 * e, gap)
        return tried[s]

    # the boxes with their gaps cannot take less than their area (edges need no gap)
    need = max(float(np.sqrt(((nx + gap) * (ny + gap)).sum())) - gap,
               float(nx.max()), float(ny.max())) + 2 * _edge(side, side)
    lo = round_side(need) - SIDE_STEP  # too small, or 0
    if below is not None:  # the largest side worth trying: one step under it
        top = below - SIDE_STEP
        if top <= lo or layout(top) is None:
            return below, None
        hi = top
    else:
        hi = max(round_side(side), lo + SIDE_STEP)
        while layout(hi) is None:  # grow the bracket: the first guess fell short
            lo, hi = hi, round_side(2 * hi)
            check_side(hi, density, f"the {n_charts} charts as packed")
    while hi - lo > SIDE_STEP:
        mid = round_side((lo + hi) // 2)
        mid = mid if mid < hi else hi - SIDE_STEP
        if mid <= lo:
            break
        lo, hi = (lo, mid) if layout(mid) is not None else (mid, hi)
    check_side(hi, density, f"the {n_charts} charts as packed")
    return hi, layout(hi)
