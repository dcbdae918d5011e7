"""Runs one xatlas unwrap in its own process (see baker/unwrap/atlas.py).

xatlas is native code that can abort or crash on some inputs; running it
here means a crash costs this process only.  Usage (internal):

``python -m baker.unwrap.worker IN.npz OUT.npz``
    one whole-mesh unwrap (chart + pack), see ``unwrap.unwrap``;
``python -m baker.unwrap.worker --serve``
    charts pieces and packs charts as stdin asks (``serve_main``), for as
    long as its parent keeps it (baker/unwrap/warm.py).

``--cpu K`` first keeps the process (and xatlas' threads) to CPU K
(``warm.worker_cpus``).
"""

import copy
import os
import signal
import sys
import time


def _die_with_parent() -> None:
    """A killed bake (or batch worker) takes its unwrap with it. Run with -m,
    baker.lifeline is the package's; run by path, lifeline.py (it imports no
    package module) is loaded alone from its file, so the worker starts without
    the package's __init__ and the pipeline it imports."""
    if __package__:
        from ..lifeline import die_with_parent
    else:
        import importlib.util

        path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                            "lifeline.py")
        spec = importlib.util.spec_from_file_location("lifeline", path)
        lifeline = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(lifeline)
        die_with_parent = lifeline.die_with_parent
    die_with_parent()


if __name__ == "__main__":
    # armed before NumPy and xatlas load (seconds on a loaded machine): a
    # bake killed while its worker starts takes the worker along at once
    _die_with_parent()

import numpy as np  # noqa: E402

# Run as a script by path (not ``-m baker...``) so that a worker imports only
# NumPy and xatlas: the package's __init__ (the whole bake) costs ~0.4 s a start.
UNASSIGNED = 0xFFFFFFFF  # xatlas' chart index of a face it left out of every chart


