"""Pattern coordinates (--pattern-scale, --pattern-matrix, --bricks-across)
and --frame auto (baker/pattern_coords.py): kernels vs the float64 twins,
the fits' arithmetic, and what goes into --json and the EXR header.

Tolerances are display values; the reason for each is in its docstring.
"""

import json

import numpy as np
import OpenImageIO as oiio
import pytest
from test_aa import bake_tile, plane, rotation_uv, tilt_matrix
from test_brick3d import face_distance, moved
from test_numerical import torus_patch

from baker import bake
from baker.cli import main
from baker.io.mesh import build_mesh
from baker.params import default_modelview, make_params
from baker.pattern_coords import auto_modelview, fit_params, pattern_transform, to_pattern_points
from baker.reference.book import edge_distance
from baker.reference.kernels import barycentrics, shade_reference
from baker.reference.truth import truth_color

MATRIX = (0.8, -0.6, 0.0, 0.37, 0.5, 0.64, 0.48, -1.1, -0.3, -0.4, 0.8, 0.25, 0, 0, 0, 1)


def centre_distance_2d(mesh, ext, params):
    """Per texel: distance of its centre (pattern coordinates) to a brick edge."""
    h, w = ext.shape
    rows, cols = np.nonzero(ext)
    tri = np.abs(ext[rows, cols]) - 1
    b = barycentrics(mesh.uvs, mesh.faces, tri, cols + 0.5, h - rows - 0.5, w, h)
    pos = np.einsum("nk,nki->ni", b, mesh.positions[mesh.faces[tri]])
    return edge_distance(to_pattern_points(pos, params)[:, :2], params)


@pytest.mark.parametrize("pattern", ["brick", "brick3d"])
@pytest.mark.parametrize("aa", ["none", "analytic"])
def test_pattern_transform_kernel_matches_reference(device, pattern, aa):
    """A general affine pattern transform (rotation, shear, translation) and
    a scale: kernel (float32) vs twin within 2e-4, as without a transform
    (the host applies it in float64, the kernel sees small pattern
    coordinates); texels whose centre is within 1e-5 cells of a face are
    excluded, as everywhere.  Light and position outputs are untouched."""
    mesh = plane(rotation_uv(19, shear=0.2), tilt=tilt_matrix(40, 10))
    kw = dict(pattern=pattern, aa=aa, lighting="texel", margin=2)
    params = make_params(pattern_matrix=MATRIX, pattern_scale=1.3, **kw)
    _, ext, got = bake_tile(device, mesh, params, 64, margin=2)
    ref = shade_reference(mesh, ext, params)["color"]
    m = ext != 0
    near = (face_distance(mesh, ext, params, 1) if pattern == "brick3d"
            else centre_distance_2d(mesh, ext, params)) < 1e-5
    err = np.abs(got[m] - ref[m]).max(axis=1)
    assert (err[~near] <= 2e-4).all(), err[~near].max()
    _, _, plain = bake_tile(device, mesh, make_params(**kw), 64, margin=2)
    assert np.abs(plain[m] - got[m]).max() > 0.1  # the transform does something
    from baker.shade import Shader

    outs = ("light", "position")
    a = Shader(device, mesh, 64, 64, params, outs).tile(ext)
    b = Shader(device, mesh, 64, 64, make_params(**kw), outs).tile(ext)
    for k in outs:
        np.testing.assert_array_equal(a[k], b[k])


def test_pattern_transform_analytic_error_bound(device):
    """brick3d analytic with a pattern transform stays within the issue's
    bound against the exact truth (max <= 1/255, RMSE <= 0.1/255, unlit)."""
    mesh = moved(plane(rotation_uv(27, shear=0.2), tilt=tilt_matrix(65, 25)), (0.01, 0.02, 0.03))
    params = make_params(pattern="brick3d", aa="analytic", lighting="none",
                         pattern_matrix=MATRIX, pattern_scale=0.7)
    ids, _, got = bake_tile(device, mesh, params, 128)
    truth = truth_color(mesh, ids, params)
    m = ids > 0
    e = np.abs(got[m][:, :3] - truth[m]) * 255
    assert e.max() <= 1.0 and np.sqrt((e**2).mean()) <= 0.1


def test_pattern_scale_is_brick_size_over_s(device):
    """pattern_scale S reads the pattern at S x: the same bake as BrickSize / S
    (to float32 rounding, away from edges)."""
    mesh = plane(rotation_uv(31))
    a_p = make_params(aa="analytic", lighting="none", pattern_scale=2.0)
    b_p = make_params(aa="analytic", lighting="none", brick_size=(0.15, 0.075))
    _, _, a = bake_tile(device, mesh, a_p, 64)
    _, _, b = bake_tile(device, mesh, b_p, 64)
    assert np.abs(a - b).max() <= 2e-4


