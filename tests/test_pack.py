"""The chart packers of baker/unwrap/pack.py and layouts.py: the skyline's layout, the gutter rule
on the exact raster (covered texels of two charts >= 2 * margin + 1 apart,
chessboard), determinism, and the coverage warning's fixes."""

from __future__ import annotations

import numpy as np
import pytest
from test_unwrap_partition import chart_labels, min_chart_gap

from baker.io.mesh import build_mesh
from baker.reference.kernels import raster_coverage_count
from baker.unwrap.atlas import choose_uvs, coverage_warning
from baker.unwrap.charts import Charts
from baker.unwrap.layouts import (
    SKYLINE_CELLS,
    SKYLINE_STEP,
    _shelf_layout,
    chart_cells,
    chart_sides,
    pack_tiles,
    shelf_pack,
    skyline_layout,
    skyline_pack,
)
from baker.unwrap.pack import pack_charts


def _separated(at, nx, ny, gap):
    """Every two boxes gap texels apart in x or in y."""
    x0, y0 = at[:, 0], at[:, 1]
    x1, y1 = x0 + nx, y0 + ny
    apart_x = (x0[:, None] >= x1[None, :] + gap) | (x0[None, :] >= x1[:, None] + gap)
    apart_y = (y0[:, None] >= y1[None, :] + gap) | (y0[None, :] >= y1[:, None] + gap)
    ok = apart_x | apart_y
    np.fill_diagonal(ok, True)
    return bool(ok.all())


@pytest.mark.parametrize("width", [300, 2 * SKYLINE_CELLS + 100])
def test_skyline_boxes_stay_inside_and_apart(width):
    rng = np.random.default_rng(7)
    nx, ny = rng.integers(1, 40, 150), rng.integers(1, 40, 150)
    at = skyline_layout(nx, ny, width, 2000, 5)
    assert at is not None
    assert (at >= 0).all() and (at[:, 0] + nx <= width).all() and (at[:, 1] + ny <= 2000).all()
    assert _separated(at, nx, ny, 5)
    if width > SKYLINE_CELLS:  # cells of 2+ texels: placements on the cell grid
        assert (at % 2 == 0).all()


def test_skyline_says_when_boxes_do_not_fit():
    nx = np.full(10, 30)
    # 10 boxes of 30 + gap 4 cannot share 100 x 30 (3 a row at most, one row)
    assert skyline_layout(nx, np.full(10, 30), 100, 30, 4) is None
    assert skyline_layout(nx[:3], np.full(3, 30), 100, 30, 4) is not None
    assert skyline_layout(np.array([101]), np.array([1]), 100, 30, 4) is None


def test_chart_cells_cover_every_centre_a_box_can_reach():
    ext = np.array([0.0, 0.3, 0.99, 1.0, 1.5, 6.4, 6.98, 7.0])
    n = chart_cells(ext)
    assert n.tolist() == [1, 1, 1, 1, 1, 6, 6, 7]
    # centred in n columns, the box ends short of the centres outside them
    # (at -0.5 and n + 0.5), so it can cover no centre there
    lo = 0.5 * (n - ext)
    assert (lo > -0.5).all() and (lo + ext < n + 0.5).all()


def _moved_not_bent(charts, texels, density):
    """Every chart placed as itself scaled by `density` and moved, or all of
    them turned a quarter counter-clockwise first (the skyline's other
    layout), none clipped at the texture's edges: texels (N, 2) float64."""
    vchart = np.zeros(charts.uvs.shape[0], np.int64)
    vchart[charts.faces.reshape(-1)] = np.repeat(charts.chart, 3)
    turned = np.stack([-charts.uvs[:, 1], charts.uvs[:, 0]], axis=1)
    for uvs in (charts.uvs, turned):
        shift = texels - uvs * density
        first = np.zeros((charts.n_charts, 2))
        first[vchart[::-1]] = shift[::-1]  # any one vertex's shift per chart
        if np.allclose(shift, first[vchart], atol=1e-6):
            return True
    return False


def _signed_areas(uvs, faces):
    t = uvs[faces]
    return ((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
            - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))


