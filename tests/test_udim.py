"""--udim (baker/unwrap/udim.py): charts at --texel-density spill into UDIM tiles of
--resolution.  A 1,152-face torus, margin 2, 64^2 tiles: at 20 texels per
unit its charts need 4 tiles."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy import ndimage

import baker
from baker.errors import BakeInputError
from baker.io.mesh import build_mesh, load_mesh
from baker.samples import torus
from baker.unwrap.udim import MAX_TILES, tile_number, tile_sibling

TILE, MARGIN, DENSITY = 64, 2, 20
BRICK, MORTAR = (255, 76, 51), (217, 219, 214)  # the book's colours as 8-bit sRGB


@pytest.fixture(scope="module")
def donut():
    p, n, f = torus(32, 18)
    return build_mesh(p, f, n)


@pytest.fixture(scope="module")
def tiled(donut, tmp_path_factory):
    folder = tmp_path_factory.mktemp("udim")
    r = baker.bake(donut, folder / "t.png", texel_density=DENSITY, resolution=TILE,
                   margin=MARGIN, uv="unwrap", udim=True, cache=False, lighting="none",
                   outputs="color,mask")
    return folder, r


def read(path) -> np.ndarray:
    import OpenImageIO as oiio

    return oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8).astype(int)


def test_tile_numbers_and_names():
    assert [tile_number(k) for k in (0, 1, 9, 10, 23)] == [1001, 1002, 1010, 1011, 1024]
    assert tile_sibling("a/t.1002.png", "mask") == "a/t_mask.1002.png"
    assert tile_sibling("t.1001.png", "position", ".exr") == "t_position.1001.exr"


def test_tiles_are_named_and_listed(tiled):
    folder, r = tiled
    numbers = [t["tile"] for t in r.tiles]
    assert len(numbers) >= 2 and numbers[:2] == [1001, 1002]
    assert numbers == [tile_number(k) for k in range(len(numbers))]
    assert r.uvmesh.report["tiles"] == numbers
    names = sorted(os.listdir(folder))
    want = [f"t.{n}.png" for n in numbers] + [f"t_mask.{n}.png" for n in numbers]
    assert names == sorted(want + ["t.obj", "t.mtl"])
    assert r.resolution == (TILE, TILE)
    assert abs(r.uvmesh.report["texel_density"] - DENSITY) < 0.05 * DENSITY
    summary = r.summary()["udim"]["tiles"]
    assert [t["tile"] for t in summary] == numbers
    json.dumps(r.summary())


def test_uvs_lie_in_their_tiles_and_no_chart_crosses_one(tiled):
    folder, r = tiled
    uvm = load_mesh(str(folder / "t.obj"))
    tri = uvm.uvs[uvm.faces]  # (F, 3, 2)
    cell = np.floor(tri).astype(int)
    # all three corners of a face in one tile: u in [k, k + 1)
    assert (cell == cell[:, :1]).all()
    k = cell[:, 0, 0] + 10 * cell[:, 0, 1]
    assert set(k.tolist()) == set(range(len(r.tiles)))
    assert (cell[:, 0, 0] < 10).all() and (cell >= 0).all()
    # a vertex is shared only within its chart: no vertex of two tiles
    vt = np.full(r.uvmesh.uvs.shape[0], -1)
    ft = np.floor(r.uvmesh.uvs[r.uvmesh.faces].mean(axis=1)).astype(int)
    ft = ft[:, 0] + 10 * ft[:, 1]
    for corner in range(3):
        v = r.uvmesh.faces[:, corner]
        assert ((vt[v] == -1) | (vt[v] == ft)).all()
        vt[v] = ft


def test_every_tile_is_covered_and_gets_its_gutter(tiled):
    folder, r = tiled
    for t in r.tiles:
        n = t["tile"]
        mask = read(folder / f"t_mask.{n}.png")[..., 0] > 127
        assert t["covered_texels"] == int(mask.sum()) > 0
        assert t["coverage"] == pytest.approx(mask.mean())
        color = read(folder / f"t.{n}.png")[..., :3]
        d = ndimage.distance_transform_cdt(~mask, metric="chessboard")
        gutter = (d >= 1) & (d <= MARGIN)
        assert gutter.any()
        # --lighting none: a gutter texel continues its triangle's bricks, so
        # it is brick or mortar exactly (the fill beyond it blends)
        pix = color[gutter]
        ok = (pix == BRICK).all(axis=1) | (pix == MORTAR).all(axis=1)
        assert ok.all(), f"tile {n}: {int((~ok).sum())} gutter texels not filled"


def test_mtl_names_the_udim_pattern(tiled):
    folder, _ = tiled
    mtl = (folder / "t.mtl").read_text()
    assert "map_Kd t.<UDIM>.png\n" in mtl


def test_one_tile_when_everything_fits(donut, tmp_path):
    r = baker.bake(donut, tmp_path / "a.png", texel_density=4, resolution=TILE,
                   margin=MARGIN, uv="unwrap", udim=True, cache=False)
    assert [t["tile"] for t in r.tiles] == [1001]
    assert sorted(os.listdir(tmp_path)) == ["a.1001.png", "a.mtl", "a.obj"]
    # --resolution alone: the single-tile pack's density, so one tile
    r = baker.bake(donut, tmp_path / "b.png", resolution=TILE, margin=MARGIN, uv="unwrap",
                   udim=True, cache=False)
    assert [t["tile"] for t in r.tiles] == [1001] and r.tiles[0]["coverage"] > 0.2
    assert (tmp_path / "b.1001.png").exists()


def test_more_than_100_tiles_refused_up_front(donut, tmp_path):
    with pytest.raises(BakeInputError, match=rf"needs \d+ tiles .*at most {MAX_TILES}"):
        baker.bake(donut, tmp_path / "a.png", texel_density=300, resolution=16,
                   margin=0, uv="unwrap", udim=True, cache=False)
    assert os.listdir(tmp_path) == []


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "baker.cli", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_glb_refused_and_density_beyond_a_texture_allowed(tmp_path):
    mesh = os.path.join(os.path.dirname(os.path.dirname(__file__)), "meshes", "torus.obj")
    p = cli(mesh, "--out", "t.png", "--udim", "--mesh-out", "t.glb", "--resolution", "64",
            cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "--udim" in lines[0] and "glTF" in lines[0]
    assert os.listdir(tmp_path) == []
    # past 32768 a side without --udim; with it the side is no limit (here a
    # chart larger than a 8192^2 tile is, after charting)
    p = cli(mesh, "--out", "t.png", "--udim", "--texel-density", "20000",
            "--resolution", "8192", cwd=tmp_path)
    assert p.returncode == 2 and "8192x8192 tile" in p.stderr and "32768" not in p.stderr
    # a preview is drawn from the tiles (test_preview.py), but not over one of them
    p = cli(mesh, "--out", "t.png", "--udim", "--preview", "t.1002.png", cwd=tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "would overwrite an output" in p.stderr
    p = cli(mesh, "--out", "t.png", "--texel-density", "20000", cwd=tmp_path)
    assert p.returncode == 2 and "32768" in p.stderr
    assert os.listdir(tmp_path) == []


def test_batch_collides_with_a_tile(tmp_path, capsys):
    from test_batch import make_manifest
    from test_batch_pipeline import meshes

    from baker.cli import main as cli_main

    meshes(tmp_path, 1)
    manifest = make_manifest(tmp_path, [
        {"mesh": "meshes/m0.obj", "out": "out/a.png", "udim": True},
        {"mesh": "meshes/m0.obj", "out": "out/a.1003.png", "no_mesh_out": True}])
    assert cli_main(["batch", manifest, "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--udim" in err[0] and "out/a.1003.png" in err[0], err
    assert not os.path.exists(tmp_path / "out")


def test_past_32768_a_side_is_tiles_not_a_refusal():
    from baker.unwrap.density import first_side
    from baker.unwrap.udim import check_area

    area, density = 1.0, 40000.0  # 40000 texels a side with every texel covered
    with pytest.raises(BakeInputError, match="32768"):
        first_side(area, density)
    check_area(area, density, 8192, 8192)  # 24 tiles' worth: allowed
    with pytest.raises(BakeInputError, match=f"needs 1526 tiles .*at most {MAX_TILES}"):
        check_area(area, density, 1024, 1024)


def test_a_failing_tile_leaves_no_file(donut, tmp_path, monkeypatch):
    import importlib

    bake_mod = importlib.import_module("baker.bake")

    real, calls = bake_mod.shade_one, []

    def second_fails(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("tile 1002 failed")
        return real(*args, **kwargs)

    monkeypatch.setattr(bake_mod, "shade_one", second_fails)
    with pytest.raises(RuntimeError, match="1002"):
        baker.bake(donut, tmp_path / "t.png", texel_density=DENSITY, resolution=TILE,
                   margin=MARGIN, uv="unwrap", udim=True, cache=False)
    assert os.listdir(tmp_path) == []  # tile 1001 was staged, never renamed in


def test_aa_and_float_outputs_per_tile(donut, tmp_path):
    r = baker.bake(donut, tmp_path / "t.png", texel_density=DENSITY, resolution=TILE,
                   margin=MARGIN, uv="unwrap", udim=True, cache=False, aa="ssaa:4",
                   outputs="color,position")
    for t in r.tiles:
        n = t["tile"]
        assert t["outputs"] == [str(tmp_path / f"t.{n}.png"),
                                str(tmp_path / f"t_position.{n}.exr")]
        assert all(os.path.exists(f) for f in t["outputs"])


def test_tiles_the_gutters_mostly_fill_are_warned_of(tiled):
    # the donut's tiles are well filled: no warning; 400 separate small
    # triangles (each its own chart, each with its gutter) are not
    _, r = tiled
    assert r.summary()["unwrap"]["warning"] is None
    assert not any("UDIM tiles" in w for w in r.summary()["warnings"])
    rng = np.random.default_rng(1)
    centres = rng.uniform(0.0, 4.0, (400, 3)) * (1, 1, 0)
    tri = np.array([[0.0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]])
    pos = (centres[:, None, :] + tri).reshape(-1, 3)
    bits = build_mesh(pos, np.arange(len(pos)).reshape(-1, 3), np.tile([0.0, 0, 1], (len(pos), 1)))
    r = baker.bake(bits, None, texel_density=DENSITY * 10, resolution=TILE, margin=MARGIN,
                   uv="unwrap", udim=True, cache=False)
    warning = r.summary()["unwrap"]["warning"]
    assert len(r.tiles) > 2 and warning is not None
    assert "full 64x64 UDIM tiles" in warning and "lower --margin" in warning
    assert warning in r.summary()["warnings"]


def test_file_uvs_kept_under_udim_and_a_density(tmp_path):
    """--udim --texel-density with the file's UVs kept (a cube with its own
    atlas): the tiles come from the file's UVs at --resolution, and a note
    says the density was not applied (it raised KeyError 'resolution')."""
    import trimesh

    from baker.samples import uv_cube

    p, n, f, uv = uv_cube()
    mesh = tmp_path / "cube.obj"
    trimesh.Trimesh(p, f, vertex_normals=n, visual=trimesh.visual.TextureVisuals(uv=uv),
                    process=False).export(mesh)
    run = cli(str(mesh), "--out", "x.png", "--udim", "--texel-density", "60", "--resolution",
              "64", "--no-mesh-out", "--json", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "internal error" not in run.stderr
    assert "--texel-density 60 not applied" in run.stderr
    report = json.loads(run.stdout)
    assert [t["tile"] for t in report["udim"]["tiles"]] == [1001]
    assert sorted(n for n in os.listdir(tmp_path) if n.startswith("x")) == ["x.1001.png"]
    assert read(tmp_path / "x.1001.png").shape[:2] == (64, 64)


def test_an_obj_with_udim_tiles_says_blender_does_not_read_them(tmp_path):
    """--udim writing an OBJ: a note (stderr and --json) that Blender's OBJ
    importer does not read <UDIM> in map_Kd, pointing to --mesh-out X.usda;
    a USD layer gets no such note."""
    mesh = os.path.join(os.path.dirname(os.path.dirname(__file__)), "meshes", "plane.obj")
    args = ("--out", "t.png", "--udim", "--texel-density", "20", "--resolution", "64",
            "--json")
    run = cli(mesh, *args, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    notes = [w for w in json.loads(run.stdout)["warnings"] if "<UDIM>" in w]
    assert len(notes) == 1 and "Blender" in notes[0] and "--mesh-out t.usda" in notes[0]
    assert notes[0] in run.stderr
    with open(tmp_path / "t.mtl") as fh:
        assert "map_Kd t.<UDIM>.png" in fh.read()
    run = cli(mesh, *args, "--mesh-out", "u.usda", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert not [w for w in json.loads(run.stdout)["warnings"] if "<UDIM>" in w]


def test_udim_tiles_take_the_turned_layout_where_it_needs_fewer():
    """pack_tiles lays the boxes out as they lie and every chart turned a
    quarter (skyline_pack's two layouts) and keeps the one with fewer tiles
    (a tie: as they lie); either way the density is the one asked for,
    windings stay, no texel of a tile is claimed twice; on some of these
    chart sets the turned layout takes fewer tiles."""
    from test_pack import _signed_areas, _slivers

    from baker.reference.kernels import raster_coverage_count
    from baker.unwrap.layouts import _tile_layout, chart_cells, chart_sides, pack_tiles

    turned_won = 0
    for seed in range(8):
        charts = _slivers(200, seed)
        sides = chart_sides(charts)[0]
        nx, ny = chart_cells(sides[:, 0] * 18.0), chart_cells(sides[:, 1] * 18.0)
        lying = _tile_layout(nx, ny, 62, 62, 4)[2]  # 64 less the edges, 2 * margin
        turned = _tile_layout(ny, nx, 62, 62, 4)[2]
        uvs, tile, n = pack_tiles(charts, 18.0, 64, 64, 2)
        assert n == min(lying, turned) and tile.max() == n - 1
        turned_won += turned < lying
        assert (_signed_areas(uvs, charts.faces) > 0).all()
        for t in range(n):
            faces = charts.faces[tile[charts.chart] == t]
            assert raster_coverage_count(uvs, faces, 64, 64).max() <= 1
        # the density: each chart's box at 18 texels a unit, turned or not
        span = np.ptp(uvs[charts.faces].reshape(len(charts.chart), -1, 2), axis=1) * 64
        got = np.sort(span, axis=1)
        want = np.sort(sides[charts.chart] * 18.0, axis=1)
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    assert turned_won >= 1
