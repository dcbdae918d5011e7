"""xatlas' worker processes for charting and packing: which CPU each keeps
to (baker.unwrap.warm.worker_cpus), and the joint density search of
baker.unwrap.pack._JointSearch (two pack workers side by side, seeded from both
NumPy packers), with its fall-back to the per-seed searches."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from test_unwrap_partition import RES, chart_labels, min_chart_gap

import baker.unwrap.atlas as unwrap_mod
import baker.unwrap.pack as pack_mod
from baker.cache import ChartsCache
from baker.reference.kernels import raster_coverage_count
from baker.unwrap import warm
from baker.unwrap.layouts import skyline_pack
from baker.unwrap.pack import PACK_TRIES, pack_charts
from baker.unwrap.partition import CROWDED_SHARE, gutter_share
from baker.unwrap.warm import usable_cpus, worker_command, worker_cpus


def test_workers_keep_to_one_cpu_each_only_when_they_fill_them(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3, 5})
    assert worker_cpus(2) == [3, 5]
    assert worker_cpus(3) == [3, 5, 3]
    assert worker_cpus(1) == [None]  # one worker: xatlas' threads may use the other CPU
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    assert worker_cpus(2) == [None, None]  # CPUs to spare: not pinned
    assert usable_cpus() == [0, 1, 2, 3]  # the affinity, not os.cpu_count()
    assert worker_command(["--serve"], None)[2:] == ["--serve"]
    assert worker_command(["--serve"], 5)[2:] == ["--cpu", "5", "--serve"]


def _allowed(pid: int) -> str:
    with open(f"/proc/{pid}/status") as f:
        return next(x for x in f if x.startswith("Cpus_allowed_list:")).split(":")[1].strip()


def _wait_allowed(pid: int, want: str) -> str:
    allowed, deadline = None, time.monotonic() + 30.0
    while time.monotonic() < deadline:
        allowed = _allowed(pid)
        if allowed == want:
            break
        time.sleep(0.05)
    return allowed


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity") or not os.path.exists("/proc/self/status"),
                    reason="needs Linux CPU affinity")
def test_a_worker_started_with_a_cpu_keeps_to_it():
    cpu = max(os.sched_getaffinity(0))
    proc = subprocess.Popen(worker_command(["--serve"], cpu), stdin=subprocess.PIPE)
    try:
        assert _wait_allowed(proc.pid, str(cpu)) == str(cpu)
    finally:
        proc.stdin.close()
        assert proc.wait(timeout=30) == 0


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity") or not os.path.exists("/proc/self/status"),
                    reason="needs Linux CPU affinity")
def test_a_warm_worker_is_reused_and_kept_to_each_users_cpu():
    """warm.take pins a worker to the CPU asked for, warm.give keeps it idle,
    and the next take gets the same process, pinned anew (or let loose)."""
    warm.clear()
    cpus = sorted(os.sched_getaffinity(0))
    w = warm.take(cpus[-1])
    try:
        assert _wait_allowed(w.proc.pid, str(cpus[-1])) == str(cpus[-1])
        warm.give(w)
        again = warm.take(cpus[0])
        assert again is w and w.proc.poll() is None
        assert _wait_allowed(w.proc.pid, str(cpus[0])) == str(cpus[0])
        warm.give(w)
        loose = warm.take(None)
        assert loose is w
        everywhere = _allowed(os.getpid())
        assert _wait_allowed(w.proc.pid, everywhere) == everywhere
    finally:
        w.kill()
        warm.give(w)
    assert w.proc.wait(timeout=30) == -9


def test_a_dead_killed_or_stale_worker_is_not_reused(monkeypatch):
    warm.clear()
    w = warm.take()
    w.kill()
    warm.give(w)
    assert warm.take() is not w  # killed
    fresh = warm.take()
    fresh.proc.kill()
    fresh.proc.wait()
    warm.give(fresh)  # died on its own (a crash)
    other = warm.take()
    assert other is not fresh
    monkeypatch.setattr(warm, "REUSE_SECONDS", 0.0)
    warm.give(other)
    late = warm.take()
    assert late is not other  # idle too long: ended, not reused
    assert other.proc.poll() is not None
    warm.give(late)
    warm.clear()


def test_an_idle_worker_ends_itself():
    """A worker told ``reset <s>`` that hears nothing more for s seconds ends
    (SIGALRM), so idle workers do not outlive a long-lived parent's use."""
    proc = subprocess.Popen(worker_command(["--serve"], None), stdin=subprocess.PIPE, text=True)
    try:
        proc.stdin.write("reset 0.3\n")
        proc.stdin.flush()
        assert proc.wait(timeout=30) == -signal.SIGALRM
    finally:
        proc.kill()
        proc.wait()


