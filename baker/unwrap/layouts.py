"""Layouts of chart boxes: rows (``shelf_pack``), a skyline
(``skyline_pack``) for one texture and the same skyline spilling into UDIM
tiles (``pack_tiles``).  baker/unwrap/pack.py chooses between these and
xatlas' own pack.  All are NumPy but the skyline's layout for one texture
(``skyline_layout``), which runs in kernels/skyline.cl on a CPU OpenCL
device (baker/unwrap/skyline.py); its NumPy twin (``numpy_skyline_layout``)
is here, and lays out where there is none.

The skyline places boxes on whole texels, each chart centred in the texel
columns and rows its box can cover, so two charts' covered texels are kept
exactly 2 * margin + 1 apart (the gutter rule of docs/unwrap.md) and not a
texel more: on meshes of thousands of tiny charts the gutters are most of
the texture, and every texel of gap per chart counts.
"""

from __future__ import annotations

import numpy as np

from .charts import Charts
from .graph import vertex_charts


def chart_sides(charts: Charts) -> tuple[np.ndarray, np.ndarray]:
    """(C, 2) float64 bounding size of each chart, modeling units; (C,)
    float64 UV area of each chart (= its 3D area).  Kept on the charts
    (Charts.sides) while their arrays are the same objects with the same
    sums."""
    made_of = (charts.uvs, charts.faces, charts.chart)
    # the same arrays, and their sums the same (an array changed in place)
    sums = tuple(float(np.sum(x)) for x in made_of)
    kept = charts.sides
    if (kept is not None and all(x is y for x, y in zip(kept[0], made_of, strict=True))
            and kept[3] == sums):
        return kept[1], kept[2]
    n = charts.n_charts
    vchart = vertex_charts(charts.uvs.shape[0], charts.faces, charts.chart)
    hi = np.zeros((n, 2))
    np.maximum.at(hi, vchart, charts.uvs)
    t = charts.uvs[charts.faces]
    a = 0.5 * np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                     - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    area = np.bincount(charts.chart, a, n)
    hi.flags.writeable = area.flags.writeable = False  # (shared by every caller)
    charts.sides = (made_of, hi, area, sums)
    return hi, area


def charts_area(charts: Charts) -> float:
    """Sum of chart areas in square modeling units (a chart's UV area is its 3D area)."""
    return float(chart_sides(charts)[1].sum())


def _shelf_layout(sides: np.ndarray, order: np.ndarray, density: float, width: int,
                  gap: float) -> tuple[np.ndarray, float]:
    """Rows of chart boxes, tallest first: ((C, 2) float64 texel offsets,
    the height used).  A row takes charts while the next one's box still
    ends inside `width` (its first chart always), each `gap` after the last;
    the rows stack `gap` apart.  One NumPy step a row, not a Python step a
    chart: a pack of thousands of charts bisects its density through 31
    layouts (chair_model.obj's 5,221 charts: 0.36 s as a loop over charts)."""
    at = np.zeros((sides.shape[0], 2))
    wh = sides[order] * density  # (C, 2) box sizes in texels, in placing order
    step = wh[:, 0] + gap
    y = 0.0
    i, n = 0, order.size
    while i < n:
        # x of each chart were the row to run to the end: the running sum
        # from the row's start, the same additions the loop over charts made
        # (over a window that doubles until the row ends in it, so a layout
        # of one-chart rows costs no more than one of long rows)
        k = 64
        while True:
            end = min(n, i + k)
            x = np.concatenate(([0.0], np.cumsum(step[i:end - 1])))
            over = np.flatnonzero(x[1:] + wh[i + 1:end, 0] > width)
            if over.size or end == n:
                break
            k *= 2
        j = end if over.size == 0 else i + 1 + int(over[0])
        at[order[i:j], 0] = x[:j - i]
        at[order[i:j], 1] = y
        row = wh[i, 1]  # tallest first: the row's first chart is its tallest
        if j < n:
            y = y + row + gap
        else:
            return at, y + row
        i = j
    return at, y