def test_the_skyline_turns_every_chart_a_quarter_where_that_packs_denser():
    """A chart 4 wide and 1 tall in a texture 64 wide and 256 tall: as it
    lies it can take 16 texels a unit, turned 64.  The turn keeps each
    triangle's winding and shape, and the charts stay apart."""
    from baker.unwrap.layouts import _skyline_fit

    rect = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]])
    charts = Charts(uvs=rect, faces=np.array([[0, 1, 2], [0, 2, 3]]), chart=np.zeros(2, np.int64),
                    vmapping=np.arange(4))
    uvs, density = skyline_pack(charts, 64, 256, 2)
    as_is = _skyline_fit(charts, charts.uvs, chart_sides(charts)[0], 64, 256, 2)[1]
    assert as_is < 16.0 and density > 3.5 * as_is
    assert (_signed_areas(uvs, charts.faces) > 0).all()
    assert _moved_not_bent(charts, uvs * (64, 256), density)
    # many charts: the kept layout is the denser of the two, apart and unbent
    for seed in range(4):
        many = _slivers(120, seed)
        uvs, density = skyline_pack(many, 200, 120, 3)
        sides = chart_sides(many)[0]
        vchart = np.repeat(many.chart, 3)[np.argsort(many.faces.reshape(-1))]
        turned = np.stack([sides[vchart, 1] - many.uvs[:, 1], many.uvs[:, 0]], axis=1)
        both = (_skyline_fit(many, many.uvs, sides, 200, 120, 3)[1],
                _skyline_fit(many, turned, sides[:, ::-1].copy(), 200, 120, 3)[1])
        assert density == max(both) or (density == both[0] and both[1] <= SKYLINE_STEP * both[0])
        assert (_signed_areas(uvs, many.faces) > 0).all() == (
            _signed_areas(many.uvs, many.faces) > 0).all()
        assert raster_coverage_count(uvs, many.faces, 200, 120).max() <= 1
        assert _moved_not_bent(many, uvs * (200, 120), density)


