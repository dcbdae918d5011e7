"""Pack every chart (baker/charts.py) into one atlas for a resolution and
margin: one xatlas pack of all charts together, in a worker process.

xatlas' packing cost grows with the atlas' area in texels, so charts that are
large against a texel are packed on a coarser grid (a factor s: W/s x H/s,
padding ceil(margin/s)) and the placement scaled up by s.  A chart then takes
at most s - 1 texels more room on each side than it needs, which is why s is
kept to a small fraction of the typical chart's size (``coarse_factor``).
The density is searched for: the largest texels-per-unit whose one atlas
fits, so meshes of thousands of small charts still fill the texture.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from .charts import WORKER, Charts, _failure_text
from .partition import SMALL_MESH_FACES

# Alternatives tried in order when the pack crashes or answers garbage.
PACK_ATTEMPTS = ({}, {"rotate": False}, {"block_align": True, "rotate": False})
# Packs the density search may take (each one a full xatlas pack).  The
# search starts just above the shelf packer's density (see pack_charts), so
# it needs fewer than the 6 an unseeded bisection took.
PACK_TRIES = 4
UNSEEDED_TRIES = 6
# Past this many charts xatlas' pack is not tried: its random placement
# leaves most of the texture empty there (see pack_charts) and takes seconds.
XATLAS_MAX_CHARTS = 2000


@dataclass
class Packed:
    """Chart UVs placed in the texture.

    uvs:   (N, 2) float64 in [0, 1] (OBJ convention) for charts.uvs' vertices
    """

    uvs: np.ndarray
    texels_per_unit: float  # texels per modeling unit at the output resolution
    utilization: float  # chart area / texture area (xatlas: with its padding)
    coarse: int  # the factor s the pack ran at
    packs: int
    packer: str  # "xatlas" or "shelf"
    seconds: float
    notes: list[str]


def chart_sides(charts: Charts) -> tuple[np.ndarray, np.ndarray]:
    """(C, 2) float64 bounding size of each chart, modeling units; (C,)
    float64 UV area of each chart (= its 3D area)."""
    n = charts.n_charts
    vchart = np.zeros(charts.uvs.shape[0], np.int64)
    vchart[charts.faces.reshape(-1)] = np.repeat(charts.chart, 3)
    hi = np.zeros((n, 2))
    np.maximum.at(hi, vchart, charts.uvs)
    t = charts.uvs[charts.faces]
    a = 0.5 * np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                     - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    return hi, np.bincount(charts.chart, a, n)


def coarse_factor(charts: Charts, width: int, height: int, margin: int) -> int:
    """The grid factor s (a power of two) to pack at: the coarse atlas stays
    >= 1024 a side and its padding >= 1 texel, and the area-weighted median
    chart spans >= 32 coarse texels (the rounding waste stays a few %)."""
    sides, area = chart_sides(charts)
    total = float(area.sum()) or 1.0
    density = np.sqrt(0.5 * width * height / total)  # a rough texels per unit
    span = np.sqrt(area) * density
    order = np.argsort(span, kind="stable")
    k = np.searchsorted(np.cumsum(area[order]), 0.5 * total)
    median = float(span[order][min(int(k), span.size - 1)])
    s = 1
    while (2 * s <= max(margin, 1) and max(width, height) / (2 * s) >= 1024
           and median / (2 * s) >= 32):
        s *= 2
    return s


def _run_pack(charts: Charts, opts: dict, timeout: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="baker-pack-") as tmp:
        src, dst = os.path.join(tmp, "in.npz"), os.path.join(tmp, "out.npz")
        np.savez(src, uvs=charts.uvs.astype(np.float32), faces=charts.faces.astype(np.uint32),
                 chart=charts.chart.astype(np.uint32),
                 **{f"opt_{k}": v for k, v in opts.items()})
        proc = subprocess.run([sys.executable, WORKER, "--pack", src, dst],
                              capture_output=True, timeout=timeout)
        if proc.returncode != 0:
            raise RuntimeError(_failure_text(proc.returncode, proc.stderr, timeout))
        with np.load(dst) as z:
            return {k: z[k] for k in z.files}


def _placed(charts: Charts, r: dict, wc: int, hc: int) -> np.ndarray | None:
    """(N, 2) float64 UVs in [0, 1] of charts.uvs' vertices from a pack
    answer, or None if it does not describe these charts."""
    vm, faces, uv = r["vmapping"], r["faces"], r["uvs"]
    n = charts.uvs.shape[0]
    if (faces.shape != charts.faces.shape or vm.shape != (uv.shape[0],) or uv.shape[0] == 0
            or not np.isfinite(uv).all() or vm.min() < 0 or vm.max() >= n
            or faces.min() < 0 or faces.max() >= vm.size
            or not np.array_equal(vm[faces], charts.faces)):
        return None
    out = np.full((n, 2), np.nan)
    # xatlas normalizes by its own atlas size; that atlas fits wc x hc
    out[vm] = uv * (float(r["width"]) / wc, float(r["height"]) / hc)
    if np.isnan(out[np.unique(charts.faces)]).any():
        return None
    return np.clip(np.nan_to_num(out), 0.0, 1.0)


def _xatlas_pack(charts: Charts, width: int, height: int, margin: int, timeout: float,
                 floor: float = 0.0) -> tuple[Packed | None, list[str]]:
    """The xatlas pack (PACK_ATTEMPTS in turn), or None if every one failed
    or (with `floor`, texels per unit at full resolution) it cannot beat
    that density."""
    t0 = time.perf_counter()
    s = coarse_factor(charts, width, height, margin)
    wc, hc = width // s, height // s
    _, area = chart_sides(charts)
    # the charts alone (no padding, no gaps) would fill the texture at this
    # density; xatlas typically reaches 60-75 % of that area
    most = np.sqrt(wc * hc / max(float(area.sum()), 1e-300))
    base = {"width": wc, "height": hc, "padding": -(-margin // s), "max_density": most,
            "texels_per_unit": 0.8 * most, "tries": PACK_TRIES if floor > 0 else UNSEEDED_TRIES,
            "floor": floor / s}
    notes = []
    for attempt in PACK_ATTEMPTS:
        try:
            r = _run_pack(charts, {**base, **attempt}, timeout)
        except (RuntimeError, subprocess.TimeoutExpired) as exc:
            why = f"timed out after {timeout:g} s" if isinstance(
                exc, subprocess.TimeoutExpired) else str(exc)
            notes.append(f"xatlas pack {why} with {attempt or 'defaults'}")
            continue
        if int(r.get("fits", 1)) == 0:
            return None, notes  # below the floor: not a failure, nothing to retry
        uvs = _placed(charts, r, wc, hc)
        if uvs is not None:
            return Packed(uvs=uvs, texels_per_unit=float(r["texels_per_unit"]) * s,
                          utilization=float(r["utilization"]), coarse=s,
                          packs=int(r["packs"]), packer="xatlas",
                          seconds=time.perf_counter() - t0, notes=notes), notes
        notes.append(f"xatlas pack returned garbage with {attempt or 'defaults'}")
    return None, notes


def pack_charts(charts: Charts, width: int, height: int, margin: int,
                timeout: float = 300.0) -> Packed:
    """Place every chart in a width x height texture, charts at least
    2 * margin + 1 texels apart (chessboard distance between covered texels:
    each chart has its own `margin`-texel gutter).

    Two packers run and the denser wins (the larger texels per unit): one
    xatlas pack of every chart (skipped past XATLAS_MAX_CHARTS charts) and
    rows of chart boxes (``shelf_pack``).  Measured at 2048^2, margin 8: on
    the 102,400-triangle torus (76 charts) xatlas covers 51 % and the rows
    56 %; on chair_model.obj (5,787 charts) xatlas 2.4 % in 9 s, the rows
    8.0 % in 0.8 s.  A crashing xatlas pack costs only its own process.

    The rows go first and their density seeds xatlas' search
    (``_unwrap_worker.pack_main``): 1 pack where the rows win (the torus),
    4 instead of 6 elsewhere; xatlas must then beat the rows by 3 %
    (FLOOR_STEP).  Up to SMALL_MESH_FACES faces the unseeded search runs
    too."""
    t0 = time.perf_counter()
    notes = []
    used = margin
    # each chart takes at least (2 * margin + 1)^2 texels with its gutter
    while used > 0 and charts.n_charts * (2 * used + 2) ** 2 > width * height:
        used //= 2
    if used < margin:
        notes.append(f"the {charts.n_charts} charts cannot fit {width}x{height} with "
                     f"{margin}-texel gutters: packed with {used} (raise --resolution)")
    # the rows first (no native code, a fraction of a second): their density
    # seeds xatlas' search, which then only has to beat it
    uvs, density = shelf_pack(charts, width, height, used)
    filled = density ** 2 * float(chart_sides(charts)[1].sum()) / (width * height)
    best = Packed(uvs=uvs, texels_per_unit=density, utilization=filled, coarse=1,
                  packs=0, packer="shelf", seconds=0.0, notes=notes)
    if charts.n_charts <= XATLAS_MAX_CHARTS:
        # a small mesh's packs are cheap, and xatlas' fit is not monotone in
        # the density, so both searches run there and the denser wins: the
        # seeded one alone loses teapot.stl 3.3 points, the unseeded one
        # alone suzanne.ply 3.2
        small = charts.faces.shape[0] <= SMALL_MESH_FACES
        for floor in (0.0, density) if small else (density,):
            got, more = _xatlas_pack(charts, width, height, used, timeout, floor)
            notes += more
            if got is not None and got.texels_per_unit > best.texels_per_unit:
                got.notes = notes
                best = got
    best.seconds = time.perf_counter() - t0
    return best


def _shelf_layout(sides: np.ndarray, order: np.ndarray, density: float, width: int,
                  gap: float) -> tuple[np.ndarray, float]:
    """Rows of chart boxes, tallest first: ((C, 2) float64 texel offsets,
    the height used)."""
    at = np.zeros((sides.shape[0], 2))
    x = y = row = 0.0
    for c in order:
        w, h = sides[c] * density
        if x > 0 and x + w > width:
            x, y, row = 0.0, y + row + gap, 0.0
        at[c] = (x, y)
        x += w + gap
        row = max(row, h)
    return at, y + row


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
    vchart = np.zeros(charts.uvs.shape[0], np.int64)
    vchart[charts.faces.reshape(-1)] = np.repeat(charts.chart, 3)
    texel = at[vchart] + charts.uvs * lo
    return np.clip(texel / (width, height), 0.0, 1.0), lo


def shelf_pack_tiles(charts: Charts, density: float, width: int, height: int,
                     margin: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Rows of chart boxes at a fixed `density` (texels per unit), tallest
    first, spilling into a new width x height tile when a row would pass the
    tile's top (UDIM, baker/udim.py).  A chart never crosses a tile: each
    lies whole in the tile it starts in, its gutter too (boxes are
    2 * margin + 2 texels apart, as in ``shelf_pack``).

    Returns ((N, 2) float64 UVs in [0, 1) of the chart's own tile for
    charts.uvs' vertices, (C,) int64 tile index (0-based, in fill order) of
    each chart, the number of tiles).  Raises ValueError naming the largest
    chart if one does not fit a tile at this density."""
    sides, _ = chart_sides(charts)
    px = sides * density
    big = int(np.argmax(np.maximum(px[:, 0] / width, px[:, 1] / height)))
    if px[big, 0] > width or px[big, 1] > height:
        raise ValueError(f"chart {big} spans {px[big, 0]:.0f}x{px[big, 1]:.0f} texels at "
                         f"{density:g} texels per unit, more than a {width}x{height} tile")
    order = np.lexsort((np.arange(sides.shape[0]), -sides[:, 1]))
    gap = 2.0 * margin + 2.0
    at = np.zeros((sides.shape[0], 2))
    tile = np.zeros(sides.shape[0], np.int64)
    k, x, y, row = 0, 0.0, 0.0, 0.0
    for c in order:
        w, h = px[c]
        if x > 0 and x + w > width:
            x, y, row = 0.0, y + row + gap, 0.0
        if y > 0 and y + h > height:  # the row does not fit this tile: the next one
            k, x, y, row = k + 1, 0.0, 0.0, 0.0
        at[c], tile[c] = (x, y), k
        x += w + gap
        row = max(row, h)
    vchart = np.zeros(charts.uvs.shape[0], np.int64)
    vchart[charts.faces.reshape(-1)] = np.repeat(charts.chart, 3)
    texel = at[vchart] + charts.uvs * density
    # inset from the tile's far edges so a chart's UVs stay in [0, 1) of its
    # tile (u = 1 is the next tile's first column); 1e-6 is 1/1000 texel at 1024
    return np.clip(texel / (width, height), 0.0, 1.0 - 1e-6), tile, k + 1
