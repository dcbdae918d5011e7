"""End to end: files written by `bake` against an independent UV-space render.

The independent render re-reads the exported mesh with trimesh (not the
baker's loader) and evaluates the book's listings as transcribed in
baker/reference/book.py, which shares no code with the baker (its own float64
point-in-triangle coverage, its own GLSL built-ins): what the book's GLSL
produces when rasterized in UV space.  Compared with the shared image rule (conftest):
>= 99.9 % of covered texels within 1/255, excluding texels whose centre lies
within 1e-4 cell units of a brick edge (there float32 and float64 may put
the centre on different sides; GLSL would be as arbitrary).
"""

import json
import os
import subprocess
import sys

import numpy as np
import OpenImageIO as oiio
import pytest
import trimesh
from conftest import MESHES, assert_images_close
from scipy import ndimage

from baker.cli import main
from baker.colour import linear_to_srgb
from baker.params import make_params
from baker.reference import book
from baker.reference.book import edge_distance

RES = 192


def read_image(path):
    buf = oiio.ImageBuf(path)
    return buf.get_pixels(oiio.FLOAT), buf.spec()


def independent_render(obj_path, res, **params):
    """(H, W, 3) float64 display RGB, (H, W) bool covered, (H, W) bool "centre
    farther than 1e-4 cell units from a brick edge", from baker/reference/book.py."""
    return book.render_obj(obj_path, res, make_params(**params))


@pytest.fixture(scope="module")
def unwrapped(tmp_path_factory):
    """The bundled sphere and torus, baked by default (xatlas) -> exported OBJs."""
    d = tmp_path_factory.mktemp("unwrapped")
    out = {}
    for name in ("sphere", "torus"):
        tex = str(d / f"{name}.png")
        assert main([os.path.join(MESHES, f"{name}.obj"), "--out", tex, "--resolution",
                     str(RES), "--quiet"]) == 0
        out[name] = str(d / f"{name}.obj")
    return out


@pytest.mark.parametrize("name", ["sphere", "torus"])
@pytest.mark.parametrize("lighting", ["vertex", "texel"])
def test_matches_book_glsl_rasterized_in_uv_space(tmp_path, unwrapped, name, lighting):
    obj = unwrapped[name]
    ref, covered, far = independent_render(obj, RES, lighting=lighting)
    for ext in ("png", "exr"):
        tex = str(tmp_path / f"rebake.{ext}")
        assert main([obj, "--out", tex, "--uv", "keep", "--lighting", lighting, "--aa", "none",
                     "--resolution", str(RES), "--no-mesh-out", "--quiet"]) == 0
        pixels, spec = read_image(tex)
        rgb = pixels[..., :3] if ext == "png" else linear_to_srgb(pixels[..., :3])
        assert covered.mean() > 0.2
        if ext == "exr":
            # A is the coverage. The baker snaps UVs to 1/256 texel and the
            # oracle does not, so a centre within 1/256 texel of a chart's
            # border may fall on either side of it
            # border: so every flip must lie on one, and they stay rare
            flips = (pixels[..., 3] > 0.5) != covered
            ring = np.ones((3, 3), bool)  # the 8 neighbours: a corner touches too
            border = (ndimage.binary_dilation(covered, ring)
                      & ~ndimage.binary_erosion(covered, ring))
            assert not (flips & ~border).any(), "coverage differs inside a chart"
            assert flips.sum() <= 1e-3 * covered.sum(), f"{flips.sum()} texels differ"
        assert_images_close(f"{name}_{lighting}_{ext}", rgb, ref[..., :3], covered & far)


