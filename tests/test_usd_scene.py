"""A USD scene's UV mesh keeps the scene (baker/io/usd.py uv_scene_stage,
baker/io/mesh_writers.py): each source mesh its own object with its name,
parent and local transform, in USD, GLB and OBJ output, all sharing one
atlas and one material; --flatten writes the one mesh /baked/mesh."""

from __future__ import annotations

import json
import struct
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from baker.io.mesh import load_mesh

pxr = pytest.importorskip("pxr")

MESHES = ["/World/crate/geo", "/World/shelf/ball", "/World/post0/geo", "/World/post1/geo"]


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "baker.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """Three objects: a crate under a translated Xform, a ball with its own
    translate under a rotated Xform, and a post instanced twice (a class
    prototype, two instanceable references)."""
    from pxr import Gf, Usd, UsdGeom, Vt

    path = tmp_path_factory.mktemp("scene") / "set.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Y")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)  # (unauthored, USD reads centimetres)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())

    def mesh(at, tm):
        m = UsdGeom.Mesh.Define(stage, at)
        m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(tm.vertices, np.float32)))
        m.CreateFaceVertexCountsAttr([3] * len(tm.faces))
        m.CreateFaceVertexIndicesAttr(tm.faces.reshape(-1).tolist())
        return m

    UsdGeom.Xform.Define(stage, "/World/crate").AddTranslateOp().Set(Gf.Vec3d(-1.2, 0, 0))
    mesh("/World/crate/geo", trimesh.creation.box(extents=(0.8, 0.8, 0.8)))
    shelf = UsdGeom.Xform.Define(stage, "/World/shelf")
    shelf.AddRotateYOp().Set(30.0)
    shelf.AddTranslateOp().Set(Gf.Vec3d(0.5, 0, 0))
    ball = mesh("/World/shelf/ball", trimesh.creation.icosphere(2, radius=0.5))
    ball.AddTranslateOp().Set(Gf.Vec3d(0, 0.2, 0))
    stage.CreateClassPrim("/Protos")
    UsdGeom.Xform.Define(stage, "/Protos/post")
    mesh("/Protos/post/geo", trimesh.creation.cylinder(radius=0.2, height=1.0, sections=12))
    for k, x in enumerate((1.6, 2.2)):
        inst = UsdGeom.Xform.Define(stage, f"/World/post{k}")
        inst.AddTranslateOp().Set(Gf.Vec3d(x, 0, 0))
        inst.GetPrim().GetReferences().AddInternalReference("/Protos/post")
        inst.GetPrim().SetInstanceable(True)
    stage.Save()
    return path


def _world_points(stage, path):
    from pxr import Usd, UsdGeom

    prim = stage.GetPrimAtPath(path)
    pts = np.asarray(UsdGeom.Mesh(prim).GetPointsAttr().Get(), np.float64)
    xf = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(
        Usd.TimeCode.Default()), np.float64)
    return pts @ xf[:3, :3] + xf[3, :3]


def _pixels(path):
    import OpenImageIO as oiio

    return oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8)


def _bake(scene, tmp_path, mesh_out, *extra):
    run = _cli(str(scene), "--out", "t.png", "--resolution", "128", "--mesh-out", mesh_out,
               "--json", "--no-cache", *extra, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout), run.stderr


@pytest.mark.parametrize("ext", [".usda", ".usdc"])
def test_usd_keeps_names_parents_and_local_transforms(scene, tmp_path, ext):
    from pxr import Usd, UsdGeom, UsdShade

    summary, stderr = _bake(scene, tmp_path, f"m{ext}")
    assert summary["mesh_coordinates"]["layout"] == "scene"
    assert summary["mesh_coordinates"]["objects"] == MESHES
    assert any("2 instanced meshes" in w for w in summary["warnings"])
    src = Usd.Stage.Open(str(scene))
    out = Usd.Stage.Open(str(tmp_path / f"m{ext}"))
    assert out.GetDefaultPrim().GetPath() == "/World"
    materials = set()
    for path in MESHES:
        prim = out.GetPrimAtPath(path)
        assert prim.IsA(UsdGeom.Mesh), path
        for p in (path, path.rsplit("/", 1)[0]):  # the mesh and its parent
            a = UsdGeom.Xformable(src.GetPrimAtPath(p)).GetLocalTransformation()
            b = UsdGeom.Xformable(out.GetPrimAtPath(p)).GetLocalTransformation()
            assert np.allclose(np.array(a), np.array(b), atol=1e-12), p
        # world-space vertices as the source's (float32 points)
        want, got = _world_points(src, path), _world_points(out, path)
        assert cKDTree(want).query(got)[0].max() < 1e-6
        assert cKDTree(got).query(want)[0].max() < 1e-6
        binding = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]
        materials.add(str(binding.GetPath()))
    assert materials == {"/World/Looks/brick"}
    assert not out.GetPrimAtPath("/baked")


def test_glb_keeps_the_scene_with_one_material(scene, tmp_path):
    _bake(scene, tmp_path, "m.glb")
    data = (tmp_path / "m.glb").read_bytes()
    n = struct.unpack("<I", data[12:16])[0]
    gltf = json.loads(data[20:20 + n])
    assert len(gltf["materials"]) == 1 and len(gltf["images"]) == 1
    assert len(gltf["meshes"]) == 4
    nodes = {node["name"]: node for node in gltf["nodes"]}
    for name in ("World", "crate", "shelf", "ball", "post0", "post1"):
        assert name in nodes
    kids = [gltf["nodes"][k]["name"] for k in nodes["shelf"]["children"]]
    assert kids == ["ball"]
    # every object where the source has it, in world space
    src = load_mesh(scene).positions
    got = load_mesh(tmp_path / "m.glb").positions
    assert cKDTree(src).query(got)[0].max() < 1e-6
    assert cKDTree(got).query(src)[0].max() < 1e-6


def test_obj_has_one_object_per_mesh(scene, tmp_path):
    _bake(scene, tmp_path, "m.obj")
    text = (tmp_path / "m.obj").read_text()
    names = [line[2:] for line in text.splitlines() if line.startswith("o ")]
    assert names == ["World/crate/geo", "ball", "World/post0/geo", "World/post1/geo"]
    loaded = trimesh.load(tmp_path / "m.obj", process=False, group_material=False,
                          split_object=True)
    assert len(loaded.geometry) == 4


def test_flatten_writes_one_mesh_and_the_same_texture(scene, tmp_path):
    from pxr import Usd

    flat, _ = _bake(scene, tmp_path, "f.usda", "--flatten")
    assert flat["mesh_coordinates"]["layout"] == "flat"
    texture = _pixels(tmp_path / "t.png")
    stage = Usd.Stage.Open(str(tmp_path / "f.usda"))
    meshes = [str(p.GetPath()) for p in stage.Traverse() if p.GetTypeName() == "Mesh"]
    assert meshes == ["/baked/mesh"]
    _bake(scene, tmp_path, "s.usda")
    assert np.array_equal(_pixels(tmp_path / "t.png"), texture)  # one atlas, baked alike


def test_a_warm_cache_writes_the_same_scene(scene, tmp_path):
    """On a cache hit the scene comes from the file again: the same layer."""
    cache = str(tmp_path / "cache")
    texts = []
    for k in range(2):
        run = _cli(str(scene), "--out", "t.png", "--resolution", "64", "--mesh-out",
                   f"m{k}.usda", "--cache-dir", cache, "--json", cwd=tmp_path)
        assert run.returncode == 0, run.stderr
        assert json.loads(run.stdout)["cache"]["hit"] == (k == 1)
        texts.append((tmp_path / f"m{k}.usda").read_text())
    assert texts[0] == texts[1] and 'def Mesh "ball"' in texts[0]