def test_a_small_unwrap_packs_on_its_charting_workers(monkeypatch):
    """A small mesh's joint pack search takes the two workers its charting
    gave back: none is started anew."""
    from baker.io.mesh import load_mesh
    from baker.unwrap.atlas import charts_for

    warm.clear()
    starts = []
    start = warm.Pool._start

    def counted(self):
        w = start(self)
        starts.append(w)
        return w

    monkeypatch.setattr(warm.Pool, "_start", counted)
    mesh = load_mesh(os.path.join(os.path.dirname(__file__), "..", "meshes", "torus.obj"))
    charts, _ = charts_for(mesh, 256, 256, 2, 300.0, 2, None)
    charting = len(starts)
    assert charting == 2
    packed = pack_charts(charts, 256, 256, 2)
    assert packed.packer in ("xatlas", "skyline", "shelf")
    assert len(starts) == charting  # the joint search's two: the charting's
    # all idle, none lost
    assert sum(w.proc.poll() is None for w in starts) == min(2, warm.pool().most)
    warm.clear()
    assert all(w.proc.wait(timeout=30) == 0 for w in starts)  # ended at their input's end


def _valid(packed, charts, margin):
    count = raster_coverage_count(packed.uvs, charts.faces, RES, RES)
    labels = chart_labels(packed.uvs, charts.faces, charts.chart, RES, RES)
    return count.max() == 1 and min_chart_gap(labels, 2 * margin + 1) >= 2 * margin + 1


def _skyline_as_the_charts_lie(monkeypatch):
    """The skyline of the charts as they lie only: turned a quarter, the
    ring's boxes beat xatlas at margin 2."""
    import baker.unwrap.layouts as layouts

    def lying(c, w, h, m):
        uvs, density = layouts._skyline_fit(c, c.uvs, layouts.chart_sides(c)[0], w, h, m)
        return uvs, density, density

    monkeypatch.setattr(layouts, "_skyline_search", lying)


@pytest.mark.parametrize("margin", [2, 4])
def test_the_joint_search_answers_as_the_per_seed_searches(ring_charts, margin, monkeypatch):
    # packed on the full grid, where xatlas beats the boxes on this torus at
    # both margins (on the grid twice as coarse the skyline wins at margin 2),
    # so that xatlas' answers are what is compared
    monkeypatch.setattr(pack_mod, "coarse_factor", lambda *a: 1)
    _skyline_as_the_charts_lie(monkeypatch)
    numpy_best, rows, seed = pack_mod._numpy_pack(ring_charts, RES, RES, margin, [])
    seeds = sorted({seed, rows}, reverse=True)
    expected = numpy_best
    for f in seeds:  # one after another, each in its own process, as before
        got, notes = pack_mod._xatlas_pack(ring_charts, RES, RES, margin, 300.0, f)
        assert not notes
        if got is not None and got.texels_per_unit > expected.texels_per_unit:
            expected = got
    assert expected.packer == "xatlas"  # on this torus xatlas beats the boxes
    a = pack_charts(ring_charts, RES, RES, margin)
    assert (a.packer, a.texels_per_unit) == (expected.packer, expected.texels_per_unit)
    assert a.uvs.tobytes() == expected.uvs.tobytes()
    assert not a.notes
    assert 1 <= a.packs <= len(seeds) * PACK_TRIES
    assert _valid(a, ring_charts, margin)


def test_a_failing_joint_search_falls_back_to_the_per_seed_searches(ring_charts, monkeypatch):
    monkeypatch.setattr(pack_mod, "coarse_factor", lambda *a: 1)  # (as above: xatlas wins)
    _skyline_as_the_charts_lie(monkeypatch)
    real = pack_mod._JointSearch.__init__

    def broken(self, *args):  # the joint search's workers die at once
        real(self, *args)
        for w in self.workers:
            w.proc.kill()
            w.proc.wait()

    monkeypatch.setattr(pack_mod._JointSearch, "__init__", broken)
    packed = pack_charts(ring_charts, RES, RES, 2)
    assert any("searched per seed instead" in n for n in packed.notes)
    assert packed.packer == "xatlas"  # the per-seed searches still ran
    assert _valid(packed, ring_charts, 2)


