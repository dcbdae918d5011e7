"""Charts apart from packing: each piece of a mesh charted by xatlas in
worker processes (baker/unwrap/worker.py), a piece that crashes or runs past
its budget retried alone and, failing that, projected onto planes.

Charts depend only on the geometry and the chart options (``chart_key``),
never on the resolution or margin, so a cache can keep them
(``charts_to_bytes`` / ``charts_from_bytes``) and a re-bake at another
resolution only re-packs (baker/unwrap/pack.py).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import signal
import tempfile
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..io.mesh import MeshData
from . import warm
from .graph import chart_vertices, compact, vertex_charts
from .partition import partition_faces, unwrap_budget, xatlas_scale
from .warm import usable_cpus, worker_cpus

# Bumped whenever charting changes what it produces (invalidates cached charts).
CHART_VERSION = 7
# Faces per piece: xatlas' charting time grows faster than the piece, so
# small pieces chart a mesh faster in all, while bigger pieces give fewer
# seams (measured: docs/unwrap.md, Measurements).
PIECE_FACES = 2000
# xatlas chart options for every piece.  max_iterations=0 (xatlas' default
# is 1) skips the chart-merging refinement: on a large scan's pieces it
# charts in little more than half the time, the atlas covers more of the
# texture (about as much as the whole-mesh unwrap), and density spread and
# anisotropy barely change (measured: docs/unwrap.md, Measurements).
CHART_OPTIONS = {"max_iterations": 0}
# Retried alone, in order, when a piece crashes (none of these does less
# work, so a piece that timed out goes straight to the planar fallback).
PIECE_RETRIES = ({"jitter": 1e-4}, {"jitter": 1e-3, "block_align": True})

Progress = Callable[[int, int], None]


@dataclass
class Charts:
    """Every chart of a mesh, unpacked, in modeling units.

    uvs:      (N, 2) float64 chart coordinates; each chart scaled so its UV
              area equals its 3D area, its lower-left corner at (0, 0)
    faces:    (F, 3) int64 indices into uvs, in the mesh's face order
    chart:    (F,) int64 chart of each face, 0 .. n_charts - 1
    vmapping: (N,) int64 mesh vertex of each chart vertex
    method:   "partitioned" (xatlas' charts) or "project" (charts by
              projection, baker/unwrap/project.py: packed as boxes, by the
              NumPy packers only)
    skyline:  layouts.skyline_pack's last answer for these charts, with its
              (width, height, margin), so a texture's skyline is searched
              once (unwrap.charts_for searches it to choose a charting,
              then pack.pack_charts packs the winner); in memory only
    sides:    layouts.chart_sides' answer, with the arrays it was made of
              (the packs ask for it several times); in memory only
    """

    uvs: np.ndarray
    faces: np.ndarray
    chart: np.ndarray
    vmapping: np.ndarray
    pieces: int = 1
    fallbacks: list[str] = field(default_factory=list)
    seconds: float = 0.0
    method: str = "partitioned"
    skyline: tuple | None = field(default=None, repr=False, compare=False)
    sides: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def n_charts(self) -> int:
        return int(self.chart.max()) + 1 if self.chart.size else 0


def chart_key(mesh: MeshData, method: str, options: dict | None = None,
              piece_faces: int = PIECE_FACES) -> str:
    """Hex digest of what the charts depend on: positions, faces, normals,
    the partition method and piece size (``partition.piece_faces``: it
    depends on the resolution and margin only for small textures), chart
    options, CHART_VERSION.  Not the resolution, margin or density: those
    only re-pack."""
    h = hashlib.sha256()
    for a in (mesh.positions, mesh.faces, mesh.normals):
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    meta = {"method": method, "piece_faces": piece_faces, "version": CHART_VERSION,
            "options": {**CHART_OPTIONS, **(options or {})}}
    h.update(json.dumps(meta, sort_keys=True).encode())
    return h.hexdigest()


def charts_to_bytes(charts: Charts) -> bytes:
    """An .npz (uncompressed) of the arrays and a JSON of the rest."""
    buf = io.BytesIO()
    meta = json.dumps({"pieces": charts.pieces, "fallbacks": charts.fallbacks,
                       "seconds": charts.seconds, "method": charts.method})
    np.savez(buf, uvs=charts.uvs, faces=charts.faces, chart=charts.chart,
             vmapping=charts.vmapping, meta=np.frombuffer(meta.encode(), np.uint8))
    return buf.getvalue()


def charts_from_bytes(data: bytes) -> Charts:
    with np.load(io.BytesIO(data)) as z:
        meta = json.loads(z["meta"].tobytes().decode())
        return Charts(uvs=z["uvs"], faces=z["faces"], chart=z["chart"],
                      vmapping=z["vmapping"], **meta)


def _piece_input(mesh: MeshData, idx: np.ndarray) -> dict:
    """One piece as the worker takes it: used (n,) int64 mesh vertices;
    positions (n, 3) float64 centred (xatlas works in float32, so each piece
    keeps its own precision), scaled by partition.xatlas_scale; faces (f, 3)
    uint32 local; normals (n, 3) float32."""
    f = mesh.faces[idx]
    used, local = np.unique(f, return_inverse=True)
    p = mesh.positions[used]
    lo, hi = p.min(axis=0), p.max(axis=0)
    # near unit scale for xatlas' epsilons (partition.xatlas_scale); the
    # charts are scaled to their 3D area afterwards (_normalized)
    scale = xatlas_scale(float((hi - lo).max()))
    return {"used": used, "positions": (p - (lo + hi) * 0.5) * scale,
            "faces": local.reshape(-1, 3).astype(np.uint32),
            "normals": mesh.normals[used].astype(np.float32)}


def _failure_text(rc: int, stderr: bytes, budget: float) -> str:
    if rc == -signal.SIGALRM:
        return f"timed out after {budget:g} s"
    if rc < 0:
        try:
            return f"crashed ({signal.Signals(-rc).name})"
        except ValueError:
            return f"crashed (signal {-rc})"
    tail = stderr.decode(errors="replace").strip().splitlines()[-1:] or [""]
    return f"failed (exit status {rc}" + (f": {tail[0][:160]})" if tail[0] else ")")


def _write_input(inputs: dict, pids: list[int], budgets: dict, opts: dict, tmp: str) -> str:
    """Every piece of `pids` in one .npz the workers load once; answers go
    next to it (tmp/piece_<id>.npz)."""
    pos = [inputs[p]["positions"] for p in pids]
    fcs = [inputs[p]["faces"] for p in pids]
    src = os.path.join(tmp, "in.npz")
    np.savez(src, positions=np.concatenate(pos), faces=np.concatenate(fcs),
             normals=np.concatenate([inputs[p]["normals"] for p in pids]),
             vert_offsets=np.cumsum([0] + [len(a) for a in pos]),
             face_offsets=np.cumsum([0] + [len(a) for a in fcs]),
             piece_ids=np.array(pids), budgets=np.array([budgets[p] for p in pids]),
             **{f"opt_{k}": v for k, v in opts.items()})
    return src


class _Queue:
    """Pieces left to chart, handed out one at a time to whichever worker
    asks first (a worker slowed by the machine's other load takes fewer)."""

    def __init__(self, pids: list[int]):
        self._left, self._lock = list(reversed(pids)), threading.Lock()

    def next(self) -> int | None:
        with self._lock:
            return self._left.pop() if self._left else None

    def stop(self) -> None:
        """Hand out no more pieces (the charting is abandoned)."""
        with self._lock:
            self._left.clear()


def _serve(w: warm.Worker | None, queue: _Queue, src: str, budgets: dict,
           on_done: Callable[[int], None], cpu: int | None = None,
           live: list | None = None) -> dict[int, str]:
    """Feed pieces from `queue` to one worker (taken here, kept to `cpu`,
    if `w` is None) until none are left; a piece that kills its worker is
    recorded and a new worker takes the next.  Each worker taken here is
    added to `live` (so the caller can kill it), and taken off it and given
    back to the pool when the queue is empty.  Returns {piece id: why it failed}."""
    failed: dict[int, str] = {}
    loaded = False
    while (pid := queue.next()) is not None:
        if w is None:
            w = warm.take(cpu)
            if live is not None:
                live.append(w)
        # a backstop only: the worker ends itself when a piece overruns
        line = w.ask(("" if loaded else f"load {src}\n") + f"{pid}\n", budgets[pid] + 30.0)
        if line.startswith("done "):
            loaded = True
            on_done(pid)
            continue
        w.kill()
        rc, stderr = w.end()
        failed[pid] = _failure_text(rc, stderr.encode(), budgets[pid])
        w, loaded = None, False
    if w is not None:
        if live is not None and w in live:
            live.remove(w)
        warm.give(w)
    return failed


def _normalized(uvs: np.ndarray, faces: np.ndarray, chart: np.ndarray,
                positions: np.ndarray) -> np.ndarray:
    """Scale each chart so its UV area is its 3D area, and move its lower-left
    corner to (0, 0): the pack then sees every piece's charts at one density.
    uvs (N, 2) float64, faces (F, 3) int64, chart (F,) int64, positions (N, 3)
    float64 per chart vertex.  Returns (N, 2) float64."""
    n = int(chart.max()) + 1
    t = uvs[faces]
    a2 = np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    p = positions[faces]
    a3 = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    s2, s3 = np.bincount(chart, a2, n), np.bincount(chart, a3, n)
    scale = np.where(s2 > 0, np.sqrt(s3 / np.where(s2 > 0, s2, 1.0)), 1.0)
    vchart = vertex_charts(uvs.shape[0], faces, chart)
    out = uvs * scale[vchart][:, None]
    lo = np.full((n, 2), np.inf)
    np.minimum.at(lo, vchart, out)
    return out - lo[vchart]


def _assemble(mesh: MeshData, pieces: list[np.ndarray], inputs: dict, results: dict) -> Charts:
    """One Charts from every piece's answer, faces back in mesh order."""
    faces = np.empty((mesh.n_faces, 3), np.int64)
    chart = np.empty(mesh.n_faces, np.int64)
    uvs, vmap = [], []
    n_uv = n_chart = 0
    for pid, idx in enumerate(pieces):
        r = results[pid]
        faces[idx] = r["faces"] + n_uv
        chart[idx] = r["chart"] + n_chart
        uvs.append(r["uvs"])
        vmap.append(inputs[pid]["used"][r["vmapping"]])
        n_uv += r["uvs"].shape[0]
        n_chart += int(r["chart"].max()) + 1
    uv, vm = np.concatenate(uvs), np.concatenate(vmap)
    return Charts(uvs=_normalized(uv, faces, chart, mesh.positions[vm]), faces=faces,
                  chart=chart, vmapping=vm, pieces=len(pieces))


def _repeats(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Faces that repeat another face's vertices, whatever their order (a
    two-sided model's back: each triangle twice, turned both ways).
    faces (F, 3) int64.  Returns ((R,) int64 the first face of each set of
    repeats, in face order; (F,) int64 each face's first; (F,) int64 each
    face's rank among its repeats, 0 for the first)."""
    tri = np.sort(faces, axis=1)
    if faces.size and int(tri.max()) < 1 << 21:  # one int64 key a face: a 1-D sort
        key = (tri[:, 0] << 42) | (tri[:, 1] << 21) | tri[:, 2]
        group = np.unique(key, return_inverse=True)[1].reshape(-1)
    else:
        group = np.unique(tri, axis=0, return_inverse=True)[1].reshape(-1)
    order = np.lexsort((np.arange(faces.shape[0]), group))
    g = group[order]
    start = np.concatenate([[True], g[1:] != g[:-1]]) if g.size else g.astype(bool)
    head = np.maximum.accumulate(np.where(start, np.arange(g.size), 0))
    first, rank = np.empty_like(group), np.empty_like(group)
    first[order] = order[head]
    rank[order] = np.arange(g.size) - head
    return np.sort(order[start]), first, rank


def _with_repeats(mesh: MeshData, firsts: np.ndarray, first: np.ndarray, rank: np.ndarray,
                  charts: Charts) -> Charts:
    """The Charts of every face of `mesh` from `charts` of its faces
    `firsts` (``_repeats``): each repeat of a face takes a copy of the
    face's place in its chart, the k-th repeats of one chart's faces one
    chart of its shape (so a two-sided model's back is charted as its
    front, in as many charts)."""
    n_faces = mesh.n_faces
    row = np.full(n_faces, -1, np.int64)  # a first's row in `charts`
    row[firsts] = np.arange(firsts.size)
    at = row[first]  # each face's first, as a row of `charts`
    copy = np.flatnonzero(rank > 0)
    faces = np.empty((n_faces, 3), np.int64)
    chart = np.empty(n_faces, np.int64)
    faces[firsts] = charts.faces
    chart[firsts] = charts.chart
    if copy.size == 0:
        return dataclasses.replace(charts, faces=faces, chart=chart)
    src = at[copy]
    new_chart = compact(charts.chart[src] * (int(rank.max()) + 1) + rank[copy])
    own_v, src_v = mesh.faces[copy], mesh.faces[firsts[src]]
    corner = np.argmax(own_v[:, :, None] == src_v[:, None, :], axis=2)  # (K, 3)
    corner_uv = charts.uvs[charts.faces[src[:, None], corner]]  # (K, 3, 2)
    # one UV vertex per (copy chart, mesh vertex), as a worker's charts have
    cfaces, one = chart_vertices(own_v, new_chart, mesh.positions.shape[0])
    cuv, cvmap = corner_uv.reshape(-1, 2)[one], own_v.reshape(-1)[one]
    cuv = _normalized(cuv, cfaces, new_chart, mesh.positions[cvmap])  # lower-left at 0
    faces[copy] = cfaces + charts.uvs.shape[0]
    chart[copy] = new_chart + charts.n_charts
    return dataclasses.replace(charts, uvs=np.concatenate([charts.uvs, cuv]), faces=faces,
                               chart=chart,
                               vmapping=np.concatenate([charts.vmapping, cvmap]))


def _load_piece(path: str, n_faces: int, n_verts: int) -> dict | None:
    """A worker's answer for one piece, or None if it is unusable (native
    code can answer garbage without crashing)."""
    try:
        with np.load(path) as z:
            r = {k: z[k] for k in ("uvs", "faces", "vmapping", "chart")}
    except (OSError, KeyError, ValueError):
        return None
    ok = (r["faces"].shape == (n_faces, 3) and r["uvs"].shape == (r["vmapping"].size, 2)
          and np.isfinite(r["uvs"]).all() and r["chart"].shape == (n_faces,)
          and r["faces"].min() >= 0 and r["faces"].max() < r["uvs"].shape[0]
          and r["vmapping"].min() >= 0 and r["vmapping"].max() < n_verts
          and r["chart"].min() >= 0 and r["chart"].max() < n_faces)
    return r if ok else None


def _chart_pass(inputs: dict, pids: list[int], budgets: dict, opts: dict, jobs: int,
                on_done: Callable[[int], None],
                procs: list[warm.Worker] | None = None) -> tuple[dict, dict]:
    """Chart pieces `pids` over `jobs` parallel workers (`procs`: workers
    already started, used first).  Returns ({piece: answer}, {piece: why it
    failed}).  The largest pieces go first, each to the first free worker,
    so no worker is left with a big one at the end; what a piece gets never
    depends on which worker charted it."""
    procs = list(procs or [])
    order = sorted(pids, key=lambda p: (-inputs[p]["faces"].shape[0], p))
    results, failed = {}, {}
    with tempfile.TemporaryDirectory(prefix="baker-charts-") as tmp:
        src = _write_input(inputs, pids, budgets, opts, tmp)
        queue = _Queue(order)
        n = max(1, min(jobs, len(pids)))
        procs += [None] * (n - len(procs))
        cpus = worker_cpus(len(procs))
        live = [p for p in procs if p is not None]  # every worker, to kill on the way out
        try:
            with ThreadPoolExecutor(len(procs)) as pool:
                futures = [pool.submit(_serve, p, queue, src, budgets, on_done, cpu, live)
                           for p, cpu in zip(procs, cpus, strict=True)]
                try:
                    for f in futures:
                        failed.update(f.result())
                except BaseException:
                    # interrupted (Ctrl-C) or failed here: no more pieces, and the
                    # workers killed now, so the serving threads end at once
                    # instead of charting what is left before the pool lets go
                    queue.stop()
                    for p in list(live):
                        p.kill()
                    raise
        finally:
            for p in list(live):  # not given back: something went wrong
                p.kill()
                p.end()
        for p in pids:
            if p in failed:
                continue
            nf, nv = inputs[p]["faces"].shape[0], inputs[p]["positions"].shape[0]
            r = _load_piece(os.path.join(tmp, f"piece_{p}.npz"), nf, nv)
            if r is None:
                failed[p] = "returned an unusable answer"
            else:
                results[p] = r
    return results, failed


def _progress_counter(total: int, progress: Progress | None) -> Callable[[int], None]:
    lock, done = threading.Lock(), [0]

    def on_done(_pid: int) -> None:
        with lock:
            done[0] += 1
            if progress is not None:
                progress(min(done[0], total), total)
    return on_done


def _fallback(inputs: dict, pid: int, why: str, budgets: dict, opts: dict,
              on_done: Callable[[int], None]) -> tuple[dict, str]:
    """Charts for a piece whose first try failed, and what happened."""
    tries = [why]
    for retry in PIECE_RETRIES if "timed out" not in why else ():
        got, bad = _chart_pass(inputs, [pid], budgets, {**opts, **retry}, 1, on_done)
        shown = ", ".join(f"{k}={v}" for k, v in retry.items())
        if pid in got:
            return got[pid], f"{'; '.join(tries)}; charted with {shown}"
        tries.append(f"{bad[pid]} with {shown}")
    from .planar import planar_charts  # scipy.sparse: only for a piece xatlas failed

    p = inputs[pid]
    on_done(pid)
    return (planar_charts(p["positions"], p["faces"].astype(np.int64)),
            f"{'; '.join(tries)}; planar charts instead")


def chart_mesh(mesh: MeshData, *, method: str = "partitioned", jobs: int | None = None,
               timeout: float = 300.0, progress: Progress | None = None,
               options: dict | None = None, piece_faces: int | None = None) -> Charts:
    """Chart `mesh`: one piece (method "whole") or pieces of at most
    `piece_faces` faces ("partitioned"), `jobs` worker processes at a time
    (default: the CPUs this process may use, ``usable_cpus``; the result is
    the same for any count).

    Each piece has a budget of ``unwrap_budget(its faces, timeout)`` seconds.
    A piece whose worker crashes is retried alone with PIECE_RETRIES; one
    that still fails, or timed out, gets planar charts (baker/unwrap/planar.py),
    and Charts.fallbacks says which and why.  `options` are xatlas chart
    options over CHART_OPTIONS (max_iterations, max_cost,
    normal_deviation_weight) and, for
    tests, ``fail_pieces``: "2,5" makes those pieces crash on the first try,
    and ``twins``: False gives xatlas the faces that repeat another's
    vertices too (``_repeats``), which it leaves out, a chart each.
    """
    import time

    t0 = time.perf_counter()
    # faces that repeat another's vertices are charted once, and copied
    # after (``_with_repeats``): xatlas would leave them out, a chart each
    full = mesh
    if (options or {}).get("twins", True):
        firsts, first, rank = _repeats(mesh.faces)
        if firsts.size < mesh.n_faces:
            mesh = dataclasses.replace(mesh, faces=mesh.faces[firsts])
    size = max(1, mesh.n_faces if method == "whole" else (piece_faces or PIECE_FACES))
    # at least this many pieces: start that many workers before partitioning
    jobs = max(1, min(jobs or len(usable_cpus()), -(-mesh.n_faces // size)))
    procs = [warm.take(cpu) for cpu in worker_cpus(jobs)]
    try:
        pieces = partition_faces(mesh.positions, mesh.faces, size)
        inputs = {pid: _piece_input(mesh, idx) for pid, idx in enumerate(pieces)}
        budgets = {pid: unwrap_budget(idx.size, timeout) for pid, idx in enumerate(pieces)}
        on_done = _progress_counter(len(pieces), progress)
        opts = {**CHART_OPTIONS, **(options or {})}
        opts.pop("twins", None)
    except BaseException:
        for p in procs:
            p.kill()
            p.end()
        raise
    results, failed = _chart_pass(inputs, list(inputs), budgets, opts, jobs, on_done, procs)
    opts.pop("fail_pieces", None)
    notes = []
    for pid in sorted(failed):
        results[pid], how = _fallback(inputs, pid, failed[pid], budgets, opts, on_done)
        notes.append(f"piece {pid} ({pieces[pid].size} faces): xatlas {how}")
    charts = _assemble(mesh, pieces, inputs, results)
    if mesh is not full:
        charts = _with_repeats(full, firsts, first, rank, charts)
    charts.fallbacks = notes
    charts.seconds = time.perf_counter() - t0
    return charts