def test_exported_obj_texture_agrees_at_vertices(tmp_path):
    """Sample the written texture at each exported vertex's UV: it holds the
    value baked at that vertex (vertex lighting: albedo there x its intensity).
    Vertices sit on chart borders, so this also checks the gutter continues
    the pattern; vertices within 2 texels of a brick edge are skipped
    (bilinear sampling there mixes brick and mortar)."""
    tex = str(tmp_path / "t.png")
    assert main([os.path.join(MESHES, "torus.obj"), "--out", tex, "--resolution", "512",
                 "--quiet"]) == 0
    m = trimesh.load(str(tmp_path / "t.obj"), process=False)
    pixels, _ = read_image(tex)
    h, w = pixels.shape[:2]
    uv = np.asarray(m.visual.uv)
    # bilinear sample at (u, v): texel centres at ((i+.5)/W, (j+.5)/H), row = H-1-j
    x = uv[:, 0] * w - 0.5
    y = (1 - uv[:, 1]) * h - 0.5
    x0 = np.clip(np.floor(x).astype(int), 0, w - 2)
    y0 = np.clip(np.floor(y).astype(int), 0, h - 2)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    s = (pixels[y0, x0] * (1 - fx) * (1 - fy) + pixels[y0, x0 + 1] * fx * (1 - fy)
         + pixels[y0 + 1, x0] * (1 - fx) * fy + pixels[y0 + 1, x0 + 1] * fx * fy)
    from baker.patterns.brick import brick_mask
    from baker.reference.kernels import vertex_light_reference

    p = make_params()
    pos = np.asarray(m.vertices)
    mask = brick_mask(pos[:, :2], p.brick_size, p.brick_pct)
    albedo = np.where(mask[:, None] > 0, p.brick_color, p.mortar_color)
    expect = albedo * vertex_light_reference(pos, np.asarray(m.vertex_normals), p)[:, None]
    # texel footprint in cell units ~ (atlas extent / texels) / brick size
    texel = 2.8 / 512 / min(p.brick_size)
    far = edge_distance(pos[:, :2], p) > 2 * texel
    err = np.abs(s[:, :3] - expect).max(axis=1)
    assert far.sum() > 1000
    # Bilinear sampling averages texels up to a texel away from the vertex,
    # where the interpolated intensity differs by its gradient (steep in the
    # specular highlight, ~3/255 per texel at 512^2) plus 8-bit rounding.
    # A UV flip, a wrong texel-centre convention or a gutter that does not
    # continue the pattern fails this by tens of code values.
    q = np.percentile(err[far] * 255, [90, 99])
    assert q[0] <= 1.0 and q[1] <= 4.0, q


