"""`bake bench --vs-blender`: Blender's side of the comparison.

Blender (bpy) is not a dependency: the tests that run it skip unless
$BAKER_BLENDER_PYTHON names an interpreter that imports bpy (the README
says how to make one). What needs no Blender is tested always: the
arguments, the refusal without bpy, and the worker's block average (the
worker imported with a stand-in bpy module, since it imports bpy first).
"""

import importlib.util
import json
import os
import subprocess
import sys
import types

import numpy as np
import pytest

from baker.bench.blender import WORKER, parse_configs
from baker.cli import main
from baker.errors import BakeInputError


def _worker_module(monkeypatch):
    # a stand-in bpy only while the worker is imported: block_mean needs none
    monkeypatch.setitem(sys.modules, "bpy", types.ModuleType("bpy"))
    spec = importlib.util.spec_from_file_location("_blender_worker_under_test", WORKER)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_block_mean_counts_only_baked_pixels(monkeypatch):
    mod = _worker_module(monkeypatch)
    k, n = 4, 3
    rng = np.random.default_rng(1)
    rgba = np.zeros((n * k, n * k, 4))
    rgba[..., :3] = rng.random((n * k, n * k, 3))
    rgba[..., 3] = rng.random((n * k, n * k)) > 0.3
    rgba[:k, :k, 3] = 0  # texel (0, 0): nothing baked
    out = mod.block_mean(rgba, k)
    assert out.shape == (n, n, 4) and out.dtype == np.float32
    for i in range(n):
        for j in range(n):
            block = rgba[i * k:(i + 1) * k, j * k:(j + 1) * k].reshape(-1, 4)
            baked = block[block[:, 3] > 0.5]
            assert out[i, j, 3] == pytest.approx(len(baked) / k**2)
            want = baked[:, :3].mean(axis=0) if len(baked) else np.zeros(3)
            np.testing.assert_allclose(out[i, j, :3], want, rtol=1e-6, atol=1e-7)
    assert out[0, 0, 3] == 0


def test_configs_parse_and_refuse():
    assert parse_configs("1x1, 4x16") == [(1, 1), (4, 16)]
    assert parse_configs(None)[0] == (1, 1)
    for bad in ("4", "0x16", "4x0", "ax2", "17x1"):
        with pytest.raises(BakeInputError):
            parse_configs(bad)


def test_vs_blender_without_bpy_is_exit_2_before_the_sweep(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("BAKER_BLENDER_PYTHON", raising=False)
    if importlib.util.find_spec("bpy") is not None:
        pytest.skip("bpy imports here")
    out = tmp_path / "b"
    assert main(["bench", "--out", str(out), "--quick", "--vs-blender"]) == 2
    err = capsys.readouterr().err
    assert "pip install bpy" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()  # refused before anything ran
    # an interpreter that lacks bpy is named as such
    assert main(["bench", "--out", str(out), "--vs-blender", "--blender-python",
                 sys.executable]) == 2
    assert "cannot import bpy" in capsys.readouterr().err
    assert main(["bench", "--out", str(out), "--blender-configs", "1x1"]) == 2


BLENDER = os.environ.get("BAKER_BLENDER_PYTHON")
needs_blender = pytest.mark.skipif(not BLENDER, reason="set BAKER_BLENDER_PYTHON to an "
                                   "interpreter with bpy (pip install bpy)")


@needs_blender
def test_blender_recipe_is_the_books_brick(tmp_path):
    """Blender's Brick Texture recipe at one sample a texel lands on the
    same texels as `bake --aa none` (both point-sample the texel centre):
    the recipe is the book's pattern, not a look-alike. Tolerance: 1 % of
    the texels may differ (a point sample on a mortar edge can fall either
    way in float32), and Blender leaves at most a few border texels unbaked."""
    from baker.bench.blender import plane_case, read_exr_rgb
    from baker.bench.cases import mesh_dir

    case = plane_case("plane-rotated", 64, mesh_dir(), str(tmp_path))
    npy = tmp_path / "b.npy"
    proc = subprocess.run([BLENDER, WORKER, "bake", case["npz"], str(npy), "--resolution",
                           "64", "--colors", case["colors"]], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1])["seconds_op"] > 0
    exr = tmp_path / "o.exr"
    assert main([case["obj"], "--out", str(exr), "--resolution", "64", "--uv", "keep",
                 "--lighting", "none", "--aa", "none", "--no-cache", "--no-mesh-out",
                 "--float", "--raw", "--quiet"]) == 0
    ours = read_exr_rgb(str(exr))
    theirs = np.load(npy)
    both = case["mask"] & (theirs[..., 3] > 0)
    assert both.sum() >= case["mask"].sum() - 8
    differ = np.abs(ours[both] - theirs[..., :3][both]).max(axis=1) > 1e-5
    assert differ.mean() < 0.01