def test_bricks_across_scales_the_bricks_to_the_object():
    """--bricks-across N: the object's largest extent (pattern coordinates)
    spans N bricks: the plane is 2 wide, so N = 4 at BrickSize.x 0.3 is a
    pattern scale of 4 * 0.3 / 2 = 0.6 (BrickSize 0.5 x 0.25 in modeling
    units, proportions kept); fitting is idempotent; a bake reports it."""
    mesh = plane(rotation_uv(0))
    p = make_params(bricks_across=4)
    fitted = fit_params(p, mesh.positions)
    assert fitted.pattern_scale == pytest.approx(0.6) and fitted.bricks_across is None
    assert fit_params(fitted, mesh.positions) == fitted
    p2 = make_params(bricks_across=4, pattern_scale=3.0)  # extent measured after the scale
    assert fit_params(p2, mesh.positions).pattern_scale == pytest.approx(0.6)
    r = bake(build_mesh(mesh.positions, mesh.faces, mesh.normals, mesh.uvs), None,
             bricks_across=4, resolution=32, uv="keep")
    assert r.params.pattern_scale == pytest.approx(0.6)
    assert r.summary()["pattern_transform"][0] == pytest.approx(0.6)


def test_auto_frame_is_the_books_frame_for_any_object():
    """--frame auto: bounding sphere (centre, radius) -> translate(0, 0, -5)
    scale(1 / r) translate(-centre); the unit sphere at the origin gets the
    book's own modelview."""
    rng = np.random.default_rng(1)
    v = rng.normal(size=(500, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    np.testing.assert_allclose(auto_modelview(v), default_modelview(), atol=2e-2)
    big = v * 40 + [100.0, -50.0, 30.0]
    m = np.asarray(auto_modelview(big)).reshape(4, 4)
    eye = big @ m[:3, :3].T + m[:3, 3]
    assert np.linalg.norm(eye - [0, 0, -5], axis=1).max() == pytest.approx(1.0, abs=1e-6)


def test_frame_auto_lights_a_big_object_like_the_book(tmp_path):
    """A patch scaled by 40 and moved far off centre comes out dark with the
    book's modelview; with --frame auto its light is the light of the same
    patch at unit size (the light output, to float32 rounding), and the
    modelview used goes into --json and the EXR header."""
    pos, nrm, faces, uv = torus_patch()
    small = bake(build_mesh(pos, faces, nrm, uv), None, resolution=64, uv="keep",
                 frame="auto", outputs="light")
    big = build_mesh(pos * 40 + [100.0, -50.0, 30.0], faces, nrm, uv)
    fitted = bake(big, None, resolution=64, uv="keep", frame="auto", outputs="light")
    book = bake(big, None, resolution=64, uv="keep", outputs="light")
    cov = small.mask > 0
    assert np.abs(fitted.aovs["light"] - small.aovs["light"])[cov].max() <= 1e-5
    assert book.aovs["light"][cov].mean() < 0.5 * fitted.aovs["light"][cov].mean()
    obj = tmp_path / "big.obj"
    from baker.io.mesh_writers import obj_text
    from baker.unwrap.atlas import UVMesh

    obj.write_text(obj_text(UVMesh(pos * 40 + [100.0, -50.0, 30.0], nrm, uv, faces,
                                   np.arange(len(pos)), "t"), None))
    out = tmp_path / "big.exr"
    rc = main([str(obj), "--out", str(out), "--resolution", "32", "--uv", "keep",
               "--frame", "auto", "--json", "--quiet", "--no-cache", "--no-mesh-out"])
    assert rc == 0
    inp = oiio.ImageInput.open(str(out))
    header = json.loads(inp.spec().getattribute("baker:params"))
    inp.close()
    assert header["frame"] == "auto"
    np.testing.assert_allclose(header["modelview"], fitted.params.modelview, atol=1e-9)
    assert header["modelview"] != list(default_modelview())


def test_frame_auto_json_reports_the_modelview(tmp_path, capsys):
    pos, nrm, faces, uv = torus_patch()
    from baker.io.mesh_writers import obj_text
    from baker.unwrap.atlas import UVMesh

    obj = tmp_path / "p.obj"
    obj.write_text(obj_text(UVMesh(pos * 3, nrm, uv, faces, np.arange(len(pos)), "t"), None))
    rc = main([str(obj), "--out", str(tmp_path / "p.png"), "--resolution", "32", "--uv", "keep",
               "--frame", "auto", "--json", "--quiet", "--no-cache", "--no-mesh-out"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    m = np.asarray(doc["modelview"]).reshape(4, 4)
    assert m[0, 0] == pytest.approx(m[1, 1]) and m[0, 0] < 0.5  # scaled down by about 3
    assert doc["pattern_transform"] == list(pattern_transform(make_params()).reshape(-1))
