"""USD in and out (issue 14, feature 15): UV meshes written as .usda, .usdc
and .usdz pass OpenUSD's own validation and read back as written; USD
stages bake with their transforms; without usd-core, USD is bad input."""

import os
import sys
import zipfile

import numpy as np
import pytest
from conftest import MESHES

pxr = pytest.importorskip("pxr", reason="usd-core is in the test extra")
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade  # noqa: E402

import baker  # noqa: E402
from baker.cache.keys import file_digest  # noqa: E402
from baker.cli import main  # noqa: E402
from baker.io.mesh import load_mesh  # noqa: E402
from baker.io.usd import validation_errors  # noqa: E402

RES = 64
# (texture, UV mesh): every USD writer, and each way a .usdz gets its texture
OUTPUTS = [("t.png", "t.usda"), ("t.exr", "t.usdc"), ("z.exr", "z.usdz"),
           ("p.png", "p.usdz"), ("f.tif", "f.usdz")]


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    """The torus baked once per output pair (the geometry cached after the first)."""
    folder = tmp_path_factory.mktemp("usd")
    results = {}
    for tex, mesh_out in OUTPUTS:
        results[mesh_out] = baker.bake(os.path.join(MESHES, "torus.obj"), folder / tex,
                                       mesh_out=folder / mesh_out, resolution=RES, margin=2,
                                       cache_dir=folder / "cache")
    return folder, results


def texture_shader(path):
    stage = Usd.Stage.Open(str(path))
    mesh = stage.GetDefaultPrim().GetChild("mesh")
    material = UsdShade.MaterialBindingAPI(mesh).ComputeBoundMaterial()[0]
    surface = material.ComputeSurfaceSource()[0]
    source = surface.GetInput("diffuseColor").GetConnectedSource()[0]
    return stage, UsdGeom.Mesh(mesh), UsdShade.Shader(source.GetPrim())


def test_usda_round_trip_keeps_positions_uvs_normals_and_faces(baked):
    folder, results = baked
    uv = results["t.usda"].uvmesh
    md = load_mesh(folder / "t.usda")
    assert md.faces.shape == uv.faces.shape and md.positions.shape == uv.positions.shape
    np.testing.assert_array_equal(md.faces, uv.faces)
    np.testing.assert_allclose(md.positions, uv.positions, atol=1e-6)  # float32 in USD
    np.testing.assert_allclose(md.uvs, uv.uvs, atol=1e-7)
    np.testing.assert_allclose(md.normals, uv.normals, atol=1e-6)
    assert md.normals_from_file and not md.warnings


def test_usd_layers_hold_the_material_and_stage_metadata(baked):
    folder, _ = baked
    for name, texture, space in (("t.usda", "./t.png", "sRGB"), ("t.usdc", "./t.exr", "raw")):
        stage, mesh, tex = texture_shader(folder / name)
        assert UsdGeom.GetStageUpAxis(stage) == "Y"
        assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
        assert stage.GetDefaultPrim().GetPath() == "/baked"
        assert tex.GetIdAttr().Get() == "UsdUVTexture"
        assert tex.GetInput("file").Get().path == texture
        assert tex.GetInput("sourceColorSpace").Get() == space
        st = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
        assert st.GetInterpolation() == "vertex" and mesh.GetNormalsInterpolation() == "vertex"
        assert mesh.GetSubdivisionSchemeAttr().Get() == "none"


@pytest.mark.parametrize("name", [m for _, m in OUTPUTS])
def test_every_registered_usd_validator_passes(baked, name):
    folder, _ = baked
    assert validation_errors(str(folder / name)) == []


def test_usdz_packages_the_texture_reproducibly(baked, monkeypatch):
    folder, _ = baked
    for name, inside, space in (("z.usdz", "z.exr", "raw"), ("p.usdz", "p.png", "sRGB"),
                                ("f.usdz", "f.png", "sRGB")):
        with zipfile.ZipFile(folder / name) as z:
            assert z.namelist() == [name[:-1] + "c", inside]  # the layer first
            assert all(i.compress_type == zipfile.ZIP_STORED for i in z.infolist())
            packed = z.read(inside)
        if inside != "f.png":  # PNG and EXR go in as they are; TIFF as an 8-bit PNG
            assert packed == (folder / inside).read_bytes()
        stage, _, tex = texture_shader(folder / name)  # (prims live as long as their stage)
        assert tex.GetInput("sourceColorSpace").Get() == space
    before = (folder / "z.usdz").read_bytes()
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    baker.bake(os.path.join(MESHES, "torus.obj"), folder / "z.exr", mesh_out=folder / "z.usdz",
               resolution=RES, margin=2, cache_dir=folder / "cache")
    assert (folder / "z.usdz").read_bytes() == before
    assert not [f for f in os.listdir(folder) if ".tmp-" in f]