def test_cold_atlas_quality_sees_overlap_and_stretch():
    """The cold table's quality figures (baker/bench/cold.py): a texel under
    two triangles is counted, a chart stretched 2:1 reads anisotropy 2, and
    the coverage is the raster's."""
    from baker.bench.cold import atlas_quality

    positions = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    square = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]])
    q = atlas_quality(square, faces, positions, 32)
    assert q["overlapped_texels"] == 0 and abs(q["anisotropy"] - 1.0) < 1e-12
    assert abs(q["coverage"] - 0.25) < 0.01
    stretched = square * [1.0, 0.5]
    assert abs(atlas_quality(stretched, faces, positions, 32)["anisotropy"] - 2.0) < 1e-9
    folded = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.5, 0.0]])  # 2nd over the 1st
    assert atlas_quality(folded, faces, positions, 32)["overlapped_texels"] > 0


def test_cold_table_and_monotone_rule():
    from baker.bench.cold import monotone, table

    def row(tool, res, secs):
        return {"mesh": "m", "resolution": res, "tool": tool, "seconds": secs,
                "unwrap_seconds": 1.0, "triangles": 10, "peak_gb": 0.1, "anisotropy": 1.0,
                "coverage": 0.5, "density_spread": 1.1, "overlapped_texels": 0}

    rows = [row("bake", 1024, 2.0), row("blender", 1024, 4.0), row("bake", 2048, 3.0)]
    assert monotone(rows) == {"m": True}
    assert "| 0.50 |" in table(rows)  # ours over Blender's at 1024
    assert monotone(rows + [row("bake", 4096, 2.5)]) == {"m": False}


def test_cold_rows_warm_each_tool_first_then_take_the_median(monkeypatch):
    """One untimed process of each tool before any row (the first process
    reads everything from disk), then the median of --runs, the tools
    alternating, every run's seconds kept."""
    from baker.bench import cold

    calls, secs = [], {"bake": iter([9.0, 3.0, 1.0, 2.0]), "blender": iter([8.0, 5.0, 7.0, 6.0])}

    def fake(tool):
        def run(path, res, *rest):
            calls.append((tool, res))
            return {"tool": tool, "seconds": next(secs[tool]), "peak_gb": 0.1,
                    "unwrap_seconds": 0.5, "triangles": 2, "anisotropy": 1.0, "coverage": 0.5}
        return run

    monkeypatch.setattr(cold, "mesh_file", lambda name, tmp: "m.obj")
    monkeypatch.setattr(cold, "mesh_arrays", lambda path, tmp: "m.npz")
    monkeypatch.setattr(cold, "ours", fake("bake"))
    monkeypatch.setattr(cold, "blender", fake("blender"))
    rows = cold.cold_rows(["skull"], [2048], "python", log=lambda m: None, runs=3)
    assert calls == [("bake", 2048), ("blender", 2048)] + [("bake", 2048), ("blender", 2048)] * 3
    assert [(r["tool"], r["seconds"]) for r in rows] == [("bake", 2.0), ("blender", 6.0)]
    assert rows[0]["runs_seconds"] == [3.0, 1.0, 2.0]  # the warm-up's 9 s left out
    with pytest.raises(BakeInputError, match="at least 1"):
        cold.cold_rows(["skull"], [1024], None, runs=0)


def test_cold_rounds_run_every_resolution_in_alternating_order(monkeypatch):
    """Each round runs every resolution (reversed every other round), so a
    drift of the machine's speed falls on all of a mesh's rows alike: here
    a machine getting slower by one second a process leaves the two
    medians one second apart, where running one resolution's rounds after
    the other's would put them three apart."""
    from baker.bench import cold

    calls, clock = [], iter(range(1, 100))

    def run(path, res, *rest):
        calls.append(res)
        return {"tool": "bake", "seconds": float(next(clock)), "peak_gb": 0.1,
                "unwrap_seconds": 0.5, "triangles": 2, "anisotropy": 1.0, "coverage": 0.5}

    monkeypatch.setattr(cold, "mesh_file", lambda name, tmp: "m.obj")
    monkeypatch.setattr(cold, "ours", run)
    rows = cold.cold_rows(["skull"], [1024, 2048], None, log=lambda m: None, runs=3)
    assert calls == [1024] + [1024, 2048, 2048, 1024, 1024, 2048]  # the warm-up first
    assert [r["runs_seconds"] for r in rows] == [[2.0, 5.0, 6.0], [3.0, 4.0, 7.0]]
    assert [r["seconds"] for r in rows] == [5.0, 4.0]


