"""--texel-density (baker/unwrap/density.py): the square side follows from the
packed charts (a multiple of 4), the density reached is reported and
recorded in the EXR header; too dense is refused up front.  A 1,152-face
torus, margin 2, sides of ~100 texels."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import baker
from baker.errors import BakeInputError
from baker.io.mesh import build_mesh
from baker.params import make_params
from baker.samples import torus
from baker.unwrap.density import MAX_SIDE, SIDE_STEP, round_side

MESHES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "meshes")


@pytest.fixture(scope="module")
def donut():
    p, n, f = torus(32, 18)
    return build_mesh(p, f, n)


def test_round_side():
    assert [round_side(s) for s in (0.5, 4, 4.01, 101)] == [4, 4, 8, 104]


def test_density_decides_the_resolution(donut, tmp_path):
    import OpenImageIO as oiio

    out = tmp_path / "t.exr"
    r = baker.bake(donut, out, texel_density=30, margin=2, uv="unwrap", mesh_out="")
    side = r.resolution[0]
    assert r.resolution == (side, side) and side % SIDE_STEP == 0 and 40 < side < 400
    rep = r.summary()["unwrap"]
    assert rep["texel_density_requested"] == 30 and rep["resolution"] == [side, side]
    assert rep["texel_density"] >= 30 * 0.98  # area-weighted mean of what the pack reached
    spec = oiio.ImageInput.open(str(out)).spec()
    assert (spec.width, spec.height) == (side, side)
    head = json.loads(spec.getattribute("baker:params"))
    assert head["texel_density"] == 30 and head["resolution"] == [side, side]
    assert head["texel_density_reached"] == pytest.approx(rep["texel_density"])
    # deterministic, and a denser request gives a larger side
    again = baker.bake(donut, None, texel_density=30, margin=2, uv="unwrap")
    assert again.resolution == r.resolution
    assert baker.bake(donut, None, texel_density=60, margin=2, uv="unwrap").resolution[0] > side


def test_density_and_resolution_refused_together():
    with pytest.raises(BakeInputError, match="not both"):
        make_params(texel_density=10, resolution=256)
    with pytest.raises(BakeInputError, match="positive"):
        make_params(texel_density=-1)


def test_too_dense_refused_up_front(tmp_path):
    out = tmp_path / "t.exr"
    r = subprocess.run([sys.executable, "-m", "baker.cli", os.path.join(MESHES, "torus.obj"),
                        "--out", str(out), "--texel-density", "1e6", "--no-cache"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert f"at most {MAX_SIDE}" in r.stderr and "texels a side" in r.stderr
    assert list(tmp_path.iterdir()) == []


def _strips(n: int, seed: int):
    """Charts of n rectangular strips of mixed sizes, two triangles each."""
    import numpy as np

    from baker.unwrap.charts import Charts

    rng = np.random.default_rng(seed)
    w, h = rng.uniform(0.02, 0.3, n), rng.uniform(0.005, 0.05, n)
    uvs = np.zeros((n, 4, 2))
    uvs[:, 1, 0] = uvs[:, 2, 0] = w
    uvs[:, 2, 1] = uvs[:, 3, 1] = h
    base = 4 * np.arange(n)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    chart = np.concatenate([np.arange(n), np.arange(n)])
    return Charts(uvs=uvs.reshape(-1, 2), faces=faces, chart=chart, vmapping=np.arange(4 * n))


@pytest.mark.parametrize("margin", [1, 4])
def test_a_density_repack_is_one_layout_search_not_a_density_search(monkeypatch, margin):
    """--texel-density on charts it already has: the skyline at the fixed
    density gives the smallest side whose layout fits (a step less does
    not), at exactly that density, with the gutter rule on the exact raster;
    pack_charts' density searches are not run (what cost seconds a re-pack)."""
    import numpy as np

    from baker.reference.kernels import raster_reference
    from baker.unwrap import pack
    from baker.unwrap.density import pack_at_density
    from baker.unwrap.layouts import _edge, chart_cells, chart_sides, skyline_layout

    monkeypatch.setattr(pack, "pack_charts", lambda *a, **k: pytest.fail("a density search"))
    charts = _strips(2100, 3)  # past XATLAS_MAX_CHARTS: the skyline alone
    side, packed = pack_at_density(charts, 400.0, margin, 64, 60.0)
    assert packed.texels_per_unit == 400.0 and packed.packer == "skyline"
    assert side % SIDE_STEP == 0
    sides, _ = chart_sides(charts)
    nx, ny = chart_cells(sides[:, 0] * 400.0), chart_cells(sides[:, 1] * 400.0)
    smaller = side - SIDE_STEP
    e = _edge(smaller, smaller)
    assert skyline_layout(nx, ny, smaller - 2 * e, smaller - 2 * e, 2 * margin) is None
    ids = raster_reference(packed.uvs, charts.faces, side, side)
    owner = np.where(ids > 0, charts.chart[np.maximum(ids, 1) - 1], -1)
    # the gutter rule: covered texels of two charts more than 2 * margin apart
    k = 2 * margin
    padded = np.pad(owner, k, constant_values=-1)
    for dy in range(-k, k + 1):
        for dx in range(-k, k + 1):
            other = padded[k + dy:k + dy + side, k + dx:k + dx + side]
            assert not ((owner >= 0) & (other >= 0) & (other != owner)).any(), (dx, dy)