def test_gutter_share_counts_a_point_charts_gutter():
    assert gutter_share(100, 1000, 1000, 8) == pytest.approx(100 * 17 ** 2 / 1e6)
    assert gutter_share(0, 64, 64, 4) == 0.0


@pytest.fixture
def charted(monkeypatch):
    """The (piece faces, chart options) of every charting charts_for does,
    on meshes this small as on meshes past MID_MESH_FACES (the crowded
    rule's)."""
    import baker.unwrap.partition as partition_mod

    monkeypatch.setattr(partition_mod, "SMALL_MESH_FACES", 0)
    monkeypatch.setattr(partition_mod, "MID_MESH_FACES", 0)
    calls = []
    real = unwrap_mod._charted

    def spy(mesh, size, options, *a):
        calls.append((size, options))
        return real(mesh, size, options, *a)

    monkeypatch.setattr(unwrap_mod, "_charted", spy)
    return calls


def test_a_crowded_texture_also_gets_fewer_larger_charts_and_keeps_the_denser(
        ring, charted, tmp_path):
    res, margin = 160, 4  # the torus in 20 charts: their gutters take 6.3 % of 160^2
    cache = ChartsCache(str(tmp_path), "salt")
    got, cached = unwrap_mod.charts_for(ring, res, res, margin, 300.0, 2, None, cache)
    assert [o for _, o in charted] == [None, unwrap_mod.CROWDED_OPTIONS]
    assert charted[1][0] >= charted[0][0]  # pieces at least as large
    both = [unwrap_mod._charted(ring, s, o, 300.0, 2, None, cache)[0]
            for s, o in list(charted)]
    assert gutter_share(both[0].n_charts, res, res, margin) > CROWDED_SHARE
    densities = [skyline_pack(c, res, res, margin)[1] for c in both]
    kept = both[int(np.argmax(densities))]
    assert got.faces.tobytes() == kept.faces.tobytes() and got.uvs.tobytes() == kept.uvs.tobytes()
    assert not cached
    charted.clear()  # a re-bake finds both sets in the cache
    again, cached = unwrap_mod.charts_for(ring, res, res, margin, 300.0, 2, None, cache)
    assert cached and again.uvs.tobytes() == got.uvs.tobytes()
    # one worker, no cache: the same charts (deterministic whatever --unwrap-jobs)
    alone, _ = unwrap_mod.charts_for(ring, res, res, margin, 300.0, 1, None, None)
    assert alone.uvs.tobytes() == got.uvs.tobytes()
    assert alone.faces.tobytes() == got.faces.tobytes()


def test_charts_the_merging_cannot_join_are_not_packed_twice_to_choose(charted, monkeypatch):
    """A crowded texture's two chart sets are the same charts where the
    merging cannot join any (separate flat parts): those are kept without
    the two skyline searches that would compare them."""
    from baker.io.mesh import build_mesh
    from baker.unwrap import layouts

    squares = []
    for k in range(200):  # 200 separate unit squares in a row, 2 faces each
        x = 2.0 * k
        squares.append([[x, 0, 0], [x + 1, 0, 0], [x + 1, 1, 0], [x, 1, 0]])
    p = np.array(squares, float).reshape(-1, 3)
    f = np.array([[4 * k, 4 * k + 1, 4 * k + 2] for k in range(200)]
                 + [[4 * k, 4 * k + 2, 4 * k + 3] for k in range(200)])
    mesh = build_mesh(p, f, np.tile([0.0, 0.0, 1.0], (p.shape[0], 1)))
    res, margin = 128, 2
    assert gutter_share(200, res, res, margin) > CROWDED_SHARE
    searched = []
    real = layouts._skyline_search
    monkeypatch.setattr(layouts, "_skyline_search", lambda c, *a: searched.append(c.n_charts)
                        or real(c, *a))
    got, _ = unwrap_mod.charts_for(mesh, res, res, margin, 300.0, 2, None, None)
    assert [o for _, o in charted] == [None, unwrap_mod.CROWDED_OPTIONS]  # both charted
    assert got.n_charts == 200 and searched == []