def test_a_cold_mesh_may_be_a_users_file(tmp_path, monkeypatch):
    """A path names a mesh file of the user's: both tools get it as `bake`
    loads it, an OBJ of positions and triangles only (no UVs, so both
    unwrap), and its rows are named by the file; an unknown name that is
    no file is refused."""
    from conftest import MESHES

    from baker.bench import cold
    from baker.io.mesh import load_mesh

    src = f"{MESHES}/torus.obj"  # it has UVs: the cold copy must not
    obj = cold.mesh_file(src, str(tmp_path))
    text = open(obj).read()
    assert "vt " not in text and "vn " not in text
    a, b = load_mesh(obj), load_mesh(src)
    assert a.uvs is None and np.array_equal(a.faces, b.faces)
    assert np.array_equal(a.positions, b.positions)  # repr round-trips float64
    seen = []
    monkeypatch.setattr(cold, "ours", lambda path, res, tmp: seen.append(path) or {
        "tool": "bake", "seconds": 1.0, "peak_gb": 0.1, "unwrap_seconds": 0.5, "triangles": 2,
        "anisotropy": 1.0, "coverage": 0.5})
    kept = []
    rows = cold.cold_rows([src, f"{MESHES}/plane.obj"], [256], None, log=lambda m: None,
                          keep=lambda rows: kept.append([r["mesh"] for r in rows]))
    assert [r["mesh"] for r in rows] == ["torus.obj", "plane.obj"]
    # each mesh's rows are kept as it finishes, not only at the end
    assert kept == [["torus.obj"], ["torus.obj", "plane.obj"]]
    assert seen and all(p.endswith(("-torus.obj", "-plane.obj")) for p in seen)
    with pytest.raises(BakeInputError, match="paths of mesh files"):
        cold.cold_rows([str(tmp_path / "missing.obj")], [256], None)


def test_displaced_icosphere_is_the_issues_mesh():
    from baker.bench.cold import displaced_icosphere

    positions, faces = displaced_icosphere(subdivisions=2)
    assert faces.shape == (320, 3)
    r = np.linalg.norm(positions, axis=1)
    assert 0.93 < r.min() < r.max() < 1.07 and r.std() > 0.005  # displaced, by <= 0.07


def test_cold_refuses_the_sweeps_options(tmp_path, capsys):
    assert main(["bench", "--cold", "--quick", "--out", str(tmp_path / "c")]) == 2
    assert "--cold" in capsys.readouterr().err
    assert main(["bench", "--cold", "--meshes", "teapot", "--blender-python", sys.executable,
                 "--out", str(tmp_path / "c")]) == 2
    assert not (tmp_path / "c").exists()


@needs_blender
def test_blender_cold_process_unwraps_and_bakes(tmp_path):
    """The cold worker imports the OBJ, unwraps it with Smart UV, bakes and
    saves a PNG, and hands back its atlas: every corner a UV in [0, 1]."""
    import trimesh

    obj = tmp_path / "box.obj"
    trimesh.creation.box().export(str(obj), include_normals=False, include_texture=False)
    png, npz = tmp_path / "b.png", tmp_path / "b.npz"
    proc = subprocess.run([BLENDER, WORKER, "cold", str(obj), str(png), str(npz),
                           "--resolution", "64", "--colors", "1,0.3,0.2,0.85,0.86,0.84"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1])["seconds_smart_uv"] > 0
    assert png.stat().st_size > 0
    with np.load(npz) as f:
        uvs, pos = f["loop_uvs"], f["loop_positions"]
    assert uvs.shape == (12, 3, 2) and pos.shape == (12, 3, 3)
    assert uvs.min() >= 0 and uvs.max() <= 1


def test_cold_peak_rss_is_the_commands_own_not_the_bench_process():
    """A forked child's ru_maxrss starts at its parent's RSS: the bench holds
    big meshes, so the peak it reports must come from a small launcher."""
    from baker.bench.cold import peak_rss

    held = np.ones(300_000_000 // 8)  # the bench holding 300 MB
    held[::4096] = 2.0  # touched, so resident
    wall, gb, out = peak_rss([sys.executable, "-c", "import numpy; a = numpy.ones(2_500_000); "
                              "a[::512] = 2; print('done')"])
    assert out.strip() == "done" and wall > 0
    assert 0.02 < gb < 0.2, gb  # the child's ~20 MB array and numpy, not the 300 MB
    with pytest.raises(BakeInputError, match="exited 3"):
        peak_rss([sys.executable, "-c", "import sys; sys.exit(3)"])
    del held
