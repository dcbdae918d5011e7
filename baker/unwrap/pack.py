"""Pack every chart (baker/unwrap/charts.py) into one atlas for a resolution and
margin: the densest of the NumPy layouts (baker/unwrap/layouts.py: a skyline
and rows of chart boxes) and one xatlas pack of all charts together, in a
worker process (baker/unwrap/worker.py: ``DensitySearch``, ``pack_search``
and ``serve_main``'s pack commands are this module's other half; the
processes come from baker/unwrap/warm.py).

xatlas' packing cost grows with the atlas' area in texels, so charts that are
large against a texel are packed on a coarser grid (a factor s: W/s x H/s,
padding ceil(margin/s)) and the placement scaled up by s.  A chart then takes
at most s - 1 texels more room on each side than it needs, which is why s is
kept to a small fraction of the typical chart's size (``coarse_factor``).
The density is searched for: the largest texels-per-unit whose one atlas
fits, so meshes of thousands of small charts still fill the texture.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import warm
from .charts import Charts, _failure_text
from .layouts import (
    SKYLINE_STEP,
    chart_sides,
    charts_area,
    shelf_pack,
    skyline_lying,
    skyline_pack,
)
from .partition import xatlas_scale
from .warm import worker_cpus
from .worker import FLOOR_STEP, DensitySearch

# Alternatives tried in order when the pack crashes or answers garbage.
PACK_ATTEMPTS = ({}, {"rotate": False}, {"block_align": True, "rotate": False})
# Packs the density search may take (each one a full xatlas pack).  The
# search starts just above the shelf packer's density (see pack_charts), so
# it needs fewer than the 6 an unseeded bisection took.
PACK_TRIES = 4
UNSEEDED_TRIES = 6
# Past this many charts xatlas' pack is not tried: its random placement
# leaves much of the texture empty there (see pack_charts; cycloidal.ply's
# 1,451 charts at 1024²: 0.77x the skyline's density) and costs 0.1-0.2 s a
# pack.
XATLAS_MAX_CHARTS = 1000
# Past this share of the texture in the charts' gutters alone (each chart a
# point: ``gutter_for``) the gutter is halved, with a note: the charts would
# get less room than their gutters (chair_model.obj's 2,464 charts at 1024²,
# margin 8: 2.1 % of the texture covered, 15.0 % at a 4-texel gutter).
GUTTER_SHARE = 0.5
# The coarse atlas of xatlas' pack stays at least this many texels a side,
# or half the texture's (``coarse_factor``).
COARSE_SIDE = 1024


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
    packer: str  # "xatlas", "skyline" or "shelf"
    seconds: float
    notes: list[str]


def coarse_factor(charts: Charts, width: int, height: int, margin: int) -> int:
    """The grid factor s (a power of two) to pack at: the coarse atlas stays
    >= COARSE_SIDE a side, or half the texture's side where that is
    smaller, its padding >= 1 texel, and the area-weighted median chart
    spans >= 32 coarse texels (the rounding waste stays a few %).  So a
    texture of at most 2048 a side is packed at half its side: xatlas'
    search there costs a third of the full grid's (0.41 s against 0.14 s
    for demosthenes-low-res.obj's 138 charts at 1024²) for 0-3 % less
    density (measured: docs/unwrap.md, Measurements)."""
    sides, area = chart_sides(charts)
    total = float(area.sum()) or 1.0
    density = np.sqrt(0.5 * width * height / total)  # a rough texels per unit
    span = np.sqrt(area) * density
    order = np.argsort(span, kind="stable")
    k = np.searchsorted(np.cumsum(area[order]), 0.5 * total)
    median = float(span[order][min(int(k), span.size - 1)])
    s, side = 1, max(width, height)
    while (2 * s <= max(margin, 1) and side / (2 * s) >= min(COARSE_SIDE, side / 2)
           and median / (2 * s) >= 32):
        s *= 2
    return s


def _write_pack_input(charts: Charts, opts: dict, path: str) -> None:
    np.savez(path, uvs=charts.uvs.astype(np.float32), faces=charts.faces.astype(np.uint32),
             chart=charts.chart.astype(np.uint32), **{f"opt_{k}": v for k, v in opts.items()})


class _Running:
    """The workers of the per-seed searches, taken from the warm pool
    (baker/unwrap/warm.py), so that an interrupted pack (Ctrl-C) kills them
    at once and takes no more."""

    def __init__(self):
        self.workers: list = []
        self.stopped = False
        self.lock = threading.Lock()

    def take(self, cpu: int | None):
        with self.lock:
            if self.stopped:
                raise RuntimeError("stopped")
            w = warm.take(cpu)
            self.workers.append(w)
            return w

    def give(self, w) -> None:
        """A worker done with: back to the pool (warm.give ends it if it
        died or was killed)."""
        with self.lock:
            if w in self.workers:
                self.workers.remove(w)
        warm.give(w)

    def stop(self) -> None:
        with self.lock:
            self.stopped = True
            for w in self.workers:
                w.kill()


def _run_pack(charts: Charts, opts: dict, timeout: float, cpu: int | None = None,
              running: _Running | None = None) -> dict:
    """One density search (worker.pack_search) on a worker kept to `cpu`:
    its answer.  RuntimeError if it failed or its worker died,
    subprocess.TimeoutExpired past `timeout` seconds."""
    running = running or _Running()
    with tempfile.TemporaryDirectory(prefix="baker-pack-") as tmp:
        src, dst = os.path.join(tmp, "in.npz"), os.path.join(tmp, "out.npz")
        _write_pack_input(charts, opts, src)
        w = running.take(cpu)
        try:
            line = w.ask(f"pack {src} {dst}\n", timeout)
        except BaseException:  # interrupted
            w.kill()
            running.give(w)
            raise
        answer = line.split(maxsplit=2)
        answered = answer[:1] == ["packed"] and len(answer) >= 2
        if not answered:
            w.kill()  # died, timed out or answered garbage: never reused
        running.give(w)
        if w.timed_out:
            raise subprocess.TimeoutExpired("xatlas pack", timeout)
        if not answered:
            if line:
                raise RuntimeError(f"answered {line.strip()[:80]!r}")
            rc, err = w.end()
            raise RuntimeError(_failure_text(rc, err.encode(), timeout))
        if answer[1] != "0":
            raise RuntimeError(f"failed (exit status {answer[1]}: {answer[2][:160]})"
                               if len(answer) > 2 else f"failed (exit status {answer[1]})")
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
    if np.isnan(out[charts.faces.reshape(-1)]).any():
        return None
    return np.clip(np.nan_to_num(out), 0.0, 1.0)


def _pack_options(charts: Charts, width: int, height: int, margin: int) -> tuple[int, dict]:
    """(s, the options of an xatlas pack of `charts` on the grid coarser by
    s): atlas size, padding and the density the charts alone would fill it
    at (``max_density``)."""
    s = coarse_factor(charts, width, height, margin)
    wc, hc = width // s, height // s
    _, area = chart_sides(charts)
    # the charts alone (no padding, no gaps) would fill the texture at this
    # density; xatlas typically reaches 60-75 % of that area
    most = np.sqrt(wc * hc / max(float(area.sum()), 1e-300))
    return s, {"width": wc, "height": hc, "padding": -(-margin // s), "max_density": most}


def _xatlas_pack(charts: Charts, width: int, height: int, margin: int, timeout: float,
                 floor: float = 0.0, cpu: int | None = None,
                 running: _Running | None = None) -> tuple[Packed | None, list[str]]:
    """The xatlas pack (PACK_ATTEMPTS in turn, its worker kept to `cpu` and
    started through `running`), or None if every one failed or (with
    `floor`, texels per unit at full resolution) it cannot beat that
    density."""
    t0 = time.perf_counter()
    s, base = _pack_options(charts, width, height, margin)
    wc, hc = base["width"], base["height"]
    base.update(texels_per_unit=0.8 * base["max_density"],
                tries=PACK_TRIES if floor > 0 else UNSEEDED_TRIES, floor=floor / s)
    notes = []
    for attempt in PACK_ATTEMPTS:
        try:
            r = _run_pack(charts, {**base, **attempt}, timeout, cpu, running)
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


def xatlas_pack_at(charts: Charts, density: float, margin: int, side_hint: int,
                   timeout: float, running: _Running | None = None
                   ) -> tuple[int, Packed] | None:
    """One xatlas pack of every chart at `density` texels per unit, xatlas
    sizing its one atlas itself (``--texel-density``: baker/unwrap/density.py):
    (the square side that holds that atlas, the pack), or None if it fails.
    Packed on the grid coarser by s (``coarse_factor`` at `side_hint`, the
    side the skyline needs) as pack_charts does; the side is not rounded
    (the caller rounds it to its step).  `running`: what starts its worker (so that an interrupted
    caller can stop it)."""
    t0 = time.perf_counter()
    k = xatlas_scale(np.sqrt(charts_area(charts)))  # exact: a power of two (pack_charts)
    if k != 1.0:
        charts = dataclasses.replace(charts, uvs=charts.uvs * k, skyline=None)
    s = coarse_factor(charts, side_hint, side_hint, margin)
    d = density / (s * k)
    opts = {"width": 1 << 30, "height": 1 << 30, "auto_size": 1,
            "padding": -(-margin // s), "max_density": d, "texels_per_unit": d,
            "tries": 1, "floor": d / FLOOR_STEP}  # one pack, at d (worker.DensitySearch)
    try:
        r = _run_pack(charts, opts, timeout, running=running)
    except (RuntimeError, subprocess.TimeoutExpired):
        return None
    if int(r.get("fits", 1)) == 0 or float(r["texels_per_unit"]) != d:
        return None
    side = s * max(int(r["width"]), int(r["height"]))
    uvs = _placed(charts, r, side // s, side // s)
    if uvs is None:
        return None
    return side, Packed(uvs=uvs, texels_per_unit=d * s * k, utilization=float(r["utilization"]),
                        coarse=s, packs=1, packer="xatlas", seconds=time.perf_counter() - t0,
                        notes=[])


class _JointSearch:
    """xatlas' searches seeded from both NumPy packers' densities, on two
    pack workers (``worker.serve_main``'s pack-at) that pack side by
    side: each round packs every search's next density and, on a worker
    left free (a search already over: a seeded search whose first pack
    misses ends there), a density a search will want next whichever way its
    current pack goes.  The answers are those of the searches run one
    pack after another: each is the ``DensitySearch`` a per-seed search
    (``worker.pack_search``) runs with that floor, and a guessed pack only
    saves a round when the guess is right.

    The workers (warm from the charting, or started: Python, NumPy, xatlas,
    ~0.15 s) load the charts while the NumPy packers run.  Any worker failure ends the search
    (``run`` returns None with a note) and the caller falls back to the
    per-seed searches, which retry with PACK_ATTEMPTS."""

    def __init__(self, charts: Charts, width: int, height: int, margin: int, timeout: float):
        self.charts, self.width, self.height, self.timeout = charts, width, height, timeout
        self.s, self.opts = _pack_options(charts, width, height, margin)
        self.tmp = tempfile.TemporaryDirectory(prefix="baker-pack-")
        self.src = os.path.join(self.tmp.name, "in.npz")
        _write_pack_input(charts, self.opts, self.src)
        # a failure here only sends the caller to the per-seed searches,
        # whose notes say what went wrong
        self.workers: list = []
        self.loaded, self.packs, self.failed = False, 0, False
        try:
            for cpu in worker_cpus(2):
                self.workers.append(warm.take(cpu))
        except BaseException:
            self.close(kill=True)
            raise

    def _send_all(self, lines: list[str]) -> None:
        if not self.loaded:
            lines = [f"pack-load {self.src}\n{line}" for line in lines]
            for w in self.workers[len(lines):]:  # idle this round: loads meanwhile
                w.send(f"pack-load {self.src}\n")
            self.loaded = True
        for w, line in zip(self.workers, lines, strict=False):
            w.send(line)

    def _round(self, densities: list[float]) -> dict[float, tuple[bool, str]]:
        """Pack at each density (at most one per worker) side by side:
        {density: (whether it fit, the path of its atlas)}."""
        paths = [os.path.join(self.tmp.name, f"{self.packs + k}.npz")
                 for k in range(len(densities))]
        self.packs += len(densities)
        self._send_all([f"pack-at {d!r} {p}\n" for d, p in zip(densities, paths, strict=True)])
        killers = [threading.Timer(self.timeout, w.kill) for w in self.workers]
        for k in killers:
            k.start()
        try:
            answers = [w.proc.stdout.readline().split() for w in self.workers[:len(densities)]]
        finally:
            for k in killers:
                k.cancel()
        if any(a[:1] != ["fit"] or len(a) != 2 for a in answers):
            raise RuntimeError("a pack worker died")
        return {d: (a[1] == "1", p) for d, a, p in zip(densities, answers, paths, strict=True)}

    def run(self, seeds: list[float]) -> tuple[Packed | None, list[str]]:
        """The first densest answer of the searches from `seeds` (texels per
        unit at full resolution, in this order), or None if none fits."""
        t0 = time.perf_counter()
        s = self.s
        searches = [DensitySearch(float(self.opts["max_density"]), f / s, tries=PACK_TRIES)
                    for f in seeds]
        done: dict[float, tuple[bool, str]] = {}
        try:
            while True:
                for search in searches:  # the answers already packed
                    while search.density is not None and search.density in done:
                        search.record(*done[search.density])
                wanted = list(dict.fromkeys(x.density for x in searches if x.density is not None))
                if not wanted:
                    break
                # a free worker packs a density a search may want next
                guesses = [x.after(fits) for x in searches for fits in (False, True)]
                for d in guesses:
                    if len(wanted) < len(self.workers) and d is not None and d not in done \
                            and d not in wanted:
                        wanted.append(d)
                done.update(self._round(wanted))
        except (RuntimeError, OSError, ValueError) as exc:
            self.failed = True
            return None, [f"xatlas joint pack search: {exc}; searched per seed instead"]
        best = None
        for search in searches:
            if search.best and (best is None or search.lo > best.lo):
                best = search
        if best is None:
            return None, []
        with np.load(best.best) as z:
            r = {k: z[k] for k in z.files}
        uvs = _placed(self.charts, r, int(self.opts["width"]), int(self.opts["height"]))
        if uvs is None:
            return None, ["xatlas joint pack search returned garbage; searched per seed instead"]
        return Packed(uvs=uvs, texels_per_unit=best.lo * s, utilization=float(r["utilization"]),
                      coarse=s, packs=self.packs, packer="xatlas",
                      seconds=time.perf_counter() - t0, notes=[]), []

    def close(self, kill: bool = False) -> None:
        """Give the workers back to the pool, or kill them (`kill`: the
        search was interrupted or failed: what they hold is unknown)."""
        for w in self.workers:
            if kill or self.failed:
                w.kill()
            warm.give(w)
        self.workers = []
        self.tmp.cleanup()


def pack_charts(charts: Charts, width: int, height: int, margin: int,
                timeout: float = 300.0, xatlas: bool = True) -> Packed:
    """Place every chart in a width x height texture, charts at least
    2 * margin + 1 texels apart (chessboard distance between covered texels:
    each chart has its own `margin`-texel gutter).

    Three packers run and the densest wins (the largest texels per unit):
    a skyline of chart boxes (``skyline_pack``), rows of chart boxes
    (``shelf_pack``) and one xatlas pack of every chart (skipped past
    XATLAS_MAX_CHARTS charts).  No packer wins everywhere: xatlas places
    charts by their shape and wins on a few hundred charts of real shape;
    the box packers beat it on a few large charts and on thousands of
    slivers, where xatlas is also slow (measured: docs/unwrap.md,
    Measurements).  A crashing xatlas pack costs only its own process.

    The NumPy packers go first and their density seeds xatlas' search
    (``worker.pack_search``): 1 pack where they win,
    4 instead of 6 elsewhere; xatlas must then beat them by 3 %
    (FLOOR_STEP).  Charts far from unit scale are packed scaled by a power of two
    (partition.xatlas_scale: exact, so the NumPy packers' answers do not
    change, and xatlas' epsilons hold) and their density scaled back.
    With `xatlas` False only the NumPy packers run: charts by projection
    (baker/unwrap/project.py), turned to their smallest boxes, are packed
    as boxes, and xatlas' shape pack would cost more than their charting
    (13 CPU-s on the 1.3M-face icosphere's 74 charts; on a mesh of 17k
    faces its workers' start and search cost 0.3-0.5 s of a 0.75 s bake
    for 4 % more density)."""
    scale = xatlas_scale(np.sqrt(charts_area(charts)))
    if scale != 1.0:
        packed = pack_charts(dataclasses.replace(charts, uvs=charts.uvs * scale, skyline=None),
                             width, height, margin, timeout, xatlas)
        packed.texels_per_unit *= scale
        return packed
    t0 = time.perf_counter()
    notes = []
    used = gutter_for(charts.n_charts, width, height, margin)
    if used < margin:
        notes.append(f"the {charts.n_charts} charts' {margin}-texel gutters would take over "
                     f"half of {width}x{height}: packed with {used} (raise --resolution)")
    # one chart: its box is all there is to place, and xatlas turns charts
    # by 90 degrees only, so its shape pack fills no more than the box (the
    # bundled plane: 512.0 texels a unit against the skyline's 511.9999995)
    # and costs its searches (0.18 s of the plane's 0.7 s bake)
    xatlas = xatlas and 1 < charts.n_charts <= XATLAS_MAX_CHARTS
    # one search from both seeds on two workers, which start while the
    # NumPy packers run (a small mesh's unseeded search besides gained at
    # most 0.9 % of density, on 2 of 16 packs, for up to 5x the time:
    # measured, docs/unwrap.md, Measurements)
    joint = None
    if xatlas:
        try:
            joint = _JointSearch(charts, width, height, used, timeout)
        except OSError as exc:  # no process to start: the per-seed searches try again
            notes.append(f"xatlas joint pack search: {exc}; searched per seed instead")
    try:
        # the NumPy packers first (no native code, a fraction of a second): the
        # denser one's density seeds xatlas' search, which then only has to beat it
        best, rows, lying = _numpy_pack(charts, width, height, used, notes)
        # seeded from the skyline's density and from the rows', since
        # neither start wins everywhere: xatlas' fit is not monotone in the
        # density, so the higher seed's search can miss at its first pack or
        # stop below what the lower seed's climbs to, and on other meshes it
        # goes further (measured: docs/unwrap.md, Measurements); the
        # skyline's seed is its layout of the charts as they lie, even where
        # it keeps them turned: from the turned layout's higher density
        # xatlas' search ends lower on some meshes (teapot.stl at 1024²: 6.1 %
        # fewer covered texels)
        seeds = sorted({lying, rows} - {0.0}, reverse=True)
        if joint is not None and seeds:
            got, more = joint.run(seeds)
            notes += more
            if got is not None and got.texels_per_unit > best.texels_per_unit:
                got.notes = notes
                best = got
            xatlas = bool(more)  # the joint search failed: per seed instead
    except BaseException:
        if joint is not None:  # interrupted (Ctrl-C): no pack is waited for
            joint.close(kill=True)
            joint = None
        raise
    finally:
        if joint is not None:
            joint.close()
    if xatlas:
        floors = seeds or [0.0]  # 0: unseeded
        # each search is its own worker process, so they run side by side
        # (the answers do not depend on it: each search is deterministic,
        # and they are compared in this fixed order)
        running = _Running()
        with ThreadPoolExecutor(len(floors)) as pool:
            try:  # (an interrupt may land while the searches are still being submitted)
                futures = [pool.submit(_xatlas_pack, charts, width, height, used, timeout, f,
                                       cpu, running)
                           for f, cpu in zip(floors, worker_cpus(len(floors)), strict=True)]
                answers = [f.result() for f in futures]
            except BaseException:  # interrupted: the searches' workers killed, none started
                running.stop()
                raise
        for got, more in answers:
            notes += more
            if got is not None and got.texels_per_unit > best.texels_per_unit:
                got.notes = notes
                best = got
    best.seconds = time.perf_counter() - t0
    # each search retries the same options: a failure they all met is said once
    best.notes = list(dict.fromkeys(best.notes))
    return best


def gutter_for(n_charts: int, width: int, height: int, margin: int) -> int:
    """The gutter pack_charts packs `n_charts` charts with: `margin`, halved
    until every chart's (2 * gutter + 2)^2 texels take at most
    GUTTER_SHARE of width x height (each chart takes at least
    (2 * gutter + 1)^2 texels with its gutter)."""
    used = margin
    while used > 0 and n_charts * (2 * used + 2) ** 2 > GUTTER_SHARE * width * height:
        used //= 2
    return used


def _numpy_pack(charts: Charts, width: int, height: int, margin: int,
                notes: list[str]) -> tuple[Packed, float, float]:
    """The denser of the rows (``shelf_pack``) and the skyline
    (``skyline_pack``), the rows' density, and the denser of the rows and
    the skyline of the charts as they lie (``skyline_lying``).  The skyline wins on every
    shared mesh of more than a few charts, since small charts fill the steps
    big ones leave; the rows by a fraction of a percent on some of a few
    (measured: docs/unwrap.md, Measurements)."""
    area = charts_area(charts)
    best, rows = None, 0.0
    for name, packer in (("shelf", shelf_pack), ("skyline", skyline_pack)):
        uvs, density = packer(charts, width, height, margin)
        rows = density if name == "shelf" else rows
        # the skyline must beat the rows by more than its search's 0.2 %
        # precision: below that the two differ by texel rounding only, and
        # a skyline a hair denser can cover less
        # (measured: docs/unwrap.md, Measurements)
        if best is None or density > SKYLINE_STEP * best.texels_per_unit:
            best = Packed(uvs=uvs, texels_per_unit=density,
                          utilization=density ** 2 * area / (width * height), coarse=1,
                          packs=0, packer=name, seconds=0.0, notes=notes)
    lying = skyline_lying(charts, width, height, margin)
    return best, rows, (lying if lying > SKYLINE_STEP * rows else rows)