@pytest.mark.parametrize("res", [160, 1024])  # crowded (6.3 % gutters at margin 4), not
def test_a_mid_size_mesh_is_charted_once_as_a_crowded_texture_is(ring, charted, monkeypatch,
                                                                   res):
    """Past SMALL_MESH_FACES and up to MID_MESH_FACES faces, one charting,
    with the merging and the crowded rule's piece size, crowded or not; UDIM
    tiles (never crowded) keep the charting without the merging."""
    import baker.unwrap.partition as partition_mod
    from baker.unwrap.charts import PIECE_FACES
    from baker.unwrap.partition import CROWDED_ROOM, piece_faces

    monkeypatch.setattr(partition_mod, "MID_MESH_FACES", ring.n_faces)
    got, _ = unwrap_mod.charts_for(ring, res, res, 4, 300.0, 2, None, None)
    size = piece_faces(ring.n_faces, res, res, 4, PIECE_FACES, CROWDED_ROOM)
    assert charted == [(size, unwrap_mod.CROWDED_OPTIONS)]
    want, _ = unwrap_mod._charted(ring, size, unwrap_mod.CROWDED_OPTIONS, 300.0, 2, None, None)
    assert got.uvs.tobytes() == want.uvs.tobytes() and got.faces.tobytes() == want.faces.tobytes()
    charted.clear()
    unwrap_mod.charts_for(ring, res, res, 4, 300.0, 2, None, None, crowding=False)
    assert [o for _, o in charted] == [None]
    charted.clear()  # one face more than MID_MESH_FACES: the crowded rule's two chartings
    monkeypatch.setattr(partition_mod, "MID_MESH_FACES", ring.n_faces - 1)
    unwrap_mod.charts_for(ring, res, res, 4, 300.0, 2, None, None)
    assert [o for _, o in charted] == ([None, unwrap_mod.CROWDED_OPTIONS] if res == 160
                                       else [None])


def test_an_uncrowded_texture_is_charted_once(ring, charted):
    unwrap_mod.charts_for(ring, 1024, 1024, 2, 300.0, 2, None, None)
    assert charted == [(charted[0][0], None)]
    charted.clear()  # UDIM tiles are never crowded: the charts spill into more
    unwrap_mod.charts_for(ring, 160, 160, 2, 300.0, 2, None, None, crowding=False)
    assert [o for _, o in charted] == [None]


@pytest.mark.parametrize("few_count, scale, gutters", [
    (250, 0.5, (1, 1)),  # both narrowed alike
    (100, 0.3, (1, 2)),  # narrowed less
])
def test_the_crowded_choice_ranks_sets_at_the_gutter_the_pack_gives_them(
        ring, monkeypatch, few_count, scale, gutters):
    """Sets with too many charts for the margin are packed with a narrower
    gutter (pack.gutter_for).  At the margin asked for both fit nothing
    (density 0), so ranking them there kept the first set whatever the pack
    would make of them; each is ranked at its own gutter, and the denser
    there wins."""
    from test_pack import _slivers

    import baker.unwrap.partition as partition_mod
    from baker.unwrap.pack import gutter_for

    res, margin = 128, 8
    many, few = _slivers(300, 7), _slivers(few_count, 8)
    few.uvs *= scale
    monkeypatch.setattr(partition_mod, "SMALL_MESH_FACES", 0)
    monkeypatch.setattr(partition_mod, "MID_MESH_FACES", 0)
    monkeypatch.setattr(unwrap_mod, "_charted",
                        lambda mesh, size, options, *a: (many if options is None else few, False))
    assert (gutter_for(many.n_charts, res, res, margin),
            gutter_for(few.n_charts, res, res, margin)) == gutters
    assert skyline_pack(many, res, res, margin)[1] == skyline_pack(few, res, res, margin)[1] == 0
    assert skyline_pack(few, res, res, gutters[1])[1] > skyline_pack(many, res, res, gutters[0])[1]
    got, _ = unwrap_mod.charts_for(ring, res, res, margin, 300.0, 2, None, None)
    assert got is few
    assert pack_charts(got, res, res, margin).notes[0].endswith(
        f"packed with {gutters[1]} (raise --resolution)")
    # and the other way round: the denser at its own gutter is kept
    many.skyline = few.skyline = None
    many.uvs *= 0.01
    got, _ = unwrap_mod.charts_for(ring, res, res, margin, 300.0, 2, None, None)
    assert got is many