def _slivers(count: int, seed: int) -> Charts:
    """`count` one-triangle charts, thin and of mixed sizes (like the parts
    of chair_model.obj: median 6 x 0.6 texels at its density)."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.2, 3.0, count)
    h = w * rng.uniform(0.02, 1.0, count)
    tip = rng.uniform(0.0, 1.0, count) * w
    uvs = np.stack([np.zeros(count), np.zeros(count), w, np.zeros(count), tip, h], 1)
    uvs = uvs.reshape(-1, 2)
    return Charts(uvs=uvs, faces=np.arange(3 * count).reshape(-1, 3),
                  chart=np.arange(count), vmapping=np.arange(3 * count))


def test_xatlas_packs_on_half_the_side_up_to_2048_and_on_1024_past_it():
    """coarse_factor: one coarser step for textures up to 2048 a side
    (the coarse atlas at half the side), steps down to 1024 a side past it,
    never a padding under a texel nor a median chart under 32 coarse texels."""
    from baker.unwrap.pack import coarse_factor

    squares = _slivers(16, 1)  # 16 charts, each then made a unit square
    squares.uvs = np.tile([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], (16, 1))
    # at 4 x 4 charts of 0.5 a side a texture, each chart spans about R / 6
    for res, margin, want in ((512, 8, 2), (1024, 8, 2), (2048, 8, 2), (4096, 8, 4),
                              (8192, 8, 8), (1024, 1, 1), (1024, 3, 2), (256, 8, 1)):
        assert coarse_factor(squares, res, res, margin) == want, (res, margin)


@pytest.mark.parametrize("margin", [1, 3])
def test_skyline_keeps_the_gutter_rule_on_the_exact_raster(margin):
    charts = _slivers(400, margin)
    res = 256
    uvs, density = skyline_pack(charts, res, res, margin)
    assert density > 0
    assert raster_coverage_count(uvs, charts.faces, res, res).max() == 1
    labels = chart_labels(uvs, charts.faces, charts.chart, res, res)
    assert min_chart_gap(labels, 2 * margin + 1) >= 2 * margin + 1
    assert _moved_not_bent(charts, uvs * res, density)
    # centred on a texel centre's row and column, nearly every chart covers
    # one, however thin (a sliver triangle can still miss the centre its box holds)
    assert np.unique(labels[labels > 0]).size >= 0.95 * charts.n_charts
    # and it uses the texture: the charts (UV area = 3D area) fill a good
    # part of what is left between the gutters of 400 charts
    _, area = chart_sides(charts)
    assert density ** 2 * area.sum() > 0.02 * res * res


def _rows_one_chart_at_a_time(sides, order, density, width, gap):
    """The rows' layout as its rule reads, a chart at a time: a chart
    starts a new row when the row has one and its box would end past
    `width`; rows stack `gap` apart, each as tall as its tallest box."""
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


def test_the_rows_layout_is_the_one_chart_at_a_time_rule_bit_for_bit():
    # exact equality: the layout adds the same float64 offsets in the same
    # order as the rule, so any other answer is a different layout
    rng = np.random.default_rng(7)
    for trial in range(120):
        n = int(rng.integers(0, 5)) if trial % 4 == 0 else int(rng.integers(5, 1500))
        sides = rng.random((n, 2)) ** rng.uniform(0.5, 4.0)
        if trial % 5 == 0 and n:
            sides[rng.integers(0, n, n // 3)] = sides[0]  # equal boxes: ties in the order
        order = np.lexsort((np.arange(n), -sides[:, 1]))
        density, width = float(rng.uniform(0.0, 400.0)), int(rng.integers(1, 2048))
        gap = float(rng.integers(2, 20))
        want_at, want_h = _rows_one_chart_at_a_time(sides, order, density, width, gap)
        at, h = _shelf_layout(sides, order, density, width, gap)
        assert h == want_h and np.array_equal(at, want_at), trial


def test_the_skyline_beats_the_rows_on_many_small_charts():
    charts = _slivers(600, 11)
    assert skyline_pack(charts, 512, 512, 4)[1] > 1.1 * shelf_pack(charts, 512, 512, 4)[1]


def test_pack_is_deterministic_and_picks_the_densest():
    charts = _slivers(300, 5)
    a = pack_charts(charts, 256, 256, 2)
    b = pack_charts(_slivers(300, 5), 256, 256, 2)
    assert a.uvs.tobytes() == b.uvs.tobytes() and a.packer == b.packer
    # the rows win ties within the skyline's search precision
    assert a.texels_per_unit >= skyline_pack(charts, 256, 256, 2)[1] / SKYLINE_STEP
    assert a.texels_per_unit >= shelf_pack(charts, 256, 256, 2)[1]


def test_the_skyline_is_searched_once_per_texture(monkeypatch):
    """charts_for searches the skyline to choose a charting, then pack_charts
    packs the winner: the second ask is answered from charts.skyline, with
    the same pixels as a fresh search, and a new texture searches again."""
    import baker.unwrap.layouts as pack_mod

    searches = []
    real = pack_mod._skyline_search
    monkeypatch.setattr(pack_mod, "_skyline_search",
                        lambda *a: searches.append(a[1:]) or real(*a))
    charts = _slivers(200, 3)
    uvs, density = skyline_pack(charts, 256, 256, 2)
    uvs[:] = -1.0  # each answer is the caller's own copy
    again, again_density = skyline_pack(charts, 256, 256, 2)
    fresh = real(_slivers(200, 3), 256, 256, 2)
    assert again.tobytes() == fresh[0].tobytes() and again_density == density == fresh[1]
    pack_charts(charts, 256, 256, 2)
    assert searches == [(256, 256, 2)]
    skyline_pack(charts, 256, 256, 3)
    skyline_pack(charts, 320, 256, 2)
    assert searches == [(256, 256, 2), (256, 256, 3), (320, 256, 2)]


def test_too_many_charts_for_their_gutters_narrow_them_with_a_note():
    charts = _slivers(3000, 2)
    packed = pack_charts(charts, 128, 128, 8)
    assert any("would take over half of 128x128: packed with 0" in n for n in packed.notes)
    assert packed.texels_per_unit > 0
    assert raster_coverage_count(packed.uvs, charts.faces, 128, 128).max() == 1


@pytest.mark.parametrize("count, gutter", [(1618, 8), (1619, 4), (5242, 4), (5243, 2)])
def test_gutters_are_narrowed_past_half_the_texture(count, gutter):
    # 1024^2 at margin 8: a chart's point takes (2 * 8 + 2)^2 = 324 texels,
    # and 1618 of them just under half the texture, 1619 just over
    from baker.unwrap.pack import GUTTER_SHARE, gutter_for

    assert GUTTER_SHARE == 0.5
    assert gutter_for(count, 1024, 1024, 8) == gutter


def test_poor_coverage_warning_names_all_three_fixes():
    """Many tiny separate parts, a wide margin: the warning (in the notes and
    the report) says to lower --margin, raise --resolution or use --udim."""
    tris = [[[x, y, 0.0], [x + 1, y, 0.0], [x, y + 1, 0.0]]
            for x in range(0, 60, 3) for y in range(0, 45, 3)]
    pos = np.array(tris, float).reshape(-1, 3)
    mesh = build_mesh(pos, np.arange(pos.shape[0]).reshape(-1, 3))
    notes: list[str] = []
    uvm = choose_uvs(mesh, "unwrap", 256, 256, 4, 60.0, notes)
    warning = uvm.report["warning"]
    assert warning in notes
    for fix in ("lower --margin", "raise --resolution", "--udim --texel-density"):
        assert fix in warning
    assert coverage_warning(0.5, 10, 256, 256, 4) is None
    # too many charts for 12-texel gutters: the pack narrows them, and the
    # warning names the gutter they got
    narrowed: list[str] = []
    uvm = choose_uvs(mesh, "unwrap", 256, 256, 12, 60.0, narrowed)
    assert any("packed with 3 (raise --resolution)" in n for n in narrowed)
    assert "each keeps a 3-texel gutter" in uvm.report["warning"]


def test_tiles_keep_the_gutter_rule_in_each_tile_and_spill_in_order():
    charts = _slivers(500, 3)
    res, margin = 128, 2
    _, area = chart_sides(charts)
    density = float(np.sqrt(2.5 * res * res / area.sum()))  # charts alone: 2.5 tiles
    uvs, tile, n = pack_tiles(charts, density, res, res, margin)
    assert n >= 3 and set(tile.tolist()) == set(range(n))
    assert (uvs >= 0).all() and (uvs < 1).all()
    assert _moved_not_bent(charts, uvs * res, density)
    for k in range(n):
        faces = charts.faces[tile[charts.chart] == k]
        assert raster_coverage_count(uvs, faces, res, res).max() == 1
        labels = chart_labels(uvs, faces, charts.chart[tile[charts.chart] == k], res, res)
        assert min_chart_gap(labels, 2 * margin + 1) >= 2 * margin + 1
    with pytest.raises(ValueError, match="more than a 128x128 tile"):
        pack_tiles(charts, 200 * density, res, res, margin)


def test_a_pack_failure_every_search_meets_is_said_once(ring_charts, monkeypatch):
    # the joint search's workers dead, the per-seed searches run (one from
    # each seed), each through the same PACK_ATTEMPTS: one note per option set
    from baker.unwrap import pack

    def crash(*args, **kwargs):
        raise RuntimeError("failed (exit status 1)")

    real = pack._JointSearch.__init__

    def broken(self, *args):
        real(self, *args)
        for w in self.workers:
            w.proc.kill()
            w.proc.wait()

    monkeypatch.setattr(pack._JointSearch, "__init__", broken)
    monkeypatch.setattr(pack, "_run_pack", crash)
    got = pack.pack_charts(ring_charts, 256, 256, 2)
    assert got.packer in ("skyline", "shelf")
    failed = [n for n in got.notes if n.startswith("xatlas pack failed")]
    assert len(failed) == len(pack.PACK_ATTEMPTS) == len(set(failed)), got.notes


def test_an_interrupted_pack_kills_its_searches(ring_charts, monkeypatch, sigint_raises):
    """Ctrl-C while the per-seed xatlas searches run (the joint search's
    fall-back, here because its workers could not start): their workers
    are killed at once, not waited for, and no more are taken.  The
    searches' workers are stand-ins that only a kill ends early (a real one
    may finish first, and answer, before the kill lands), so each one taken
    must have died of SIGKILL, whenever the interrupt arrived."""
    import signal
    import sys
    import threading

    from baker.unwrap import pack, warm

    # no idle worker of an earlier test may stand in for a stand-in
    warm.clear()
    # 120 s: far past any kill; a search that was waited for instead exits 0
    monkeypatch.setattr(warm, "start_command", lambda: [
        sys.executable, "-c", "import time; time.sleep(120)"])
    taken = []
    take = pack._Running.take

    def take_and_interrupt(self, cpu):
        w = take(self, cpu)
        taken.append(w)
        if len(taken) == 1:
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
        return w

    def no_joint(self, *args):
        raise OSError("no process to start")

    monkeypatch.setattr(pack._JointSearch, "__init__", no_joint)
    monkeypatch.setattr(pack._Running, "take", take_and_interrupt)
    try:
        with pytest.raises(KeyboardInterrupt):
            pack.pack_charts(ring_charts, 256, 256, 2)
        assert taken and all(w.proc.wait(timeout=150) == -signal.SIGKILL for w in taken)
    finally:
        warm.clear()  # no stand-in stays idle for a later test


def test_one_chart_is_packed_by_its_box_without_xatlas(monkeypatch):
    """A single chart's box is all there is to place (xatlas turns charts by
    90 degrees only): no xatlas search runs, and the box fills the texture
    (the bundled 2 x 2 plane: 1024 texels across, 512 a unit)."""
    from conftest import MESHES

    from baker.io.mesh import load_mesh
    from baker.unwrap import pack, warm
    from baker.unwrap.atlas import charts_for

    charts, _ = charts_for(load_mesh(f"{MESHES}/plane.obj"), 1024, 1024, 8, 300.0, None, None)
    assert charts.n_charts == 1

    def no_worker(cpu=None):
        raise AssertionError("an xatlas worker was taken for one chart")

    monkeypatch.setattr(warm, "take", no_worker)
    got = pack.pack_charts(charts, 1024, 1024, 8)
    assert got.packer in ("skyline", "shelf")
    assert got.texels_per_unit == pytest.approx(512.0, rel=1e-6)