def isometric(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3, 2) float64: every triangle flat with its true edge lengths.
    positions (V, 3) float64, faces (F, 3) int64."""
    p = positions[faces]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    l1 = np.maximum(np.linalg.norm(e1, axis=1), 1e-300)
    out = np.zeros((faces.shape[0], 3, 2))
    out[:, 1, 0] = l1
    out[:, 2, 0] = (e1 * e2).sum(axis=1) / l1
    out[:, 2, 1] = np.linalg.norm(np.cross(e1, e2), axis=1) / l1
    return out


def _jittered(positions: np.ndarray, jitter: float) -> np.ndarray:
    """A copy moved by up to `jitter` of the extent, from a fixed seed.

    xatlas-python 0.0.11 segfaults in PackCharts on very regular meshes
    (icosphere(6)); a tiny deterministic perturbation of the copy xatlas sees
    avoids it.  The bake keeps the real positions (via vmapping)."""
    if jitter <= 0:
        return positions
    extent = float(np.ptp(positions, axis=0).max()) or 1.0
    rng = np.random.default_rng(0)
    return positions + rng.uniform(-1.0, 1.0, positions.shape) * jitter * extent


def chart_options(opts: dict):
    import xatlas

    chart = xatlas.ChartOptions()
    for k in ("max_iterations", "max_cost", "normal_deviation_weight"):
        if k in opts:
            setattr(chart, k, opts[k])
    return chart


# The pieces' own pack (discarded: only the charts are kept) runs at this
# resolution, with an explicit density so that xatlas scales a chart larger
# than the atlas down instead of opening page after page (at a tiny
# resolution without it, a piece of a scan may never return).  A small
# atlas makes the discarded pack cheaper (measured: docs/unwrap.md,
# Measurements); the per-axis stretch xatlas applies to every chart
# at packing is undone afterwards (``unstretch``), so tiny charts keep their
# shape at any resolution.
PIECE_PACK_RESOLUTION = 64


def unstretch(uvs: np.ndarray, faces: np.ndarray, chart: np.ndarray,
              positions: np.ndarray) -> np.ndarray:
    """Undo the per-axis stretch xatlas' pack gives each chart.

    xatlas rounds a chart's extents up to whole texels by stretching it
    along u and v apart (``width = ceil(extents.x)``; a 0.3-texel chart
    becomes 1 texel wide), then places it (maybe turned by 90 degrees, which
    keeps the stretch along the output axes).  A stretch (sx, sy) of a
    conformal chart scales the columns of its UV -> 3D Jacobian by 1 / sx and
    1 / sy, so sx / sy is recovered as the ratio of the columns' area-weighted
    norms, kept within what the rounding can have done (a chart w texels
    wide after rounding was more than w - 1 wide before: sx < w / (w - 1)).

    uvs (N, 2) float64 texels, faces (F, 3) int64 into uvs, chart (F,) int64
    (faces outside every chart: any value < 0), positions (N, 3) float64 per
    uv vertex.  Returns (N, 2) float64, each chart scaled by (1/sqrt(r),
    sqrt(r)) about its lower-left corner (its area kept; the caller rescales
    areas anyway)."""
    kept = chart >= 0
    f, c = faces[kept], chart[kept]
    if not c.size:
        return uvs
    n = int(c.max()) + 1
    t, p = uvs[f], positions[f]
    du, dv = t[:, 1:, 0] - t[:, :1, 0], t[:, 1:, 1] - t[:, :1, 1]  # (F, 2) each
    det = du[:, 0] * dv[:, 1] - du[:, 1] * dv[:, 0]
    ok = np.abs(det) > 0
    inv = 1.0 / np.where(ok, det, 1.0)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    # J = [e1 e2] @ inverse([[du1, du2], [dv1, dv2]]): its u and v columns
    ju = (e1 * dv[:, 1:] - e2 * dv[:, :1]) * inv[:, None]
    jv = (e2 * du[:, :1] - e1 * du[:, 1:]) * inv[:, None]
    w = np.where(ok, 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1), 0.0)
    su = np.bincount(c, w * (ju * ju).sum(axis=1), n)
    sv = np.bincount(c, w * (jv * jv).sum(axis=1), n)
    # r = sx / sy: |Ju| = 1 / sx and |Jv| = 1 / sy for a stretched isometry
    r = np.sqrt(np.where((su > 0) & (sv > 0), sv / np.where(su > 0, su, 1.0), 1.0))
    vchart = np.full(uvs.shape[0], -1, np.int64)
    vchart[f.reshape(-1)] = np.repeat(c, 3)
    lo, hi = np.full((n, 2), np.inf), np.full((n, 2), -np.inf)
    sel = vchart >= 0
    np.minimum.at(lo, vchart[sel], uvs[sel])
    np.maximum.at(hi, vchart[sel], uvs[sel])
    ext = np.rint(hi - lo)
    most = np.where(ext >= 2, ext / np.maximum(ext - 1, 1), np.inf)  # (n, 2)
    r = np.clip(r, 1.0 / most[:, 1], most[:, 0])
    out = uvs.copy()
    g = vchart[sel]
    scale = np.stack([1.0 / np.sqrt(r), np.sqrt(r)], axis=1)
    out[sel] = lo[g] + (uvs[sel] - lo[g]) * scale[g]
    return out


def chart_one(positions: np.ndarray, faces: np.ndarray, normals: np.ndarray,
              opts: dict) -> dict:
    """Chart one piece: xatlas' charts with their own UVs, unpacked.

    positions (V, 3) float64 (centred by the caller), faces (F, 3) uint32,
    normals (V, 3) float32.  Returns uvs (N, 2) float64 in xatlas texels
    (each chart is rescaled to its 3D area by the caller), faces (F, 3)
    int64 into uvs in input face order, vmapping (N,) int64 into positions,
    chart (F,) int64 chart of each face, numbered from 0 within the piece.
    """
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(_jittered(positions, float(opts.get("jitter", 0.0))).astype(np.float32),
                   faces, normals=normals)
    pack = xatlas.PackOptions()
    # only the charts are kept (the real pack comes later, of every piece
    # together), so this pack is cheap: no padding, a small atlas
    side = int(opts.get("piece_resolution", PIECE_PACK_RESOLUTION))
    pack.resolution = side
    tri = positions[faces.astype(np.int64)]
    area = 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                      axis=1).sum())
    if area > 0:
        # xatlas' own estimate for this side (75 % utilization), given
        # explicitly so that it also caps each chart at the side
        pack.texels_per_unit = float(np.sqrt(0.75 * side * side / area))
    pack.padding = 0
    pack.blockAlign = bool(opts.get("block_align", False))
    atlas.generate(chart_options(opts), pack)
    vmapping, indices, uvs = atlas[0]
    indices = np.asarray(indices, np.int64).reshape(-1, 3)
    vatlas, vchart = atlas.get_mesh_vertex_assignment(0)
    uvs = np.asarray(uvs, np.float64) * (atlas.width, atlas.height)
    vmapping = np.asarray(vmapping, np.int64)
    chart = np.asarray(vchart, np.int64)[indices[:, 0]]
    left = np.flatnonzero(chart == UNASSIGNED)
    # chart indices restart in each atlas when the charts spill over several
    kept = chart != UNASSIGNED
    pair = np.asarray(vatlas, np.int64)[indices[:, 0]] * (1 << 32) + chart
    chart[kept] = np.unique(pair[kept], return_inverse=True)[1]
    if not opts.get("keep_stretch", False):
        chart[~kept] = -1
        uvs = unstretch(uvs, indices, chart, positions[vmapping])
    if left.size:
        # faces xatlas skipped (degenerate in float32, duplicates) still
        # need texels: each becomes a chart of their own, laid flat
        corners = vmapping[indices[left]]
        indices[left] = uvs.shape[0] + np.arange(3 * left.size).reshape(-1, 3)
        uvs = np.concatenate([uvs, isometric(positions, corners).reshape(-1, 2)])
        vmapping = np.concatenate([vmapping, corners.reshape(-1)])
        kept = chart[chart != UNASSIGNED]
        kept = kept[kept >= 0]
        chart[left] = (int(kept.max()) + 1 if kept.size else 0) + np.arange(left.size)
    return {"uvs": uvs, "faces": indices, "vmapping": vmapping, "chart": chart}


def _load_pieces(src: str) -> dict:
    """The pieces of IN.npz (see ``charts._write_input``) and their options."""
    with np.load(src) as data:
        d = {k: data[k] for k in data.files}
    d["opts"] = {k[4:]: d[k].item() for k in list(d) if k.startswith("opt_")}
    # fault injection for tests: these pieces crash (as xatlas can)
    d["crash"] = {int(p) for p in str(d["opts"].pop("fail_pieces", "")).split(",") if p}
    d["index"] = {int(p): k for k, p in enumerate(d["piece_ids"])}
    return d


def _chart_piece(d: dict, pid: int, outdir: str) -> float:
    """Chart piece `pid` of loaded pieces `d` into outdir/piece_<pid>.npz;
    returns the seconds it took."""
    k = d["index"][pid]
    v0, v1 = d["vert_offsets"][k], d["vert_offsets"][k + 1]
    f0, f1 = d["face_offsets"][k], d["face_offsets"][k + 1]
    t0 = time.monotonic()
    # the default SIGALRM action ends the process even inside native code
    signal.setitimer(signal.ITIMER_REAL, float(d["budgets"][k]))
    if pid in d["crash"]:
        os.kill(os.getpid(), signal.SIGSEGV)
    result = chart_one(d["positions"][v0:v1], d["faces"][f0:f1], d["normals"][v0:v1], d["opts"])
    signal.setitimer(signal.ITIMER_REAL, 0.0)
    tmp = os.path.join(outdir, f"piece_{pid}.tmp.npz")
    np.savez(tmp, **result)
    os.replace(tmp, os.path.join(outdir, f"piece_{pid}.npz"))
    return time.monotonic() - t0


# An idle worker (told ``reset``: baker/unwrap/warm.py keeps it for its
# next use) that hears nothing for this long ends itself (SIGALRM's default
# action), so a long-lived parent's idle workers do not outlive their use.
IDLE_EXIT_SECONDS = 60.0


def serve_main() -> int:
    """Chart and pack as stdin asks, one command a line, until the end of
    stdin:

    ``cpu K`` / ``cpu -``
        keep to CPU K (xatlas' threads, started per atlas, inherit it), or
        to every CPU this process started with (``warm.worker_cpus``);
    ``load IN.npz``, then ``<id>`` a line
        chart piece <id> of IN (``charts._write_input``) into
        ``piece_<id>.npz`` next to IN, answered ``done <id> <seconds>``; a
        piece that runs past its budget ends this process by SIGALRM, so the
        parent knows which piece it was (the one it asked for last);
    ``pack IN.npz OUT.npz``
        one density search (``pack_search``), answered ``packed 0`` or
        ``packed <status> <why>``;
    ``pack-load IN.npz``, then ``pack-at <density> <OUT.npz>`` a line
        one pack at that density, saved to OUT when it fits, answered
        ``fit 1`` or ``fit 0`` (``pack._JointSearch``);
    ``reset`` / ``reset <seconds>``
        drop what was loaded: idle now, and ended after IDLE_EXIT_SECONDS
        (or <seconds>) without another command."""
    everywhere = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    d, outdir, pack_data, pack_opts, packs = None, "", {}, {}, 0
    for line in sys.stdin:
        signal.setitimer(signal.ITIMER_REAL, 0.0)  # not idle: see "reset"
        word = line.split()
        if not word:
            continue
        cmd = word[0]
        if cmd == "cpu":
            if everywhere is not None:
                os.sched_setaffinity(0, everywhere if word[1] == "-" else {int(word[1])})
        elif cmd == "load":
            d, outdir = _load_pieces(word[1]), os.path.dirname(word[1])
        elif cmd == "reset":
            d, pack_data, pack_opts, packs = None, {}, {}, 0
            idle = float(word[1]) if len(word) > 1 else IDLE_EXIT_SECONDS
            signal.setitimer(signal.ITIMER_REAL, idle)
        elif cmd == "pack":
            why = pack_search(word[1], word[2])
            print("packed 0" if why is None else f"packed 3 {why}", flush=True)
        elif cmd == "pack-load":
            pack_data, pack_opts = _load_pack_input(word[1])
            packs = 0
        elif cmd == "pack-at":
            density, dst = float(word[1]), word[2]
            atlas = _pack_once(pack_data, pack_opts, density)
            packs += 1
            fits = _fits(atlas, pack_opts)
            if fits:
                np.savez(dst, fits=1, **_snapshot(atlas, density, packs))
            print(f"fit {int(fits)}", flush=True)
        else:
            pid = int(cmd)
            seconds = _chart_piece(d, pid, outdir)
            print(f"done {pid} {seconds:.6f}", flush=True)
    return 0


# How far above the other packer's density the seeded search starts: less
# and xatlas 'wins' by noise; more and a real gain of a few % is missed.
FLOOR_STEP = 1.03
# The seeded search then steps up by this factor until a pack fails, and
# bisects.  Where xatlas beats the floor it does so by a few %, so a
# bracket of 6 % closes within the search's few packs, where bisecting from
# the floor up to the charts-only density spends them far too high
# (measured: docs/unwrap.md, Measurements).
FLOOR_GROW = 1.06


def _pack_once(data, opts: dict, texels_per_unit: float):
    import xatlas

    # a fresh atlas each time: a second generate() of a UV-mesh atlas in
    # xatlas-python 0.0.11 loops on failed asserts
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(data["uvs"], data["faces"], data["chart"].reshape(-1, 1))
    pack = xatlas.PackOptions()
    pack.padding = int(opts["padding"])
    pack.resolution = int(opts["resolution"])  # 0: one atlas, as large as it takes
    pack.texels_per_unit = float(texels_per_unit)
    pack.bilinear = False  # the padding alone keeps charts 2 * padding + 1 apart
    pack.blockAlign = bool(opts.get("block_align", False))
    pack.rotate_charts = bool(opts.get("rotate", True))
    pack.bruteForce = bool(opts.get("brute_force", False))
    atlas.generate(xatlas.ChartOptions(), pack)
    return atlas


def _snapshot(atlas, density: float, packs: int) -> dict:
    vmapping, indices, uvs = atlas[0]
    return {"vmapping": np.asarray(vmapping, np.int64),
            "faces": np.asarray(indices, np.int64).reshape(-1, 3),
            "uvs": np.asarray(uvs, np.float64), "width": atlas.width,
            "height": atlas.height, "chart_count": atlas.chart_count,
            "utilization": float(atlas.get_utilization(0)), "texels_per_unit": density,
            "packs": packs}


def _load_pack_input(src: str) -> tuple[dict, dict]:
    """The charts and options of a pack input (see ``pack._run_pack``)."""
    data = {k: v for k, v in np.load(src).items()}  # read once, packed several times
    opts = {k[4:]: data[k].item() for k in data if k.startswith("opt_")}
    width, height = int(opts["width"]), int(opts["height"])
    # auto_size: at a fixed density, xatlas sizes the one atlas itself
    square = width == height and not opts.get("auto_size")
    opts["resolution"] = width if square else 0
    return data, opts


def _fits(atlas, opts: dict) -> bool:
    """One atlas holding every chart within width x height."""
    return (atlas.atlas_count == 1 and atlas.width <= int(opts["width"])
            and atlas.height <= int(opts["height"]))


class DensitySearch:
    """The density search of one xatlas pack series, step by step: the
    density to pack next (None once over), told after each pack whether it
    fit.  Log-scale bisection of the largest density whose one atlas fits,
    at most `tries` packs once one fits; never above `most` (the charts'
    area alone would fill the texture).

    Unseeded, it starts at `start`, divides by 1.6 while nothing fits (up to
    16 packs past `tries`), then bisects.  Seeded with `floor` (a density
    another packer already reached), it starts FLOOR_STEP above it, is over
    when that first pack does not fit, and steps up by FLOOR_GROW until a
    pack fails, then bisects.  ``pack_search`` runs one in a worker; the
    parent's ``pack._JointSearch`` runs several over its workers."""

    def __init__(self, most: float, floor: float = 0.0, start: float = 0.0, tries: int = 4):
        self.seeded, self.tries = floor > 0, tries
        self.lo, self.hi = 0.0, most
        self.density: float | None = min(FLOOR_STEP * floor, most) if self.seeded else start
        self.bracketed, self.best, self.packs = not self.seeded, None, 0

    def record(self, fits: bool, best=None) -> None:
        """The pack at self.density fit (`best`: what to keep of it) or not."""
        self.packs += 1
        if fits:
            self.lo, self.best = self.density, best
        else:
            self.hi, self.bracketed = self.density, True
        if self.best is None:
            over = self.seeded or self.packs >= self.tries + 16
        else:
            over = self.packs >= self.tries or self.hi < 1.01 * self.lo
        if over:
            self.density = None
        elif self.lo <= 0:
            self.density /= 1.6
        elif self.bracketed:
            self.density = float(np.sqrt(self.lo * self.hi))
        else:
            self.density = min(self.lo * FLOOR_GROW, self.hi)

    def after(self, fits: bool) -> float | None:
        """The density after this one, were its pack to fit (or not)."""
        if self.density is None:
            return None
        ahead = copy.copy(self)
        ahead.record(fits, "?")
        return ahead.density


def pack_search(src: str, dst: str) -> str | None:
    """Search (``DensitySearch``, `tries` packs) for the largest density
    whose one atlas fits width x height, and save that atlas to `dst`;
    returns None, or why there is no answer.

    A square target is packed into fixed-size atlases (resolution = the
    side): it fits when one atlas holds every chart.  Otherwise xatlas sizes
    the atlas itself and it fits when both sides do.

    With `floor` (a density another packer already reached) the search
    starts just above it and only has to beat it: when that first pack does
    not fit, the answer is ``fits = 0`` after one pack, not a failure."""
    data, opts = _load_pack_input(src)
    floor = float(opts.get("floor", 0.0))
    search = DensitySearch(float(opts["max_density"]), floor, float(opts["texels_per_unit"]),
                           int(opts["tries"]))
    while search.density is not None:
        density = search.density
        atlas = _pack_once(data, opts, density)
        fits = _fits(atlas, opts)
        search.record(fits, _snapshot(atlas, density, search.packs + 1) if fits else None)
    if search.best is None and floor > 0:
        np.savez(dst, fits=0, packs=search.packs)
        return None
    if search.best is None:
        return "no density tried fits the atlas"
    np.savez(dst, fits=1, **search.best)
    return None


def whole_main(src: str, dst: str) -> int:
    import xatlas

    data = np.load(src)
    opts = {k[4:]: data[k].item() for k in data.files if k.startswith("opt_")}
    positions = _jittered(np.asarray(data["positions"], np.float64),
                          float(opts.get("jitter", 0.0)))
    atlas = xatlas.Atlas()
    atlas.add_mesh(positions.astype(np.float32), data["faces"], normals=data["normals"])
    chart = chart_options(opts)
    width, height = int(opts["width"]), int(opts["height"])

    def generate(resolution: int, texels_per_unit: float) -> None:
        pack = xatlas.PackOptions()
        pack.padding = int(opts["padding"])
        pack.resolution = resolution
        pack.bilinear = True
        pack.bruteForce = bool(opts.get("brute_force", False))
        pack.blockAlign = bool(opts.get("block_align", False))
        if texels_per_unit > 0:
            pack.texels_per_unit = texels_per_unit
        atlas.generate(chart, pack)

    # Charting dominates xatlas' time and every generate() redoes it (minutes
    # on 100k faces), so aim to pack once: xatlas' own density estimate
    # overshoots `resolution` by up to ~1.5x, and the caller scales the atlas
    # down uniformly to fit, so pad by 1.5x margin up front; the scaled
    # padding then still covers the margin.  Only if it does not is the
    # density lowered and the atlas redone, and only while the time budget
    # allows another pass (else the caller scales this one: less padding,
    # with a warning, instead of a time-out).
    budget = float(opts.get("budget", 0.0))  # seconds; 0 = no limit
    start = time.monotonic()
    margin = int(opts["padding"])
    opts["padding"] = -(-3 * margin // 2)
    generate(max(width, height), 0.0)
    last = time.monotonic() - start
    for _ in range(6):
        scale = min(width / atlas.width, height / atlas.height, 1.0)
        if opts["padding"] * scale >= margin and atlas.atlas_count == 1:
            break
        elapsed = time.monotonic() - start
        if atlas.atlas_count == 1 and budget > 0 and elapsed + 1.5 * last > budget:
            break
        t0 = time.monotonic()
        shrink = min(scale, 1.0) * 0.92
        if atlas.atlas_count > 1:
            shrink = min(shrink, 0.9)
        opts["padding"] = margin
        generate(0, atlas.texels_per_unit * shrink)
        last = time.monotonic() - t0
    vmapping, indices, uvs = atlas[0]
    np.savez(
        dst,
        vmapping=np.asarray(vmapping, np.int64),
        faces=np.asarray(indices, np.int64),
        uvs=np.asarray(uvs, np.float64),
        width=atlas.width,
        height=atlas.height,
        atlas_count=atlas.atlas_count,
        chart_count=atlas.chart_count,
        texels_per_unit=atlas.texels_per_unit,
        padding=opts["padding"],
    )
    return 0


def main(argv: list[str]) -> int:
    if argv[0] == "--cpu":
        # before xatlas starts its threads: they inherit it (warm.worker_cpus)
        os.sched_setaffinity(0, {int(argv[1])})
        argv = argv[2:]
    if argv[0] == "--serve":
        return serve_main()
    return whole_main(*argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
