"""Where a written UV mesh's vertices sit (baker/io/frames.py): far from the
origin the vertices are stored relative to their centre and the node (glTF)
or xform (USD, double) holds the offset; a GLB from a Z-up centimetre USD
stage is converted to glTF's Y up in metres, an OBJ keeps the stage's
coordinates and says so."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

import baker
from baker.io.mesh import load_mesh

FAR = np.array([1e6, -2e6, 1.5e6])


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "baker.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def far_obj(tmp_path_factory):
    """An icosphere 1.87 across at (1e6, -2e6, 1.5e6), as an OBJ (exact)."""
    folder = tmp_path_factory.mktemp("far")
    ball = trimesh.creation.icosphere(2, radius=0.935)
    ball.apply_translation(FAR)
    path = folder / "far.obj"
    path.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in ball.vertices)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in ball.faces))
    return path


def _error(written, baked) -> float:
    """The largest distance from a vertex read back (world space) to the
    nearest vertex baked (float64)."""
    return float(cKDTree(baked).query(written)[0].max())


@pytest.mark.parametrize("ext", [".glb", ".usda", ".usdc"])
def test_far_vertices_stay_exact_to_float32(far_obj, tmp_path, ext):
    out = tmp_path / f"m{ext}"
    r = baker.bake(far_obj, tmp_path / "t.png", mesh_out=out, resolution=64, cache=False)
    baked = r.uvmesh.positions
    back = load_mesh(out).positions
    extent = float(np.ptp(baked, axis=0).max())
    # float32 vertices near their own origin: within a few ulps of the extent
    # (stored at 1e6 they were off by up to 0.06)
    assert _error(back, baked) <= 8 * 2.0 ** -24 * extent
    offset = r.summary()["mesh_coordinates"]["offset"]
    assert np.allclose(offset, FAR, atol=0.1)


def test_far_glb_and_usd_hold_the_offset_in_the_node(far_obj, tmp_path):
    from pxr import Usd, UsdGeom

    baker.bake(far_obj, tmp_path / "t.png", mesh_out=tmp_path / "m.usda", resolution=64,
               cache=False)
    stage = Usd.Stage.Open(str(tmp_path / "m.usda"))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/baked/mesh"))
    ops = mesh.GetOrderedXformOps()
    assert [op.GetOpType() for op in ops] == [UsdGeom.XformOp.TypeTranslate]
    assert ops[0].GetPrecision() == UsdGeom.XformOp.PrecisionDouble
    points = np.asarray(mesh.GetPointsAttr().Get())
    assert np.abs(points).max() < 1.0  # relative to the centre
    baker.bake(far_obj, tmp_path / "t.png", mesh_out=tmp_path / "m.glb", resolution=64,
               cache=False)
    scene = trimesh.load(tmp_path / "m.glb", process=False)
    (geom,) = scene.geometry.values()
    assert np.abs(geom.vertices).max() < 1.0
    transform, _ = scene.graph[scene.graph.nodes_geometry[0]]
    assert np.allclose(transform[:3, 3], FAR, atol=0.1)


def test_near_meshes_are_written_as_before(tmp_path):
    """An object near the origin keeps its vertices as they are, node and
    xform untouched, and --json says nothing of its coordinates."""
    mesh = os.path.join(os.path.dirname(os.path.dirname(__file__)), "meshes", "torus.obj")
    r = baker.bake(mesh, tmp_path / "t.png", mesh_out=tmp_path / "m.glb", resolution=64,
                   cache=False)
    assert "mesh_coordinates" not in r.summary()
    scene = trimesh.load(tmp_path / "m.glb", process=False)
    transform, _ = scene.graph[scene.graph.nodes_geometry[0]]
    assert np.array_equal(transform, np.eye(4))


@pytest.fixture(scope="module")
def zcm_stage(tmp_path_factory):
    """A Z-up, centimetre USD stage: a 20 cm box resting on z = 0 at x = 50."""
    from pxr import Gf, Usd, UsdGeom, Vt

    path = tmp_path_factory.mktemp("zcm") / "set.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Z")
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    xf = UsdGeom.Xform.Define(stage, "/World/box")
    xf.AddTranslateOp().Set(Gf.Vec3d(50, 0, 10))
    box = trimesh.creation.box(extents=(20, 20, 20))
    mesh = UsdGeom.Mesh.Define(stage, "/World/box/geo")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(box.vertices, np.float32)))
    mesh.CreateFaceVertexCountsAttr([3] * len(box.faces))
    mesh.CreateFaceVertexIndicesAttr(box.faces.reshape(-1).tolist())
    stage.Save()
    return path


def test_glb_from_a_z_up_centimetre_stage_is_y_up_metres(zcm_stage, tmp_path):
    run = _cli(str(zcm_stage), "--out", "t.png", "--resolution", "64", "--mesh-out", "t.glb",
               "--json", "--no-cache", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)["mesh_coordinates"]
    assert report == {"up_axis": "Y", "meters_per_unit": 1.0,
                      "converted_from": {"up_axis": "Z", "meters_per_unit": 0.01},
                      "layout": "scene", "objects": ["/World/box/geo"]}
    p = load_mesh(tmp_path / "t.glb").positions
    # the box 0.2 m across, resting on y = 0 (the stage's z = 0), at x = 0.5 m
    assert np.allclose(p.min(axis=0), [0.4, 0.0, -0.1], atol=1e-6)
    assert np.allclose(p.max(axis=0), [0.6, 0.2, 0.1], atol=1e-6)


def test_obj_and_usd_from_a_stage_keep_its_coordinates_and_say_so(zcm_stage, tmp_path):
    from pxr import Usd, UsdGeom

    run = _cli(str(zcm_stage), "--out", "t.png", "--resolution", "64", "--json", "--no-cache",
               cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    report = summary["mesh_coordinates"]
    assert report["up_axis"] == "Z" and report["meters_per_unit"] == 0.01
    assert "OBJ" in report["kept"]
    assert any("t.obj keeps the source's coordinates (Z up, 0.01 m" in w
               for w in summary["warnings"])
    assert "t.obj keeps the source's coordinates" in run.stderr
    p = load_mesh(tmp_path / "t.obj").positions
    assert np.allclose(p.min(axis=0), [40, -10, 0], atol=1e-9)
    run = _cli(str(zcm_stage), "--out", "t.png", "--resolution", "64", "--mesh-out", "t.usda",
               "--json", "--no-cache", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["mesh_coordinates"] == {
        "up_axis": "Z", "meters_per_unit": 0.01, "layout": "scene",
        "objects": ["/World/box/geo"]}
    stage = Usd.Stage.Open(str(tmp_path / "t.usda"))
    assert UsdGeom.GetStageUpAxis(stage) == "Z"
    assert UsdGeom.GetStageMetersPerUnit(stage) == 0.01