def test_no_piece_is_larger_than_the_cap_however_small_the_texture():
    from baker.unwrap.partition import MAX_PIECE_FACES, piece_faces

    assert piece_faces(9_216, 192, 192, 8, 2000) == 9_216  # one piece: the torus at 192^2
    assert piece_faces(100_002, 256, 256, 8, 2000) == MAX_PIECE_FACES == 10_000  # not one piece
    assert piece_faces(100_002, 4096, 4096, 8, 2000) == 2000
    assert piece_faces(100_002, 1024, 1024, 8, 2000) == -(-100_002 // 32)  # the room rule
    assert piece_faces(100_002, 64, 64, 8, 50_000) == 50_000  # a larger base stands


def test_a_pack_worker_that_crashes_is_named_and_never_reused(ring_charts, monkeypatch):
    """Stand-in workers that crash (SIGSEGV, as xatlas can) at their first
    pack: every search says so, the NumPy packers' answer stands, and no
    crashed process is left idle for the next user."""
    crash = ("import os, signal, sys\n"
             "for line in sys.stdin:\n"
             "    if line.startswith('pack'):\n"
             "        os.kill(os.getpid(), signal.SIGSEGV)\n")
    warm.clear()
    monkeypatch.setattr(warm, "start_command", lambda: [sys.executable, "-c", crash])
    try:
        packed = pack_charts(ring_charts, RES, RES, 2)
        assert packed.packer in ("skyline", "shelf")
        assert any(n.startswith("xatlas pack crashed (SIGSEGV)") for n in packed.notes), \
            packed.notes
        assert warm.pool().idle == []  # none of the crashed ones kept
    finally:
        warm.clear()


@pytest.mark.parametrize("whole_faces", [0, 10**6])
def test_a_smooth_small_mesh_past_whole_mesh_faces_is_charted_by_projection(
        ring, monkeypatch, whole_faces):
    """A small mesh whose pieces gave about one chart each is charted again
    as one piece, with the merging, up to WHOLE_MESH_FACES faces; past them
    by projection, packed as boxes (no xatlas pack), and reported so."""
    import dataclasses

    import baker.unwrap.charts as charts_mod
    from baker.unwrap.project import project_charts

    calls = []
    real = charts_mod.chart_mesh

    def one_chart_a_piece(mesh, **kw):
        calls.append(kw.get("options"))
        got = real(mesh, **kw)
        return dataclasses.replace(got, pieces=got.n_charts)  # the rule fires

    packs = []
    real_pack = pack_mod.pack_charts
    monkeypatch.setattr(charts_mod, "chart_mesh", one_chart_a_piece)
    def spied_pack(c, *a, **kw):
        packs.append(kw.get("xatlas"))
        return real_pack(c, *a, **kw)

    monkeypatch.setattr(pack_mod, "pack_charts", spied_pack)
    monkeypatch.setattr(unwrap_mod, "WHOLE_MESH_FACES", whole_faces)
    unwrap_mod._LAST = None
    uvm = unwrap_mod.unwrap_partitioned(ring, 256, 256, 2, 300.0, [], jobs=2)
    if whole_faces == 0:  # past it: the pieces' charting only, then the projection
        assert calls == [None] and packs == [False]
        assert uvm.report["method"] == "project"
        want = project_charts(ring)
        assert uvm.charts == want.n_charts
        assert np.array_equal(np.sort(uvm.vmapping), np.sort(want.vmapping))
    else:  # the whole-mesh charting with the merging, packed by xatlas too
        # (and the tighter charting after it where it spreads the density
        # past atlas.MAX_SPREAD, as this ring's whole-mesh charts do)
        assert calls[:2] == [None, unwrap_mod.SMALL_MESH_OPTIONS] and packs == [True]
        assert calls[2:] in ([], [{**unwrap_mod.SMALL_MESH_OPTIONS,
                                   **unwrap_mod.SPREAD_OPTIONS}])
        assert uvm.report["method"] == "partitioned"