def test_glb_export_embeds_texture_and_flips_v(tmp_path):
    import struct

    tex = str(tmp_path / "t.png")
    glb = str(tmp_path / "t.glb")
    assert main([os.path.join(MESHES, "sphere.obj"), "--out", tex, "--resolution", "128",
                 "--mesh-out", glb, "--quiet"]) == 0
    obj_uv = None
    with open(glb, "rb") as fh:
        data = fh.read()
    magic, _version, _length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF"
    jlen, _ = struct.unpack_from("<I4s", data, 12)
    doc = json.loads(data[20 : 20 + jlen])
    binary = data[20 + jlen + 8 :]
    mat = doc["materials"][0]
    assert mat["pbrMetallicRoughness"]["metallicFactor"] == 0
    assert mat.get("alphaMode", "OPAQUE") == "OPAQUE"
    assert doc["images"][0]["mimeType"] == "image/png"
    prim = doc["meshes"][0]["primitives"][0]
    acc = doc["accessors"][prim["attributes"]["TEXCOORD_0"]]
    view = doc["bufferViews"][acc["bufferView"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    gl_uv = np.frombuffer(binary, np.float32, acc["count"] * 2, start).reshape(-1, 2)
    # trimesh reads glTF back into OBJ convention; compare with the raw accessor
    m = trimesh.load(glb, force="mesh", process=False)
    obj_uv = np.asarray(m.visual.uv)
    np.testing.assert_allclose(gl_uv[:, 1], 1 - obj_uv[:, 1], atol=1e-6)
    # and the embedded texture is the PNG we wrote (opaque RGB)
    png, _ = read_image(tex)
    emb = np.asarray(m.visual.material.baseColorTexture.convert("RGB"), np.float64) / 255
    np.testing.assert_allclose(emb, png[..., :3], atol=0.5 / 255)


def test_png_is_opaque_rgb_and_alpha_on_request(tmp_path):
    mesh = os.path.join(MESHES, "plane.obj")
    assert main([mesh, "--out", str(tmp_path / "a.png"), "--resolution", "64", "--quiet"]) == 0
    _, spec = read_image(str(tmp_path / "a.png"))
    assert spec.nchannels == 3
    assert main([mesh, "--out", str(tmp_path / "b.png"), "--resolution", "64", "--alpha",
                 "--quiet"]) == 0
    px, spec = read_image(str(tmp_path / "b.png"))
    assert spec.nchannels == 4 and set(np.unique(px[..., 3])) <= {0.0, 1.0}


def test_exr_header_channels_and_linear_values(tmp_path):
    mesh = os.path.join(MESHES, "torus.obj")
    exr = str(tmp_path / "t.exr")
    assert main([mesh, "--out", exr, "--resolution", "96", "--outputs",
                 "mask,light,position,normal", "--brick-size", "0.2,0.1", "--quiet"]) == 0
    px, spec = read_image(exr)
    names = list(spec.channelnames)
    assert names[:4] == ["R", "G", "B", "A"]
    for c in ("mask.Y", "light.Y", "position.X", "normal.Z"):
        assert c in names
    assert spec.format == oiio.HALF
    assert spec.getattribute("oiio:ColorSpace") in ("lin_rec709_scene", "lin_rec709", "Linear")
    hdr = json.loads(spec.getattribute("baker:params"))
    assert hdr["brick_size"] == [0.2, 0.1]
    assert spec.getattribute("baker:version")
    assert np.isfinite(px).all()
    # linear = sRGB decode of the PNG's display values
    png = str(tmp_path / "t.png")
    assert main([mesh, "--out", png, "--resolution", "96", "--brick-size", "0.2,0.1",
                 "--quiet"]) == 0
    disp, _ = read_image(png)
    np.testing.assert_allclose(linear_to_srgb(px[..., :3]), disp, atol=1.5 / 255)
    mask = px[..., names.index("mask.Y")]
    np.testing.assert_array_equal(mask, px[..., 3])


def test_json_report_has_stage_timings(tmp_path, capsys):
    out = str(tmp_path / "x.exr")
    assert main([os.path.join(MESHES, "plane.obj"), "--out", out, "--resolution", "64",
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    for stage in ("load", "unwrap", "raster", "shade", "gutter", "write"):
        assert report["timings"][stage] >= 0
    assert sorted(os.path.basename(p) for p in report["outputs"]) == ["x.exr", "x.mtl", "x.obj"]


def test_missing_mesh_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "never.exr"
    assert main([str(tmp_path / "nope.obj"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not found" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_python_api_returns_arrays_mesh_and_timings():
    import baker

    r = baker.bake(os.path.join(MESHES, "plane.obj"), resolution=(80, 64), lighting="none")
    assert r.color.shape == (64, 80, 4) and r.color.dtype == np.float32
    assert r.uvmesh.uvs.shape[1] == 2 and r.timings["total"] > 0
    covered = r.mask > 0
    # albedo only: every covered texel is exactly brick or mortar colour
    rgb = r.color[covered][:, :3]
    is_brick = np.isclose(rgb, (1.0, 0.3, 0.2), atol=1e-6).all(1)
    is_mortar = np.isclose(rgb, (0.85, 0.86, 0.84), atol=1e-6).all(1)
    assert (is_brick | is_mortar).all() and is_brick.any() and is_mortar.any()


def test_vector_flags_take_commas_or_separate_numbers(tmp_path):
    mesh = os.path.join(MESHES, "plane.obj")
    a, b = str(tmp_path / "a.exr"), str(tmp_path / "b.exr")
    common = ["--resolution", "48", "--no-mesh-out", "--quiet"]
    assert main([mesh, "--out", a, "--modelview", "1,0,0,0,0,1,0,0,0,0,1,-6,0,0,0,1",
                 "--brick-size", "0.2,0.1", *common]) == 0
    assert main([mesh, "--out", b, "--modelview", *"1 0 0 0 0 1 0 0 0 0 1 -6 0 0 0 1".split(),
                 "--brick-size", "0.2", "0.1", *common]) == 0
    np.testing.assert_array_equal(read_image(a)[0], read_image(b)[0])


def test_tx_is_tiled_and_mipmapped_with_linear_values(tmp_path):
    mesh = os.path.join(MESHES, "plane.obj")
    tx, exr = str(tmp_path / "p.tx"), str(tmp_path / "p.exr")
    common = ["--resolution", "64", "--no-mesh-out", "--quiet", "--float"]
    assert main([mesh, "--out", tx, *common]) == 0
    assert main([mesh, "--out", exr, *common]) == 0
    inp = oiio.ImageInput.open(tx)
    spec = inp.spec()
    levels = 1
    while inp.seek_subimage(0, levels):
        levels += 1
    inp.close()
    assert spec.tile_width > 0 and levels == 7  # 64 -> 1
    assert "brick-baker params" in spec.getattribute("ImageDescription")
    np.testing.assert_allclose(read_image(tx)[0], read_image(exr)[0], atol=1e-6)



@pytest.mark.parametrize("kw", ["{}", "{'lighting': 'texel', 'aa': 'ssaa:3', 'outputs': "
                                "('light', 'normal')}",
                                "{'specular': 0, 'precision': 'fp64', 'aa': 'analytic'}"])
def test_the_prebuilt_programs_are_the_ones_the_bake_asks_for(kw, tmp_path):
    """A cold bake builds its kernels on a thread while it loads and unwraps
    (Device.prebuild): they must be the variants the bake then uses, or the
    work is wasted and the bake builds another.  In a fresh process, every
    program it built is one it used: one shade.cl variant (two with extra
    outputs: their AOV_ONLY variant besides), one raster, one gutter, one
    fill."""
    code = f"""
import collections, baker
from baker.device import get_device
r = baker.bake({os.path.join(MESHES, "plane.obj")!r}, None, resolution=64, uv="unwrap", **{kw})
files = collections.Counter(key[0] for key in get_device(None)._programs)
print(dict(files))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, env={**os.environ, "BAKER_NO_CACHE": "1"})
    assert out.returncode == 0, out.stderr
    built = eval(out.stdout.strip().splitlines()[-1])
    assert built.get("shade.cl") == (2 if "'light'" in kw else 1), built
    assert all(built.get(f) == 1 for f in ("raster.cl", "gutter.cl", "fill.cl")), built


def test_a_failed_prebuild_is_raised_where_the_program_is_needed(device):
    device.prebuild([("no-such-kernel.cl", None)]).join()  # nothing raised on the thread
    with pytest.raises(Exception, match="no-such-kernel"):
        device.program("no-such-kernel.cl")


def test_a_position_output_half_floats_cannot_hold_is_refused_before_the_unwrap(tmp_path,
                                                                                monkeypatch):
    # an object at 1e6: half float's 65504 cannot hold its positions; the
    # bounds say so at load, before the unwrap and the shading
    from baker import BakeInputError, bake

    bake_module = sys.modules["baker.bake"]  # (the package's bake is the function)
    box = trimesh.creation.box(extents=(1.87, 1.87, 1.87))
    box.apply_translation((1e6, -2e6, 1.5e6))
    mesh = str(tmp_path / "far.ply")
    box.export(mesh)

    def no_unwrap(*args, **kwargs):
        raise AssertionError("the unwrap ran")

    monkeypatch.setattr(bake_module, "choose_uvs", no_unwrap)
    with pytest.raises(BakeInputError, match="position output would exceed half float.s range"):
        bake(mesh, str(tmp_path / "far.exr"), outputs="position", resolution=64)
    assert os.listdir(tmp_path) == ["far.ply"]
    monkeypatch.undo()
    # --float holds them, and a PNG's position sibling is a float EXR
    for out, extra in (("far.exr", {"half": False}), ("far.png", {})):
        r = bake(mesh, str(tmp_path / out), outputs="position", resolution=32, **extra)
        assert np.abs(r.aovs["position"][r.mask > 0]).max() > 1e6