def shelf_pack(charts: Charts, width: int, height: int, margin: int) -> tuple[np.ndarray, float]:
    """Deterministic row packing (no native code): ((N, 2) float64 UVs in
    [0, 1], texels per unit).  The density is bisected to the largest that
    fits; boxes are 2 * margin + 2 texels apart (at worst a chart is
    shrunk to nothing: the caller keeps the count of gutters within the
    texture)."""
    sides, _ = chart_sides(charts)
    order = np.lexsort((np.arange(sides.shape[0]), -sides[:, 1]))
    gap = 2.0 * margin + 2.0

    def fits(d: float) -> bool:
        return ((sides[:, 0] * d).max() <= width
                and _shelf_layout(sides, order, d, width, gap)[1] <= height)

    lo, hi = 0.0, min(width, height) / max(float(sides.max()), 1e-300)
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    at, _ = _shelf_layout(sides, order, lo, width, gap)
    vchart = vertex_charts(charts.uvs.shape[0], charts.faces, charts.chart)
    texel = at[vchart] + charts.uvs * lo
    return np.clip(texel / (width, height), 0.0, 1.0), lo


# Sub-texel slack kept between a chart's box and the texel centres just
# outside its cells: the raster snaps vertices to 1/256 texel (baker/texel.py).
SNAP_SLACK = 1.0 / 64.0
# The skyline's grid stays at most this many cells a side: past it a cell is
# 2, 4, ... texels, so a layout costs the same at 16384^2 as at 4096^2.
SKYLINE_CELLS = 4096
# The skyline's density search stops when its bracket is this narrow.
SKYLINE_STEP = 1.002


def chart_cells(extent: np.ndarray) -> np.ndarray:
    """(C,) int64 texel columns (or rows) whose centres a chart box of
    `extent` (C,) float64 texels may cover, centred in them: at least 1, and
    the box stays SNAP_SLACK / 2 short of the centres outside on either
    side (an extent n + 1 - slack still fits n columns: n + 1 centres are
    n texels apart)."""
    return np.maximum(1, np.ceil(extent - 1.0 + SNAP_SLACK)).astype(np.int64)


def _cell_size(width: int, gap: int) -> int:
    """Texels per skyline cell: a power of two keeping the grid within
    SKYLINE_CELLS (the layout's cost then does not grow with the resolution)."""
    s = 1
    while (width + gap) / s > SKYLINE_CELLS:
        s *= 2
    return s


def _window_max(values: np.ndarray, k: int) -> np.ndarray:
    """(N - k + 1,) int64 the max of values[x:x + k] for every x where the
    window fits (values: (N,) int64, 1 <= k <= N).  By doubling: the max
    over windows of 1, 2, 4, ... w <= k (one np.maximum each), then over
    [x, x + w) and [x + k - w, x + k), which cover the window: log2(k) + 1
    vectorized passes without copies of the skyline (2-4x faster than
    van Herk / Gil-Werman's running maxima at the skyline's widths), the
    same exact maxima; scipy.ndimage's filter would cost its import (0.2 s)."""
    m, w = values, 1
    while 2 * w <= k:
        m = np.maximum(m[:-w], m[w:])
        w *= 2
    n = values.size - k + 1
    return np.maximum(m[:n], m[k - w:k - w + n])


def _lowest(tops: np.ndarray, cells: int, last: int) -> tuple[int, int]:
    """(x, y) cell where a box `cells` wide starting at x <= last sits
    lowest on the skyline `tops` (leftmost of the lowest)."""
    under = _window_max(tops, cells)[:last + 1]  # (the box fits: last <= N - cells)
    x = int(np.argmin(under))
    return x, int(under[x])


def _skyline_order(nx: np.ndarray, ny: np.ndarray) -> list[int]:
    """Tallest first, then widest, then by index (deterministic)."""
    return np.lexsort((np.arange(nx.size), -nx, -ny)).tolist()