def test_charts_that_fill_their_boxes_repack_by_the_skyline_alone(monkeypatch, ring_charts):
    """Rectangles (box fill 1) below XATLAS_MAX_CHARTS: no xatlas pack at
    the density (it lost on such charts, and was most of the re-pack's
    time); the ring's curved charts fill less and still get one."""
    from baker.unwrap import pack
    from baker.unwrap.density import BOX_FILL_SKYLINE, box_fill, pack_at_density

    charts = _strips(300, 3)
    assert charts.n_charts <= pack.XATLAS_MAX_CHARTS and box_fill(charts) == pytest.approx(1.0)
    assert box_fill(ring_charts) < BOX_FILL_SKYLINE
    monkeypatch.setattr(pack, "xatlas_pack_at", lambda *a, **k: pytest.fail("an xatlas pack"))
    side, packed = pack_at_density(charts, 400.0, 2, 64, 60.0)
    assert packed.packer == "skyline" and packed.texels_per_unit == 400.0
    with pytest.raises(pytest.fail.Exception, match="an xatlas pack"):
        pack_at_density(ring_charts, 60.0, 2, 64, 60.0)


def test_a_density_repack_takes_xatlas_where_its_side_is_smaller(ring_charts):
    """One xatlas pack at the fixed density, xatlas sizing its atlas, wins
    where its square is smaller than the skyline's; either way the density
    is the one asked for."""
    from baker.unwrap.density import pack_at_density, skyline_at_density
    from baker.unwrap.pack import xatlas_pack_at

    sky_side, _ = skyline_at_density(ring_charts, 60.0, 2, 64)
    got = xatlas_pack_at(ring_charts, 60.0, 2, sky_side, 60.0)
    assert got is not None and got[1].texels_per_unit == 60.0
    side, packed = pack_at_density(ring_charts, 60.0, 2, 64, 60.0)
    assert side == min(sky_side, round_side(got[0])) and packed.texels_per_unit == 60.0
    assert packed.packer == ("xatlas" if round_side(got[0]) < sky_side else "skyline")


@pytest.mark.parametrize("guess_grid", ["same", "other"])
def test_a_density_repack_starts_xatlas_beside_the_skyline_with_the_same_answer(
        ring_charts, monkeypatch, guess_grid):
    """xatlas' pack starts on the first guess' grid while the skyline
    searches; the answer is the sequential one (skyline, then one xatlas
    pack on the skyline side's grid), bit for bit, and xatlas packs again
    only when the first guess gives another grid."""
    from baker.unwrap import pack
    from baker.unwrap.density import pack_at_density, skyline_at_density

    sky_side, sky = skyline_at_density(ring_charts, 60.0, 2, 64)
    # a grid that changes between the guess (64) and the skyline's side, or not
    monkeypatch.setattr(pack, "coarse_factor", lambda charts, w, h, m: (
        1 if guess_grid == "same" or w >= sky_side else 2))
    expected = pack.xatlas_pack_at(ring_charts, 60.0, 2, sky_side, 60.0)
    if expected is not None and round_side(expected[0]) < sky_side:
        want_side, want = round_side(expected[0]), expected[1].uvs
    else:
        want_side, want = sky_side, sky.uvs
    calls = []
    real = pack.xatlas_pack_at
    monkeypatch.setattr(pack, "xatlas_pack_at", lambda *a, **k: calls.append(a[3])
                        or real(*a, **k))
    side, packed = pack_at_density(ring_charts, 60.0, 2, 64, 60.0)
    assert side == want_side and packed.uvs.tobytes() == want.tobytes()
    assert calls == ([64] if guess_grid == "same" else [64, sky_side])


def test_a_density_skyline_turns_the_charts_where_the_square_is_smaller():
    """skyline_at_density lays the boxes out as they lie and every chart
    turned a quarter (the skyline_pack rule) and keeps the smaller square:
    its side is the smaller of the two searches' (the turned one where it is
    smaller), the layout keeps the density asked for, every triangle's
    winding and no texel claimed twice; on some of these chart sets the
    turned square is the smaller."""
    import numpy as np
    from test_pack import _moved_not_bent, _signed_areas, _slivers

    from baker.reference.kernels import raster_coverage_count
    from baker.unwrap.density import _skyline_side, skyline_at_density
    from baker.unwrap.layouts import chart_sides

    turned_won = 0
    for seed in range(6):
        charts = _slivers(150, seed)
        sides = chart_sides(charts)[0]
        lying = _skyline_side(sides, 12.0, 2, 64, charts.n_charts)[0]
        turned = _skyline_side(np.ascontiguousarray(sides[:, ::-1]), 12.0, 2, 64,
                               charts.n_charts)[0]
        side, packed = skyline_at_density(charts, 12.0, 2, 64)
        assert side == min(lying, turned)
        turned_won += turned < lying
        assert packed.texels_per_unit == 12.0
        assert (_signed_areas(packed.uvs, charts.faces) > 0).all()
        assert raster_coverage_count(packed.uvs, charts.faces, side, side).max() <= 1
        assert _moved_not_bent(charts, packed.uvs * side, 12.0)
    assert turned_won >= 1