def write_stage(path, up="Z", meters=0.01):
    """A Z-up stage: a quad with faceVarying UVs under a moved and scaled
    Xform, and an invisible mesh and a guide that must not be baked."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, up)
    UsdGeom.SetStageMetersPerUnit(stage, meters)
    xf = UsdGeom.Xform.Define(stage, "/root")
    xf.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    xf.AddScaleOp().Set(Gf.Vec3d(2, 2, 2))
    stage.SetDefaultPrim(xf.GetPrim())
    quad = UsdGeom.Mesh.Define(stage, "/root/quad")
    quad.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    quad.CreateFaceVertexCountsAttr([4])
    quad.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    st = UsdGeom.PrimvarsAPI(quad).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                 UsdGeom.Tokens.faceVarying)
    st.Set([(0.1, 0.1), (0.9, 0.1), (0.9, 0.9), (0.1, 0.9)])
    for name, hide in (("hidden", "visibility"), ("guide", "purpose")):
        other = UsdGeom.Mesh.Define(stage, f"/root/{name}")
        other.CreatePointsAttr([(5, 5, 5), (6, 5, 5), (6, 6, 5)])
        other.CreateFaceVertexCountsAttr([3])
        other.CreateFaceVertexIndicesAttr([0, 1, 2])
        if hide == "visibility":
            other.MakeInvisible()
        else:
            other.CreatePurposeAttr("guide")
    stage.Save()


def test_a_usd_stage_bakes_with_its_transforms_and_units(tmp_path, capsys):
    write_stage(tmp_path / "quad.usda")
    md = load_mesh(tmp_path / "quad.usda")
    assert md.faces.shape == (2, 3)  # the quad as two triangles; hidden and guide left out
    expected = np.array([(1, 2, 3), (3, 2, 3), (3, 4, 3), (1, 4, 3)], float)
    np.testing.assert_allclose(md.positions, expected)
    np.testing.assert_allclose(md.uvs, [(0.1, 0.1), (0.9, 0.1), (0.9, 0.9), (0.1, 0.9)],
                               atol=1e-7)
    assert (np.cross(md.positions[md.faces[:, 1]] - md.positions[md.faces[:, 0]],
                     md.positions[md.faces[:, 2]] - md.positions[md.faces[:, 0]])[:, 2] > 0).all()
    out = tmp_path / "quad.png"
    assert main([str(tmp_path / "quad.usda"), "--out", str(out), "--resolution", "32",
                 "--uv", "keep", "--mesh-out", str(tmp_path / "baked.usda"), "--quiet"]) == 0
    stage = Usd.Stage.Open(str(tmp_path / "baked.usda"))
    assert UsdGeom.GetStageUpAxis(stage) == "Z" and UsdGeom.GetStageMetersPerUnit(stage) == 0.01
    assert validation_errors(str(tmp_path / "baked.usda")) == []


def test_a_changed_sublayer_changes_the_key(tmp_path):
    write_stage(tmp_path / "inner.usda")
    outer = Usd.Stage.CreateNew(str(tmp_path / "outer.usda"))
    outer.GetRootLayer().subLayerPaths.append("./inner.usda")
    outer.Save()
    del outer  # (else its sublayer stays open, and CreateNew refuses to replace it)
    before = file_digest(tmp_path / "outer.usda")
    write_stage(tmp_path / "inner.usda", meters=1.0)
    assert file_digest(tmp_path / "outer.usda") != before


@pytest.mark.parametrize("args", [
    ["torus.obj", "--out", "t.png", "--mesh-out", "t.usda"],
    ["torus.obj", "--out", "t.png", "--mesh-out", "t.usdz"],
    ["in.usda", "--out", "t.png"],
])
def test_without_usd_core_usd_is_bad_input(tmp_path, capsys, monkeypatch, args):
    write_stage(tmp_path / "in.usda")
    monkeypatch.setitem(sys.modules, "pxr", None)  # `from pxr import ...` now fails
    monkeypatch.chdir(tmp_path)
    os.symlink(os.path.join(MESHES, "torus.obj"), tmp_path / "torus.obj")
    before = sorted(os.listdir(tmp_path))
    assert main(args + ["--resolution", "32"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "install usd-core" in err
    assert sorted(os.listdir(tmp_path)) == before


def test_unreadable_and_empty_stages_are_bad_input(tmp_path, capsys):
    (tmp_path / "junk.usda").write_text("not a layer\n")
    empty = Usd.Stage.CreateNew(str(tmp_path / "empty.usda"))
    UsdGeom.Xform.Define(empty, "/nothing")
    empty.Save()
    for name, needle in (("junk.usda", "not a readable USD file"),
                         ("empty.usda", "holds no visible Mesh prims with faces")):
        assert main([str(tmp_path / name), "--out", str(tmp_path / "x.png")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "x.png").exists()


def test_a_batch_globs_usd_stages_and_writes_usdz(tmp_path):
    from test_batch import make_manifest

    from baker.batch import run_batch

    os.makedirs(tmp_path / "stages")
    write_stage(tmp_path / "stages" / "a.usda")
    write_stage(tmp_path / "stages" / "b.usdc", up="Y", meters=1.0)
    manifest = make_manifest(tmp_path, [{"mesh": "stages/*", "out": "out/{stem}.png",
                                         "mesh_out": "out/{stem}.usdz"}])
    report = run_batch(manifest)
    assert (report["baked"], report["failed"]) == (2, 0), report
    for stem, up in (("a", "Z"), ("b", "Y")):
        usdz = str(tmp_path / "out" / f"{stem}.usdz")
        assert validation_errors(usdz) == []
        assert UsdGeom.GetStageUpAxis(Usd.Stage.Open(usdz)) == up
    assert run_batch(manifest)["skipped"] == 2


def test_usd_mesh_formats_say_what_they_write():
    from baker.io.mesh_writers import mesh_format

    for ext in (".usda", ".usdc"):
        fmt = mesh_format("m" + ext)
        assert not fmt.embeds_texture and fmt.outputs("d/m" + ext) == ["d/m" + ext]
    usdz = mesh_format("m.usdz")
    assert usdz.embeds_texture and usdz.outputs("m.usdz") == ["m.usdz"]
    assert not usdz.needs_rgb("t.png") and not usdz.needs_rgb("t.exr")
    assert usdz.needs_rgb("t.tif") and usdz.needs_rgb("t.tx")
    assert mesh_format("m.glb").needs_rgb("t.exr") and not mesh_format("m.obj").needs_rgb("t.png")
