"""The partitioned unwrap: pieces charted in parallel workers, one pack.

Meshes are generated tori and spheres of a few thousand faces cut into
pieces of a few hundred, so every test runs in seconds; textures are
256-512 texels a side.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
from conftest import RING_PIECE, shared_mesh

import baker.unwrap.charts as charts_mod
from baker.errors import BakeInputError
from baker.io.mesh import build_mesh
from baker.reference.kernels import raster_coverage_count, raster_reference
from baker.samples import sphere, torus
from baker.unwrap.atlas import choose_uvs, unwrap_partitioned
from baker.unwrap.charts import chart_key, chart_mesh, charts_from_bytes, charts_to_bytes
from baker.unwrap.layouts import shelf_pack
from baker.unwrap.pack import pack_charts
from baker.unwrap.partition import partition_faces, unwrap_budget
from baker.unwrap.quality import covered_fraction, density_spread, mean_anisotropy

RES = 512
PIECE = RING_PIECE  # the ring and ring_charts fixtures (conftest.py): 8 pieces


def chart_labels(uvs, faces, chart, width, height):
    """(H, W) int64 chart + 1 of each covered texel, 0 = empty."""
    ids = raster_reference(uvs, faces, width, height)
    return np.where(ids > 0, chart[np.maximum(ids - 1, 0)] + 1, 0)


def min_chart_gap(labels, limit):
    """Smallest chessboard distance between texels of two different charts
    (limit + 1 if none is that close)."""
    h, w = labels.shape
    best = limit + 1
    for dy in range(limit + 1):
        for dx in range(-limit, limit + 1):
            d = max(abs(dx), dy)
            if (dy == 0 and dx <= 0) or d >= best:
                continue
            a = labels[dy:, max(dx, 0):w + min(dx, 0)]
            b = labels[:h - dy, max(-dx, 0):w - max(dx, 0)]
            if ((a != b) & (a > 0) & (b > 0)).any():
                best = d
    return best


def test_partition_is_bounded_complete_and_deterministic(ring):
    pieces = partition_faces(ring.positions, ring.faces, PIECE)
    assert all(p.size <= PIECE for p in pieces)
    np.testing.assert_array_equal(np.sort(np.concatenate(pieces)), np.arange(ring.n_faces))
    again = partition_faces(ring.positions.copy(), ring.faces.copy(), PIECE)
    assert all(np.array_equal(a, b) for a, b in zip(pieces, again, strict=True))


def test_partition_keeps_small_bodies_whole(ring):
    """Several bodies: none that fits a piece is cut (cutting a body leaves
    its faces without neighbours: cycloidal.ply charted into 4x the charts);
    a body larger than a piece is still bisected."""
    small_p, small_n, small_f = torus(16, 12)  # 384 faces a body
    parts = [(small_p + (3.0 * k, 0.0, 0.0), small_f + k * len(small_p)) for k in range(5)]
    big = (ring.positions + (0.0, 5.0, 0.0), ring.faces + 5 * len(small_p))
    positions = np.concatenate([p for p, _ in parts] + [big[0]])
    faces = np.concatenate([f for _, f in parts] + [big[1]])
    body = np.repeat(np.arange(6), [len(small_f)] * 5 + [ring.n_faces])
    pieces = partition_faces(positions, faces, PIECE)
    assert all(p.size <= PIECE for p in pieces)
    np.testing.assert_array_equal(np.sort(np.concatenate(pieces)), np.arange(len(faces)))
    for k in range(5):
        assert sum(np.isin(p, np.flatnonzero(body == k)).any() for p in pieces) == 1
    assert sum(np.isin(p, np.flatnonzero(body == 5)).any() for p in pieces) > 1


def test_uvs_are_byte_identical_whatever_the_worker_count(ring, ring_charts):
    one = chart_mesh(ring, piece_faces=PIECE, jobs=1)
    for a in ("uvs", "faces", "chart", "vmapping"):
        assert getattr(one, a).tobytes() == getattr(ring_charts, a).tobytes()
    p1 = pack_charts(one, RES, RES, 4)
    p2 = pack_charts(ring_charts, RES, RES, 4)
    assert p1.uvs.tobytes() == p2.uvs.tobytes()
    # and through choose_uvs, run to run (9,216 faces: 8 pieces of the default size)
    big = build_mesh(*_torus_arrays(96, 48))
    u1 = choose_uvs(big, "unwrap", RES, RES, 4, 60.0, [], jobs=1)
    u2 = choose_uvs(big, "unwrap", RES, RES, 4, 60.0, [], jobs=2)
    assert u1.uvs.tobytes() == u2.uvs.tobytes() and u1.faces.tobytes() == u2.faces.tobytes()


def _torus_arrays(nu, nv):
    p, n, f = torus(nu, nv)
    return p, f, n


def test_faces_keep_the_mesh_order_and_vertices(ring, ring_charts):
    uvm = unwrap_partitioned(ring, RES, RES, 4, 60.0, [], charts=ring_charts)
    np.testing.assert_array_equal(uvm.vmapping[uvm.faces], ring.faces)
    np.testing.assert_array_equal(uvm.positions, ring.positions[uvm.vmapping])
    assert 0.0 <= uvm.uvs.min() and uvm.uvs.max() <= 1.0


def _grid_mesh(nx: int, ny: int):
    """A flat nx x ny grid of unit squares, two triangles each, counter-clockwise."""
    x, y = np.meshgrid(np.arange(nx + 1.0), np.arange(ny + 1.0), indexing="ij")
    pos = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    v = (np.arange(nx)[:, None] * (ny + 1) + np.arange(ny)[None, :]).ravel()
    faces = np.concatenate([np.stack([v, v + ny + 1, v + ny + 2], 1),
                            np.stack([v, v + ny + 2, v + 1], 1)])
    return build_mesh(pos, faces)


def test_a_chart_that_overlaps_itself_is_charted_again_by_projection():
    """without_overlaps: a chart whose UVs run over themselves (xatlas'
    merged charting makes such charts without flipping a triangle) is
    charted again, the others kept to the bit, clockwise ones included."""
    from baker.unwrap.charts import Charts, _normalized
    from baker.unwrap.project import overlapping, without_overlaps

    mesh = _grid_mesh(6, 2)  # 24 faces: x < 3 one chart, x >= 3 the other
    cen = mesh.positions[mesh.faces].mean(axis=1)
    chart = (cen[:, 0] > 3).astype(np.int64)
    # chart 0 laid flat but mirrored (clockwise, no overlap); chart 1 laid
    # flat, then its far column folded back over the near one, every
    # triangle still counter-clockwise: the boundary crosses itself
    corner_uv = mesh.positions[mesh.faces][:, :, :2].copy()
    corner_uv[chart == 0, :, 0] *= -1.0
    far = (chart == 1)[:, None] & (corner_uv[:, :, 0] > 4.0)
    corner_uv[..., 0] = np.where(far, corner_uv[..., 0] - 1.5, corner_uv[..., 0])
    # chart vertices: one per (chart, mesh vertex) corner, as the workers give them
    key = np.repeat(chart, 3) * mesh.positions.shape[0] + mesh.faces.reshape(-1)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    faces = inverse.reshape(-1, 3)
    vmap = mesh.faces.reshape(-1)[first]
    uvs = _normalized(corner_uv.reshape(-1, 2)[first], faces, chart, mesh.positions[vmap])
    charts = Charts(uvs=uvs, faces=faces, chart=chart, vmapping=vmap)
    mirrored = uvs.copy()
    mirrored[np.isin(np.arange(uvs.shape[0]), faces[chart == 0]), 0] *= -1.0
    assert overlapping(mirrored, faces, chart).tolist() == [False, True]

    got = without_overlaps(mesh, charts)
    assert got.faces.shape == mesh.faces.shape
    assert np.array_equal(got.vmapping[got.faces], mesh.faces)  # the mesh's vertices, in order
    keep = chart == 0
    assert got.uvs[got.faces[keep]].tobytes() == uvs[faces[keep]].tobytes()
    assert len(set(got.chart[keep])) == 1 and not set(got.chart[keep]) & set(got.chart[~keep])
    t = got.uvs[got.faces]
    signed = ((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
              - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    assert (signed[~keep] > 0).all()  # the projection's charts turn counter-clockwise
    assert not overlapping(got.uvs, got.faces[~keep], got.chart[~keep] - got.chart[~keep].min()
                           ).any()
    # a flat grid projects isometrically: UV area = 3D area, face by face
    assert np.allclose(np.abs(signed[~keep]), 1.0)
    # nothing to redo: the very same object back
    assert without_overlaps(mesh, got) is got


def test_a_part_charted_again_keeps_the_icosahedrons_directions(monkeypatch):
    """without_overlaps projects a part of a mesh (a few of xatlas' charts,
    their normals in a narrow cone) along the icosahedron's directions, not
    along twelve fitted to that cone, which would cut it into more charts."""
    from baker.unwrap import project

    calls = []
    real = project.project_charts
    monkeypatch.setattr(project, "project_charts",
                        lambda m, **kw: calls.append(kw) or real(m, **kw))
    test_a_chart_that_overlaps_itself_is_charted_again_by_projection()
    assert calls and all(kw.get("fit") is False for kw in calls)


def test_a_two_sided_mesh_charts_its_back_as_copies_of_its_front():
    """Faces that repeat another face's vertices (a two-sided model: each
    triangle twice, the second turned the other way) are charted once and
    copied: xatlas would leave the repeats out, a chart each.  The back is
    charted as the front, in as many charts, each face its twin's shape."""
    front = _grid_mesh(8, 8)
    mesh = build_mesh(front.positions, np.concatenate([front.faces, front.faces[:, ::-1]]))
    assert mesh.n_faces == 256
    plain = chart_mesh(mesh, jobs=2, options={"twins": False})
    assert (np.bincount(plain.chart) == 1).sum() > 100  # xatlas leaves one side out
    charts = chart_mesh(mesh, jobs=2)
    n_front = np.unique(charts.chart[:128]).size
    assert np.unique(charts.chart[128:]).size == n_front < plain.n_charts // 10
    assert not set(charts.chart[:128]) & set(charts.chart[128:])
    assert np.array_equal(charts.vmapping[charts.faces], mesh.faces)
    for f in range(128):  # each back face has its twin's shape (up to where its chart sits)
        s = f + 128
        uv_f = dict(zip(mesh.faces[f], charts.uvs[charts.faces[f]], strict=True))
        uv_s = dict(zip(mesh.faces[s], charts.uvs[charts.faces[s]], strict=True))
        v0 = mesh.faces[f][0]
        for v in mesh.faces[f]:
            assert np.allclose(uv_s[v] - uv_s[v0], uv_f[v] - uv_f[v0])
    t = charts.uvs[charts.faces]
    signed = ((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
              - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    assert np.allclose(signed[128:], -signed[:128])  # turned the other way
    assert np.allclose(np.abs(signed), 1.0)  # a unit grid lies flat at its 3D area
    packed = pack_charts(charts, 256, 256, 2)
    assert raster_coverage_count(packed.uvs, charts.faces, 256, 256).max() == 1


@pytest.mark.parametrize("offset", [0, 1 << 22])  # vertex indices packed in one key, or not
def test_repeats_are_found_whatever_the_corner_order(offset):
    from baker.unwrap.charts import _repeats

    faces = np.array([[0, 1, 2], [3, 4, 5], [2, 1, 0], [1, 2, 0], [5, 4, 3], [0, 1, 3]])
    firsts, first, rank = _repeats(faces + offset)
    assert firsts.tolist() == [0, 1, 5]
    assert first.tolist() == [0, 1, 0, 0, 1, 5]
    assert rank.tolist() == [0, 0, 1, 2, 1, 0]


def test_no_overlap_and_margin_respected_after_packing(ring_charts):
    for margin in (2, 4):
        packed = pack_charts(ring_charts, RES, RES, margin)
        count = raster_coverage_count(packed.uvs, ring_charts.faces, RES, RES)
        assert count.max() == 1
        labels = chart_labels(packed.uvs, ring_charts.faces, ring_charts.chart, RES, RES)
        # every chart keeps its own margin-texel gutter
        assert min_chart_gap(labels, 2 * margin + 1) >= 2 * margin + 1


def test_shelf_packer_alone_has_no_overlap_and_keeps_the_margin(ring_charts):
    uvs, density = shelf_pack(ring_charts, RES, RES, 3)
    assert density > 0
    assert raster_coverage_count(uvs, ring_charts.faces, RES, RES).max() == 1
    labels = chart_labels(uvs, ring_charts.faces, ring_charts.chart, RES, RES)
    assert min_chart_gap(labels, 7) >= 7


def test_a_crashing_piece_is_retried_alone(ring, ring_charts):
    got = chart_mesh(ring, piece_faces=PIECE, jobs=2, options={"fail_pieces": "3"})
    assert len(got.fallbacks) == 1
    assert got.fallbacks[0].startswith("piece 3 ") and "SIGSEGV" in got.fallbacks[0]
    assert "charted with jitter=0.0001" in got.fallbacks[0]
    # the other pieces are untouched
    piece3 = partition_faces(ring.positions, ring.faces, PIECE)[3]
    others = np.setdiff1d(np.arange(ring.n_faces), piece3)
    np.testing.assert_array_equal(got.uvs[got.faces[others]],
                                  ring_charts.uvs[ring_charts.faces[others]])


def test_a_piece_that_keeps_failing_gets_planar_charts(ring, monkeypatch):
    monkeypatch.setattr(charts_mod, "PIECE_RETRIES", ())
    got = chart_mesh(ring, piece_faces=PIECE, jobs=2, options={"fail_pieces": "0,5"})
    assert [f.split()[1] for f in got.fallbacks] == ["0", "5"]
    assert all("planar charts instead" in f for f in got.fallbacks)
    uvm = unwrap_partitioned(ring, RES, RES, 2, 60.0, [], charts=got)
    assert raster_coverage_count(uvm.uvs, uvm.faces, RES, RES).max() == 1
    assert covered_fraction(uvm.uvs, uvm.faces, RES, RES) > 0.3
    # planar charts stretch, but boundedly (no triangle leans past ~55 degrees)
    assert mean_anisotropy(uvm.uvs, uvm.faces, uvm.positions) < 1.6


def test_quality_against_the_whole_mesh_unwrap(ring, ring_charts):
    notes: list[str] = []
    part = unwrap_partitioned(ring, RES, RES, 4, 60.0, notes, charts=ring_charts)
    whole = choose_uvs(ring, "unwrap", RES, RES, 4, 60.0, [], method="whole")
    assert whole.report["method"] == "whole" and whole.source == "xatlas"
    q = {}
    for name, u in (("part", part), ("whole", whole)):
        q[name] = (covered_fraction(u.uvs, u.faces, RES, RES),
                   density_spread(u.uvs, u.faces, u.positions, RES, RES),
                   mean_anisotropy(u.uvs, u.faces, u.positions))
    assert q["part"][0] >= q["whole"][0] - 0.02
    assert q["part"][1] <= 1.15 * q["whole"][1]
    assert q["part"][2] <= 1.05
    assert not notes


def test_report_and_progress(ring):
    seen = []
    notes: list[str] = []
    report: dict = {}
    uvm = choose_uvs(ring, "unwrap", 256, 256, 2, 60.0, notes, jobs=2,
                     progress=lambda done, total: seen.append((done, total)), report=report)
    assert report == uvm.report
    assert report["method"] == "partitioned" and report["pieces"] == 4
    assert report["charts"] == uvm.charts > 0
    assert 0.3 < report["utilization"] < 1.0
    assert report["seconds_charting"] > 0 and report["seconds_packing"] > 0
    # area-weighted texels per unit: the torus' area is 4 pi^2 R r
    area = 4 * np.pi ** 2 * 1.0 * 0.4
    assert 0.3 < report["texel_density"] ** 2 * area / 256 ** 2 < 1.0
    assert seen[-1] == (4, 4) and [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_poor_coverage_warns_with_the_fix():
    """Many tiny separate parts at a small resolution and a wide margin."""
    cells = []
    for k in range(300):
        x, y = (k % 20) * 3.0, (k // 20) * 3.0
        cells.append([[x, y, 0], [x + 1, y, 0], [x, y + 1, 0]])
    pos = np.array(cells, float).reshape(-1, 3)
    mesh = build_mesh(pos, np.arange(pos.shape[0]).reshape(-1, 3))
    notes: list[str] = []
    uvm = choose_uvs(mesh, "unwrap", 256, 256, 4, 60.0, notes)
    assert uvm.report["warning"] and uvm.report["warning"] in notes
    assert "lower --margin" in uvm.report["warning"] and "--resolution" in uvm.report["warning"]


def test_charts_round_trip_and_key(ring, ring_charts):
    back = charts_from_bytes(charts_to_bytes(ring_charts))
    for a in ("uvs", "faces", "chart", "vmapping"):
        np.testing.assert_array_equal(getattr(back, a), getattr(ring_charts, a))
    assert back.pieces == ring_charts.pieces
    key = chart_key(ring, "partitioned")
    assert key == chart_key(replace(ring, positions=ring.positions.copy()), "partitioned")
    moved = replace(ring, positions=ring.positions + 1e-3)
    assert chart_key(moved, "partitioned") != key
    assert chart_key(ring, "partitioned", {"max_iterations": 2}) != key
    # re-packing cached charts at another resolution needs no charting
    uvm = unwrap_partitioned(ring, 256, 256, 2, 60.0, [], charts=back)
    assert uvm.report["charts_cached"] and uvm.report["seconds_charting"] == 0.0


def _corrupted_sphere():
    p, n, f = sphere(30, 16)  # 900 faces
    p = p.copy()
    p[17] = (2.3e11, p[17, 1], p[17, 2])
    return build_mesh(p, f, n)


def test_an_outlier_vertex_is_refused_up_front_naming_it():
    mesh = _corrupted_sphere()
    t0 = time.perf_counter()
    for method in ("partitioned", "whole"):
        with pytest.raises(BakeInputError, match=r"vertex 17 at \(2\.3e\+11, "):
            choose_uvs(mesh, "unwrap", 256, 256, 2, 300.0, [], method=method)
    assert time.perf_counter() - t0 < 2.0


def test_the_budget_scales_with_the_faces():
    assert unwrap_budget(894, 300.0) < 10.0
    assert unwrap_budget(100_000, 300.0) > 60.0
    assert unwrap_budget(10_000_000, 300.0) == 300.0


def test_a_hanging_piece_times_out_alone(ring, monkeypatch):
    """A piece past its budget is killed (SIGALRM in its worker), not retried
    (no retry does less work), and gets planar charts; the rest is charted."""
    monkeypatch.setattr(charts_mod, "unwrap_budget", lambda n, limit: 1e-4 if n == 576 else 60.0)
    pieces = partition_faces(ring.positions, ring.faces, PIECE)
    assert sum(p.size == 576 for p in pieces) == 8  # every piece: all time out
    got = chart_mesh(ring, piece_faces=PIECE, jobs=2)
    assert len(got.fallbacks) == 8
    assert all("timed out" in f and "planar" in f for f in got.fallbacks)


def test_unknown_method_is_bad_input(ring):
    with pytest.raises(BakeInputError, match="unwrap method"):
        choose_uvs(ring, "unwrap", 64, 64, 1, 60.0, [], method="smart")


def test_many_small_parts_fill_more_than_smart_uv_at_our_gutter():
    """chair_model.obj: 6,840 parts, every triangle twice (both sides).
    Charted once a triangle, then copied, its charts cover more of a 2048^2
    texture at margin 8 than Smart UV Project's at our gutter (10.4 %); with
    xatlas given both sides it made 5,221 charts and covered 7.3 %."""
    from baker.io.mesh import load_mesh

    mesh = load_mesh(shared_mesh("chair_model.obj"))
    notes: list[str] = []
    uvm = choose_uvs(mesh, "unwrap", 2048, 2048, 8, 300.0, notes)
    assert uvm.report["charts"] < 1000
    assert covered_fraction(uvm.uvs, uvm.faces, 2048, 2048) > 0.2


def test_a_smooth_capsule_is_charted_by_projection_denser_than_its_pieces():
    """capsule.obj (10,000 faces): xatlas' pieces give one chart each (8 in
    8); charted again by projection (12 charts) it packs 20 % denser at
    1024² than those pieces, without the whole-mesh charting's 0.9 s."""
    from baker.io.mesh import load_mesh
    from baker.unwrap.charts import PIECE_FACES, chart_mesh
    from baker.unwrap.pack import pack_charts
    from baker.unwrap.partition import piece_faces

    mesh = load_mesh(shared_mesh("capsule.obj"))
    uvm = choose_uvs(mesh, "unwrap", 1024, 1024, 8, 300.0, [])
    assert uvm.report["method"] == "project" and uvm.report["packer"] != "xatlas"
    pieces = chart_mesh(mesh, piece_faces=piece_faces(mesh.n_faces, 1024, 1024, 8, PIECE_FACES))
    assert 2 * pieces.n_charts < 3 * pieces.pieces  # the rule's case
    assert uvm.report["texel_density"] > 1.1 * pack_charts(pieces, 1024, 1024, 8).texels_per_unit


def test_workers_chart_under_a_parent_named_by_an_outer_batch(ring, monkeypatch):
    # as inside a batch worker: the environment names this process' parent
    # (the batch) as the one to die with; the xatlas workers started here
    # must still run (each exited at start, and every piece got planar charts)
    import os

    from baker.lifeline import PARENT_ENV
    from baker.unwrap.charts import chart_mesh
    from baker.unwrap.pack import pack_charts

    monkeypatch.setenv(PARENT_ENV, str(os.getppid()))
    charts = chart_mesh(ring, piece_faces=1200, jobs=2)
    assert charts.fallbacks == []
    packed = pack_charts(charts, 256, 256, 2)
    assert not [n for n in packed.notes if "failed" in n], packed.notes


def test_an_interrupted_charting_stops_at_once(ring, sigint_raises):
    # Ctrl-C while pieces chart: no further piece is charted (the serving
    # threads charted every piece left before the interrupt got through)
    import signal
    import threading

    from baker.unwrap.charts import chart_mesh

    done = []
    lock = threading.Lock()

    def progress(n, total):
        with lock:
            done.append(n)
            if len(done) == 1:  # a real SIGINT to the main thread wakes its wait
                signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        chart_mesh(ring, piece_faces=600, jobs=1, progress=progress)
    total = -(-ring.n_faces // 600)
    assert max(done) < total - 2, done


def test_xatlas_sees_coordinates_near_unit_scale():
    from baker.unwrap.partition import XATLAS_LARGEST, XATLAS_SMALLEST, xatlas_scale

    for extent in (XATLAS_SMALLEST, 0.025, 1.0, 500.0, XATLAS_LARGEST, 0.0, float("nan")):
        assert xatlas_scale(extent) == 1.0
    for extent in (1e-30, 1e-3, 0.01, 3e7, 1e12, 1e30):
        s = xatlas_scale(extent)
        assert 1.0 <= extent * s < 2.0 and np.log2(s) == int(np.log2(s))  # a power of two


@pytest.mark.parametrize("method", ["partitioned", "whole"])
@pytest.mark.parametrize("scale", [2.0 ** -10, 2.0 ** -20, 2.0 ** 30])
def test_a_mesh_far_from_unit_scale_unwraps_as_at_unit_scale(ring, method, scale):
    # xatlas' absolute epsilons: at 1e-3 every piece crashed (planar charts)
    # and the whole-mesh unwrap failed; at 2^30 thousands of charts
    from baker.io.mesh import build_mesh
    from baker.unwrap.atlas import choose_uvs
    from baker.unwrap.quality import covered_fraction

    def unwrapped(mesh):
        notes: list[str] = []
        uvm = choose_uvs(mesh, "unwrap", 256, 256, 4, 300.0, notes, method=method)
        return uvm, notes

    base, _ = unwrapped(ring)
    uvm, notes = unwrapped(build_mesh(ring.positions * scale, ring.faces, ring.normals))
    assert not notes and not uvm.report.get("fallbacks"), notes
    assert 0.75 * base.charts <= uvm.charts <= 1.25 * base.charts
    covered = covered_fraction(uvm.uvs, uvm.faces, 256, 256)
    assert covered >= covered_fraction(base.uvs, base.faces, 256, 256) - 0.03
    # the density is per modeling unit of the mesh as given
    ratio = uvm.report["texel_density"] * scale / base.report["texel_density"]
    assert 0.9 < ratio < 1.1


def test_charts_that_spread_the_density_wide_are_charted_again_tighter(ring, ring_charts,
                                                                         monkeypatch):
    # a coarse sphere: xatlas at its default chart cost stretches its few
    # charts to a density spread of 1.5; with the cost capped it spreads 1.2
    import trimesh

    from baker.io.mesh import mesh_from_trimesh
    from baker.unwrap import atlas

    mesh = mesh_from_trimesh(trimesh.creation.icosphere(subdivisions=3))
    loose = chart_mesh(mesh, piece_faces=PIECE)
    assert atlas.charts_spread(mesh, loose) > atlas.MAX_SPREAD  # (else this tests nothing)
    calls = []
    real = charts_mod.chart_mesh

    def counted(*args, **kwargs):
        calls.append(kwargs.get("options"))
        return real(*args, **kwargs)

    monkeypatch.setattr(charts_mod, "chart_mesh", counted)
    charts = atlas.charts_for(mesh, RES, RES, 4, 60.0, None, None)[0]
    spread = atlas.charts_spread(mesh, charts)
    assert spread <= atlas.MAX_SPREAD < atlas.charts_spread(mesh, loose)
    assert any(o and o.get("max_cost") == atlas.SPREAD_OPTIONS["max_cost"] for o in calls)
    # the figure is density_spread's once packed at one density
    packed = pack_charts(charts, RES, RES, 4)
    assert density_spread(packed.uvs, charts.faces, mesh.positions[charts.vmapping],
                          RES, RES) == pytest.approx(spread, rel=1e-6)
    # charts under the bound are charted once
    calls.clear()
    assert atlas.charts_spread(ring, ring_charts) <= atlas.MAX_SPREAD
    atlas.charts_for(ring, RES, RES, 4, 60.0, None, None)
    assert not any(o and "max_cost" in o for o in calls)