def skyline_layout(nx: np.ndarray, ny: np.ndarray, width: int, height: int,
                   gap: int) -> np.ndarray | None:
    """Bottom-left skyline placement of boxes of nx x ny texels (each (C,)
    int64) into width x height, `gap` empty texels between two boxes (none
    needed at the texture's edges): (C, 2) int64 lower-left texel of each
    box, or None if they do not fit.  Exactly ``numpy_skyline_layout``'s
    answer, computed by kernels/skyline.cl on an OpenCL CPU device
    (baker/unwrap/skyline.py), or by that NumPy twin where there is none."""
    from .skyline import device_layout, layout_device

    # (the kernel's cells and heights are int32)
    dev = layout_device(nx.size) if nx.size and height + gap < 2**31 - 1 else None
    if dev is None:
        return numpy_skyline_layout(nx, ny, width, height, gap)
    if (nx > width).any() or (ny > height).any():  # (as the twin: some box cannot fit)
        return None
    s = _cell_size(width, gap)
    order = np.lexsort((np.arange(nx.size), -nx, -ny))  # (_skyline_order)
    nx, ny = nx[order], ny[order]
    got = device_layout(dev, -(-(nx + gap) // s), -(-(ny + gap) // s), (width - nx) // s, ny,
                        -(-(width + gap) // s), s, height)
    if got is None:
        return None
    at = np.empty((order.size, 2), np.int64)
    at[order] = got.astype(np.int64) * s
    return at


def numpy_skyline_layout(nx: np.ndarray, ny: np.ndarray, width: int, height: int,
                         gap: int) -> np.ndarray | None:
    """``skyline_layout`` in NumPy, one box at a time (the twin of
    kernels/skyline.cl, and the layout where no OpenCL CPU device is):
    boxes of nx x ny texels (each (C,) int64) into width x height, `gap`
    empty texels between two boxes; (C, 2) int64 lower-left texel of each
    box, or None if they do not fit.

    The skyline is one height per column of a grid of cells of s texels
    (``_cell_size``); a box takes ceil((n + gap) / s) cells each way.
    Tallest boxes first, each at the lowest, then leftmost, place its cells
    fit: small boxes fill the steps the big ones leave."""
    s = _cell_size(width, gap)
    fx, fy = -(-(nx + gap) // s), -(-(ny + gap) // s)
    tops = np.zeros(-(-(width + gap) // s), np.int64)
    at = np.zeros((nx.size, 2), np.int64)
    for k in _skyline_order(nx, ny):
        last = (width - int(nx[k])) // s  # the last cell it may start at
        if last < 0:
            return None
        x, y = _lowest(tops, int(fx[k]), last)
        if y * s + ny[k] > height:
            return None
        tops[x:x + fx[k]] = y + fy[k]
        at[k] = (x * s, y * s)
    return at


def skyline_pack(charts: Charts, width: int, height: int,
                 margin: int) -> tuple[np.ndarray, float]:
    """Skyline packing of chart boxes (``skyline_layout``): ((N, 2) float64 UVs
    in [0, 1], texels per unit), the density bisected (log scale, to 0.2 %)
    to the largest whose layout fits.  Each chart lies centred in the texel
    cells its box can cover (``chart_cells``), and cells of two charts are
    2 * margin texels apart: covered texels of two charts are at least
    2 * margin + 1 apart (chessboard), the gutter rule of docs/unwrap.md.
    Asked again for the same (width, height, margin), it answers from
    charts.skyline (a search over thousands of charts takes a good part of
    a second in the NumPy twin, a few hundredths in the kernel: measured,
    docs/unwrap.md, Measurements); each call gets its own copy of the UVs."""
    key = (width, height, margin)
    if charts.skyline is None or charts.skyline[0] != key:
        charts.skyline = (key, *_skyline_search(charts, width, height, margin))
    _, uvs, density, _ = charts.skyline
    return uvs.copy(), density


def skyline_lying(charts: Charts, width: int, height: int, margin: int) -> float:
    """The density of skyline_pack's layout of the charts as they lie (not
    turned), whichever it keeps: the seed of xatlas' pack search
    (pack.pack_charts), whose answer is not monotone in its seed."""
    skyline_pack(charts, width, height, margin)
    return charts.skyline[3]


def _skyline_search(charts: Charts, width: int, height: int,
                    margin: int) -> tuple[np.ndarray, float, float]:
    """skyline_pack's search, uncached: the charts as they lie and every
    chart turned a quarter (its box's sides swapped), the denser kept (the
    turned one must beat it by more than the search's precision,
    SKYLINE_STEP).  Turned (taller than wide) is kept on most meshes: the
    projection's charts of 13 shared meshes cover 0-9.8 points more of
    1024^2-4096^2 with it (9.0-9.8 on a 12-chart capsule: measured,
    docs/unwrap.md, Measurements), and a landscape chart in a portrait
    texture fits at the portrait's length.
    Returns (UVs, density, the density of the charts as they lie)."""
    sides, _ = chart_sides(charts)
    uvs, density = _skyline_fit(charts, charts.uvs, sides, width, height, margin)
    t_uvs, t_density = _skyline_fit(charts, turned_uvs(charts, sides),
                                    np.ascontiguousarray(sides[:, ::-1]), width, height, margin)
    if t_density > SKYLINE_STEP * density:
        return t_uvs, t_density, density
    return uvs, density, density


def turned_uvs(charts: Charts, sides: np.ndarray) -> np.ndarray:
    """(N, 2) float64 chart coordinates of charts.uvs' vertices with every
    chart turned a quarter counter-clockwise, (u, v) -> (-v, u), shifted
    back to its box's corner (the winding stays); sides (C, 2) float64 the
    charts' box sizes as they lie (chart_sides), whose swap is the turned
    boxes'."""
    vchart = vertex_charts(charts.uvs.shape[0], charts.faces, charts.chart)
    return np.stack([sides[vchart, 1] - charts.uvs[:, 1], charts.uvs[:, 0]], axis=1)


def _skyline_fit(charts: Charts, uvs: np.ndarray, sides: np.ndarray, width: int, height: int,
                 margin: int) -> tuple[np.ndarray, float]:
    """The skyline's density search for charts whose chart coordinates are
    `uvs` (N, 2) float64 and box sizes `sides` (C, 2) float64."""
    gap, e = 2 * margin, _edge(width, height)
    w, h = width - 2 * e, height - 2 * e

    def layout(d: float) -> np.ndarray | None:
        return skyline_layout(chart_cells(sides[:, 0] * d), chart_cells(sides[:, 1] * d),
                              w, h, gap)

    # boxes with their gaps cannot take more than the (w + gap) x (h + gap)
    # they share (edges need no gap): that density bounds the search, and
    # the skyline fits within a few % of it, so it steps down from there
    # (and no box may be wider or taller than the texture)
    lo, hi = 0.0, min(w / max(float(sides[:, 0].max()), 1e-300),
                      h / max(float(sides[:, 1].max()), 1e-300))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        need = ((chart_cells(sides[:, 0] * mid) + gap)
                * (chart_cells(sides[:, 1] * mid) + gap)).sum()
        lo, hi = (mid, hi) if need <= (w + gap) * (h + gap) else (lo, mid)
    d, hi = 0.98 * lo, lo
    while (got := layout(d)) is None:  # down until one fits
        if d * float(sides.max()) < 1.0:  # every chart in one texel and still no fit:
            return np.zeros_like(charts.uvs), 0.0  # the caller narrows the gutters
        hi, d = d, 0.95 * d
    lo, best = d, got
    while hi > SKYLINE_STEP * lo:
        mid = float(np.sqrt(lo * hi))
        got = layout(mid)
        if got is None:
            hi = mid
        else:
            lo, best = mid, got
    return (np.clip(place_boxes(charts, sides, best + e, lo, uvs) / (width, height), 0.0, 1.0),
            lo)


def _edge(width: int, height: int) -> int:
    """Texels kept free along the texture's edges: a chart's box overhangs
    its cells by up to half a texel (``chart_cells``), and one texel keeps
    it inside the texture instead of clipped (a clipped sliver is
    stretched, which on a mesh of thousands of slivers raises the mean
    anisotropy markedly: measured, docs/unwrap.md, Measurements)."""
    return 1 if min(width, height) > 2 else 0


def place_boxes(charts: Charts, sides: np.ndarray, at: np.ndarray, density: float,
                uvs: np.ndarray | None = None) -> np.ndarray:
    """(N, 2) float64 texel positions of charts.uvs' vertices (or of `uvs`,
    the same vertices in other chart coordinates): each chart scaled by
    `density` and centred in the cells (``chart_cells``) whose lower-left
    texel is `at` (C, 2) int64; sides (C, 2) float64 chart sizes."""
    if uvs is None:
        uvs = charts.uvs
    box = sides * density
    cells = np.stack([chart_cells(box[:, 0]), chart_cells(box[:, 1])], axis=1)
    origin = at + 0.5 * (cells - box)
    vchart = vertex_charts(uvs.shape[0], charts.faces, charts.chart)
    return origin[vchart] + uvs * density


# A chart that does not fit the newest tile is tried in the few before it
# (first fit): they keep steps that small charts fill, and the cost stays
# bounded however many tiles there are.
OPEN_TILES = 8


def pack_tiles(charts: Charts, density: float, width: int, height: int,
               margin: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Skyline packing at a fixed `density` (texels per unit) into width x
    height tiles (UDIM, baker/unwrap/udim.py), as ``skyline_pack`` lays out one
    texture: a chart goes to the lowest place in the first of the last
    OPEN_TILES tiles where it fits, else starts a new tile; laid out with the
    charts as they lie and with every chart turned a quarter, the one with
    fewer tiles kept (a tie: as they lie).  A chart never
    crosses a tile: each lies whole in its tile, its gutter too (covered
    texels of two charts >= 2 * margin + 1 apart).

    Returns ((N, 2) float64 UVs in [0, 1) of the chart's own tile for
    charts.uvs' vertices, (C,) int64 tile index (0-based, in fill order) of
    each chart, the number of tiles).  Raises ValueError naming the largest
    chart if one does not fit a tile at this density."""
    sides, _ = chart_sides(charts)
    px = sides * density
    nx, ny = chart_cells(px[:, 0]), chart_cells(px[:, 1])
    e = _edge(width, height)
    big = int(np.argmax(np.maximum(nx / width, ny / height)))
    if nx[big] > width - 2 * e or ny[big] > height - 2 * e:
        raise ValueError(f"chart {big} spans {px[big, 0]:.0f}x{px[big, 1]:.0f} texels at "
                         f"{density:g} texels per unit, more than a {width}x{height} tile")
    at, tile, n = _tile_layout(nx, ny, width - 2 * e, height - 2 * e, 2 * margin)
    uvs = charts.uvs
    # every chart turned a quarter too (skyline_pack's other layout), kept
    # where it takes fewer tiles; a turned box must fit a tile as well
    if (ny <= width - 2 * e).all() and (nx <= height - 2 * e).all():
        t_at, t_tile, t_n = _tile_layout(ny, nx, width - 2 * e, height - 2 * e, 2 * margin)
        if t_n < n:
            at, tile, n, uvs = t_at, t_tile, t_n, turned_uvs(charts, sides)
            sides = np.ascontiguousarray(sides[:, ::-1])
    texel = place_boxes(charts, sides, at + e, density, uvs)
    # inset from the tile's far edges so a chart's UVs stay in [0, 1) of its
    # tile (u = 1 is the next tile's first column); 1e-6 is 1/1000 texel at 1024
    return np.clip(texel / (width, height), 0.0, 1.0 - 1e-6), tile, n


def _tile_layout(nx: np.ndarray, ny: np.ndarray, width: int, height: int,
                 gap: int) -> tuple[np.ndarray, np.ndarray, int]:
    """pack_tiles' layout of boxes nx x ny (C,) int64 cells in tiles whose
    part a box may take is width x height: ((C, 2) int64 lower-left cell of
    each box in its tile, (C,) int64 its tile, the number of tiles)."""
    s = _cell_size(width, gap)
    fx, fy = -(-(nx + gap) // s), -(-(ny + gap) // s)
    tiles: list[np.ndarray] = []
    at = np.zeros((nx.shape[0], 2), np.int64)
    tile = np.zeros(nx.shape[0], np.int64)
    for k in _skyline_order(nx, ny):
        last = (width - int(nx[k])) // s
        for t in range(max(0, len(tiles) - OPEN_TILES), len(tiles) + 1):
            if t == len(tiles):  # none of the open tiles has room: a new one
                tiles.append(np.zeros(-(-(width + gap) // s), np.int64))
            x, y = _lowest(tiles[t], int(fx[k]), last)
            if y * s + ny[k] <= height:
                break
        tiles[t][x:x + fx[k]] = y + fy[k]
        at[k], tile[k] = (x * s, y * s), t
    return at, tile, len(tiles)
