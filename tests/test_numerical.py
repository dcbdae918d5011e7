"""Numerical behaviour (docs/numerical.md): large coordinates, --precision
fp64, degenerate cases, and hypothesis property tests against the reference.

Image comparisons use the project's one rule (tests/conftest.py): at least
99.9 % of the compared texels within 1/255 in every channel.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_images_close
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scripts_meshes import grid_faces
from test_shade import edge_distance, wavy_grid

from baker import bake
from baker.io.mesh import build_mesh, load_mesh
from baker.io.mesh_writers import obj_text
from baker.params import make_params
from baker.patterns.brick import brick_mask
from baker.raster import rasterize
from baker.reference.glsl import FRACT_MAX64, fract
from baker.reference.gutter import gutter_ids
from baker.reference.kernels import barycentrics, shade_reference, vertex_light_reference
from baker.shade import Shader
from baker.unwrap.atlas import UVMesh

COLOR_TOL = 2e-5  # float32 kernel against float64 reference (see tests/test_shade.py)
EDGE_EPS = 1e-5  # brick/mortar decisions closer than this to an edge may differ
BX, BY = 0.30, 0.15  # the default BrickSize


def torus_patch(n=24, big=1.0, small=0.4, span=1.5 * np.pi):
    """An open, curved piece of a torus with analytic normals and a
    one-to-one UV layout (so --uv keep applies): positions, normals, faces, uvs."""
    s, t = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    s, t = s.ravel(), t.ravel()
    th, ph = s * span, t * span
    nrm = np.stack([np.cos(th) * np.cos(ph), np.sin(th) * np.cos(ph), np.sin(ph)], 1)
    ring = np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], 1) * big
    pos = ring + small * nrm
    uv = 0.03 + 0.94 * np.stack([s, t], 1)
    return pos, nrm, grid_faces(n, n, False, False), uv


def translate(t) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def rotation(ax, ay) -> np.ndarray:
    cx, sx, cy, sy = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay)
    rx = np.array([[1, 0, 0, 0], [0, cx, -sx, 0], [0, sx, cx, 0], [0, 0, 0, 1]])
    ry = np.array([[cy, 0, sy, 0], [0, 1, 0, 0], [-sy, 0, cy, 0], [0, 0, 0, 1]])
    return rx @ ry


BASE_MODELVIEW = translate([0.1, -0.2, -4.0]) @ rotation(0.6, -0.4)


def whole_periods(scale: float, rng) -> np.ndarray:
    """T = (k BrickSize.x, 2 m BrickSize.y, z) with |T| about `scale`, in float64."""
    k = np.round(scale * rng.uniform(0.4, 0.6) / BX)
    m = np.round(-scale * rng.uniform(0.4, 0.6) / (2 * BY))
    z = scale * rng.uniform(0.3, 0.5)
    return np.array([k * BX, 2 * m * BY, z])


def bake_translated(tmp_path, t, lighting, precision="fp32", res=160, extra=None):
    """Bake the patch at the origin (arrays) and translated by t (through an
    OBJ file written with %.17g, read back by trimesh), the modelview
    compensating; return both colour images and the coverage.  extra:
    further bake parameters (pattern, pattern transform)."""
    pos, nrm, faces, uv = torus_patch()
    common = dict(resolution=res, margin=2, lighting=lighting, uv="keep",
                  precision=precision, **(extra or {}))
    base = bake(build_mesh(pos, faces, nrm, uv), None,
                modelview=BASE_MODELVIEW.reshape(-1), **common)
    moved = UVMesh(pos + t, nrm, uv, faces, np.arange(len(pos)), "test")
    path = tmp_path / "moved.obj"
    path.write_text(obj_text(moved, None))
    md = load_mesh(path)
    assert np.abs(md.positions.mean(axis=0) - (pos + t).mean(axis=0)).max() < 1e-6
    mv = BASE_MODELVIEW @ translate(-t)
    far = bake(md, None, modelview=mv.reshape(-1), **common)
    np.testing.assert_array_equal(base.mask, far.mask)  # same UVs: same coverage
    return base, far


@pytest.mark.parametrize("scale", [1e3, 1e7])
@pytest.mark.parametrize("lighting", ["vertex", "texel"])
def test_translation_by_whole_periods_does_not_change_the_bake(tmp_path, scale, lighting):
    t = whole_periods(scale, np.random.default_rng(int(scale) % 97))
    assert 0.5 * scale < np.linalg.norm(t) <= scale
    base, far = bake_translated(tmp_path, t, lighting)
    covered = base.mask > 0
    assert covered.mean() > 0.5
    assert_images_close(f"translate_{lighting}_{scale:g}", far.color[..., :3],
                        base.color[..., :3], valid=covered)
    # and the light varies: the test exercises the lighting, not a constant
    assert np.ptp(base.color[covered][:, 1]) > 0.2


def test_translation_also_holds_for_fp64(tmp_path, device):
    if not device.has_fp64:
        pytest.skip(f"{device.name} has no double precision")
    t = whole_periods(1e7, np.random.default_rng(3))
    base, far = bake_translated(tmp_path, t, "texel", precision="fp64")
    covered = base.mask > 0
    assert_images_close("translate_fp64", far.color[..., :3], base.color[..., :3], valid=covered)


def test_float32_without_cell_origins_would_fail():
    """Why the host subtracts a pattern-cell origin: evaluated in float32 at
    |x| ~ 1e7 the brick pattern dissolves (spacing of float32 there is 1.0,
    more than three bricks).  This guards the premise of the design."""
    x = np.float32(1e7) + np.arange(0, 1, 0.01, dtype=np.float32)
    assert np.unique(x).size < 5  # 100 distinct positions collapse to a few


# ------------------------------------------------------------ fp64 kernel ---
def kernel_and_reference(device, uvmesh, params, res=(64, 56), outputs=("light",)):
    w, h = res
    ids = rasterize(device, uvmesh.uvs, uvmesh.faces, w, h)
    ext = gutter_ids(ids, params.margin)
    got = Shader(device, uvmesh, w, h, params, outputs).tile(ext)
    ref = shade_reference(uvmesh, ext, params, outputs)
    return got, ref, ext


def texel_positions(uvmesh, ext):
    h, w = ext.shape
    m = ext != 0
    rows, cols = np.nonzero(m)
    tri = np.abs(ext[m]) - 1
    b = barycentrics(uvmesh.uvs, uvmesh.faces, tri, cols + 0.5, h - rows - 0.5, w, h)
    return np.einsum("nk,nki->ni", b, uvmesh.positions[uvmesh.faces[tri]])


@pytest.mark.parametrize("lighting", ["vertex", "texel"])
def test_fp64_kernel_matches_reference_to_double_rounding(device, lighting):
    if not device.has_fp64:
        pytest.skip(f"{device.name} has no double precision")
    rng = np.random.default_rng(11)
    params = make_params(lighting=lighting, precision="fp64", margin=3)
    mesh = wavy_grid(rng, offset=(-1.3, 0.7))
    got, ref, ext = kernel_and_reference(device, mesh, params)
    m = ext != 0
    near = edge_distance(texel_positions(mesh, ext)[:, :2], params) < 1e-12
    # outputs are stored as float32: the only error left is that final rounding
    err = np.abs(got["color"][m] - ref["color"][m]).max(axis=1)
    assert err[~near].max() < 1e-6
    np.testing.assert_allclose(got["light"][m], ref["light"][m], atol=1e-6)


def test_fp64_refused_cleanly_without_device_support(device, monkeypatch):
    from baker.errors import BakeInputError

    monkeypatch.setattr(device, "has_fp64", False)
    params = make_params(precision="fp64")
    with pytest.raises(BakeInputError, match="no double support"):
        Shader(device, wavy_grid(np.random.default_rng(0)), 8, 8, params)


# ------------------------------------------------------------ degenerate ---
def flat_mesh(pos_xy, faces, uv, z=0.0, nrm=(0.0, 0.0, 1.0)):
    pos = np.c_[np.asarray(pos_xy, float), np.full(len(pos_xy), z)]
    return UVMesh(pos, np.tile(np.asarray(nrm, float), (len(pos), 1)), np.asarray(uv, float),
                  np.asarray(faces, np.int64), np.arange(len(pos)), "test")


def grid_uvmesh(lo, hi, n=4, res=64, z=0.0, nrm=(0.0, 0.0, 1.0)):
    """A flat n x n grid over [lo, hi]^2 whose UVs map it onto [0.1, 0.9]^2."""
    t = np.linspace(lo, hi, n + 1)
    x, y = np.meshgrid(t, t)
    xy = np.stack([x.ravel(), y.ravel()], 1)
    uv = 0.1 + 0.8 * (xy - lo) / (hi - lo)
    return flat_mesh(xy, grid_faces(n, n, False, False), uv, z, nrm)


def test_sliver_uv_triangle_is_shaded_along_its_longest_edge(device):
    """A UV sliver (height 2/256 texel, 900 texels long: ratio 9e-6) that
    covers a row of texels.  Inverting its map in float32 would scatter the
    positions along it; shaded by projection onto its longest edge, kernel and
    reference agree, every value is finite and every position lies on the
    triangle's 3D edge."""
    res = 1024
    y = 10.5 / res
    h = 1.0 / 256 / res
    uv = [[0.5 / res, y - h], [900.5 / res, y], [0.5 / res, y + h], [0.5, 0.5], [0.6, 0.5],
          [0.5, 0.6]]
    pos = [[0, 0], [9.0, 0.4], [0.0, 3.0], [0, 0], [1, 0], [0, 1]]  # a big triangle in 3D
    mesh = flat_mesh(pos, [[0, 1, 2], [3, 4, 5]], uv)
    params = make_params(lighting="texel", margin=0, brick_size=(0.25, 0.125))
    ids = rasterize(device, mesh.uvs, mesh.faces, res, res)
    on_sliver = ids == 1
    assert on_sliver.sum() > 800
    got = Shader(device, mesh, res, res, params, ("position",)).tile(ids)
    ref = shade_reference(mesh, ids, params, ("position",))
    assert np.all(np.isfinite(got["color"])) and np.all(np.isfinite(got["position"]))
    p = got["position"][on_sliver]
    # on the longest edge, vertex 0 -> vertex 1: y = 0.4 x / 9
    np.testing.assert_allclose(p[:, 1], p[:, 0] * 0.4 / 9.0, atol=1e-5)
    np.testing.assert_allclose(p, ref["position"][on_sliver], atol=1e-5)
    pos_ref = texel_positions(mesh, np.where(on_sliver, ids, 0))
    near = edge_distance(pos_ref[:, :2], params) < EDGE_EPS
    err = np.abs(got["color"][on_sliver] - ref["color"][on_sliver]).max(axis=1)
    assert (err[~near] < COLOR_TOL).all()


@pytest.mark.filterwarnings("ignore:invalid value encountered in matmul:RuntimeWarning")
def test_zero_and_non_finite_normals_give_no_light(device):
    """Normals that reach the kernel as zero or NaN (build_mesh repairs them
    first; a UVMesh from the API may not) give LightIntensity 0, never NaN."""
    for lighting in ("vertex", "texel"):
        mesh = grid_uvmesh(-1.0, 1.0, n=2)
        mesh.normals[:] = 0.0
        mesh.normals[[0, 1]] = np.nan
        mesh.normals[2] = (np.inf, 0, 1)
        params = make_params(lighting=lighting, margin=2)
        got, ref, ext = kernel_and_reference(device, mesh, params)
        m = ext != 0
        assert np.all(np.isfinite(got["color"])) and np.all(np.isfinite(got["light"]))
        assert np.all(got["light"][m] == 0) and np.all(ref["light"][m] == 0)
        assert np.all(got["color"][m][:, :3] == 0)


def test_vertex_at_the_light_and_eye_on_the_surface():
    """At the light, lightVec = normalize(0) = 0: no diffuse, no specular,
    LightIntensity 0.  At the eye, viewVec = 0: no specular, the diffuse term
    stays: (1 - SpecularContribution) * diffuse."""
    params = make_params(lighting="vertex")  # light (0,0,4) eye = model (0,0,9)
    pos = np.array([[0, 0, 9.0], [0, 0, 5.0], [0.3, 0.1, 5.0]])
    nrm = np.array([[0, 0, 1.0], [0, 0, 1.0], [0, 0.6, 0.8]])
    ref = vertex_light_reference(pos, nrm, params)
    assert ref[0] == 0.0
    assert ref[1] == pytest.approx(0.7)  # diffuse 1, specular 0
    assert np.isfinite(ref).all()


def test_kernel_at_light_and_eye(device):
    """Kernel twin of the previous test, per vertex and per texel: a texel
    centre exactly at the light is 0, its neighbours lit."""
    params = make_params(lighting="vertex")
    pos = np.array([[0, 0, 9.0], [0, 0, 5.0], [1, 0, 9.0]])
    nrm = np.array([[0, 0, 1.0], [0, 0, 1.0], [0.5, 0, 1.0]])
    uvm = UVMesh(pos, nrm, np.zeros((3, 2)), np.zeros((0, 3), np.int64), np.arange(3), "t")
    got = Shader(device, uvm, 4, 4, params).vertex_light(pos, nrm)
    np.testing.assert_allclose(got, vertex_light_reference(pos, nrm, params), atol=COLOR_TOL)
    assert got[0] == 0.0 and got[1] == pytest.approx(0.7, abs=1e-6)
    # texel lighting on a plane through the light, normals tilted so the
    # plane is lit: vertex 0 sits at a texel centre and at the light
    res = 64
    c = 32.5 / res
    uv = [[c, c], [c + 0.25, c], [c, c + 0.25], [c - 0.25, c], [c, c - 0.25]]
    xy = [[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]]
    mesh = flat_mesh(xy, [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]], uv, z=9.0,
                     nrm=(0.3, 0.2, 1.0))
    params = make_params(lighting="texel", margin=0)
    got, ref, ext = kernel_and_reference(device, mesh, params, res=(res, res))
    row, col = res - 1 - 32, 32
    assert ext[row, col] > 0
    assert got["light"][row, col] == 0.0 and ref["light"][row, col] == 0.0
    m = ext != 0
    assert np.all(np.isfinite(got["light"]))
    assert got["light"][m].max() > 0.1
    np.testing.assert_allclose(got["light"][m], ref["light"][m], atol=1e-4)


def exact_grid(res=128):
    """Plane [-2, 2]^2 whose texel centres sit exactly on multiples of 1/32
    (as in tests/test_shade.py): brick edges and cell lines hit exactly."""
    n = 4
    t = np.linspace(-2, 2, n + 1)
    x, y = np.meshgrid(t, t)
    xy = np.stack([x.ravel(), y.ravel()], 1)
    uv = (xy + 2 + 2 / res) / 4
    return flat_mesh(xy, grid_faces(n, n, False, False), uv)


@pytest.mark.parametrize("pct", [(0.0, 0.0), (0.0, 0.5), (1.0, 1.0), (1.0, 0.0)])
def test_brick_pct_zero_and_one(device, pct):
    """BrickPct 1: all brick (fract < 1 always).  BrickPct 0: all mortar,
    except sample points exactly on a cell line (fract == 0), which GLSL's
    step() counts as brick."""
    res = 128
    mesh = exact_grid(res)
    params = make_params(lighting="none", brick_size=(0.25, 0.125), brick_pct=pct, margin=0)
    ids = rasterize(device, mesh.uvs, mesh.faces, res, res)
    got = Shader(device, mesh, res, res, params, ()).tile(ids)
    ref = shade_reference(mesh, ids, params)
    m = ids > 0
    np.testing.assert_allclose(got["color"][m], ref["color"][m], atol=1e-6, rtol=0)
    brick = np.isclose(got["color"][m][:, 1], params.brick_color[1])
    pos = texel_positions(mesh, ids)
    px, py = pos[:, 0] / 0.25, pos[:, 1] / 0.125
    px = np.where(fract(py * 0.5) > 0.5, px + 0.5, px)
    # step(fract, pct) is brick exactly where fract <= pct: for pct 0, on a line
    expect = (fract(px) <= pct[0]) & (fract(py) <= pct[1])
    np.testing.assert_array_equal(brick, expect)
    if pct == (1.0, 1.0):
        assert brick.all()
    else:
        assert 0 < brick.sum() < 0.6 * brick.size
        if pct[0] == 0:
            assert (fract(px)[brick] == 0).all()


def test_brick_size_tiny_against_a_texel(device):
    """BrickSize 1e-5 against ~0.02-unit texels: point sampling (--aa none)
    aliases: each texel is brick or mortar by where its centre falls, and
    the brick fraction over many texels tends to the area fraction
    BrickPct.x * BrickPct.y.  (Which texel gets which depends on rounding:
    the fp32 kernel and the fp64 reference are not compared per texel.)"""
    mesh = grid_uvmesh(-1.3, 1.1, n=6)
    params = make_params(lighting="none", brick_size=(1.234567e-5, 1.7654321e-5),
                         brick_pct=(0.7, 0.6),
                         margin=0)
    res = 128
    ids = rasterize(device, mesh.uvs, mesh.faces, res, res)
    got = Shader(device, mesh, res, res, params, ()).tile(ids)["color"][ids > 0]
    brick = np.isclose(got[:, :3], params.brick_color, atol=1e-6).all(1)
    mortar = np.isclose(got[:, :3], params.mortar_color, atol=1e-6).all(1)
    assert (brick | mortar).all()
    assert brick.mean() == pytest.approx(0.7 * 0.6, abs=0.03)


def test_brick_size_huge_against_the_mesh(device):
    """BrickSize 1e6: the mesh lies within one cell, at both signs of x and y.
    Then x >= 0, y >= 0 is the corner of a brick; x < 0 is the previous
    cell's mortar (fract just below 1); y < 0 is the mortar of the row below."""
    mesh = grid_uvmesh(-1.0, 1.0, n=4)
    mesh.positions[:, :2] += 1e-3  # keep texel centres off x = 0 and y = 0
    params = make_params(lighting="none", brick_size=(1e6, 1e6), margin=0)
    got, ref, ext = kernel_and_reference(device, mesh, params, outputs=())
    m = ext > 0
    np.testing.assert_allclose(got["color"][m], ref["color"][m], atol=1e-6)
    pos = texel_positions(mesh, ext)
    brick = np.isclose(got["color"][m][:, 1], params.brick_color[1])
    np.testing.assert_array_equal(brick, (pos[:, 0] >= 0) & (pos[:, 1] >= 0))


def test_negative_coordinates_fract_clamps_like_opencl(device):
    """NumPy's x - floor(x) is exactly 1.0 for tiny negative x; OpenCL's
    fract() clamps below 1.  The reference clamps too, so kernel and
    reference agree on a mesh hugging the origin from all four sides."""
    assert fract(np.array([-1e-20]))[0] == FRACT_MAX64 < 1.0
    assert fract(np.array([np.inf]))[0] == FRACT_MAX64  # like OpenCL's fmin
    mesh = grid_uvmesh(-3e-7, 3e-7, n=2)
    mesh.positions[:, :2] += 1.7e-9
    params = make_params(lighting="none", margin=0)
    got, ref, ext = kernel_and_reference(device, mesh, params, outputs=())
    m = ext > 0
    np.testing.assert_allclose(got["color"][m], ref["color"][m], atol=1e-6)
    colours = np.unique(np.round(got["color"][m][:, :3], 4), axis=0)
    assert len(colours) == 2  # both brick and mortar appear around the origin
    # x, y >= 0: brick; x < 0, y >= 0: the previous cell's mortar; y < 0: the
    # last 15 % of the row below, its mortar
    brick = np.isclose(got["color"][m][:, 1], params.brick_color[1])
    expect = np.isclose(ref["color"][m][:, 1], params.brick_color[1])
    np.testing.assert_array_equal(brick, expect)
    pos = texel_positions(mesh, ext)
    np.testing.assert_array_equal(brick, (pos[:, 0] >= 0) & (pos[:, 1] >= 0))
    assert brick_mask(np.array([[-1e-9, 1e-9]]), (0.3, 0.15), (0.9, 0.85))[0] == 0.0


def test_non_finite_values_are_never_written(tmp_path):
    from baker.errors import BakeInternalError
    from baker.io.files import Transaction
    from baker.io.textures import write_texture

    color = np.zeros((4, 4, 4), np.float32)
    color[1, 2, 0] = np.nan
    txn = Transaction()
    with pytest.raises(BakeInternalError, match="non-finite"):
        write_texture(txn, str(tmp_path / "x.exr"), color, {}, make_params(), {})
    txn.abort()
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------ properties ---
# The stated kernel-vs-reference tolerance for random inputs: 1e-4 in colour
# and light (40x below one 8-bit code value; tests/test_shade.py shows 2e-5
# on tamer inputs), away from brick edges (EDGE_EPS), with the light and the
# eye kept at least ~1 unit from the surface (a light closer than that
# magnifies float32 rounding of LightPosition - ecPosition); for a specular
# exponent below 1, plus the conditioning term of prop_tolerance().
PROP_TOL = 1e-4


def prop_tolerance(params) -> float:
    """PROP_TOL, plus the conditioning of pow(x, e) for e < 1 near x = 0:
    float32 rounding d ~ 4e-7 of reflect . view can move x^e by up to d^e
    (unbounded slope at 0; d^0 = 1: an exponent of 0 is a step)."""
    return PROP_TOL + params.specular * (4e-7) ** min(params.shininess, 1.0)

unit = st.floats(0.0, 1.0, allow_nan=False)
pcts = st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0.0, 1.0))


@st.composite
def scenes(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(1, 7))
    offset = (draw(st.floats(-50, 50)), draw(st.floats(-50, 50)))
    mesh = wavy_grid(rng, n=n, offset=offset)
    mesh.positions[:, 2] *= draw(st.floats(0.0, 3.0))
    mv = translate([draw(st.floats(-1, 1)), draw(st.floats(-1, 1)), draw(st.floats(-8, -4))])
    mv = mv @ rotation(draw(st.floats(-0.8, 0.8)), draw(st.floats(-0.8, 0.8)))
    mv = mv @ translate([-(offset[0]), -(offset[1]), 0.0])  # bring the grid to the eye
    params = make_params(
        lighting=draw(st.sampled_from(["vertex", "texel", "none"])),
        brick_size=(draw(st.floats(0.03, 2.0)), draw(st.floats(0.03, 2.0))),
        brick_pct=(draw(pcts), draw(pcts)),
        brick_color=[draw(unit) for _ in range(3)],
        mortar_color=[draw(unit) for _ in range(3)],
        light_position=(draw(st.floats(-5, 5)), draw(st.floats(-5, 5)), draw(st.floats(0, 6))),
        specular=draw(unit),
        shininess=draw(st.one_of(st.floats(0.0, 1.0), st.floats(1.0, 64.0))),
        modelview=mv.reshape(-1),
        margin=draw(st.integers(0, 4)),
    )
    return mesh, params


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(scene=scenes())
def test_property_kernel_matches_reference(device, scene):
    mesh, params = scene
    got, ref, ext = kernel_and_reference(device, mesh, params, res=(48, 40))
    m = ext != 0
    assert m.any()
    for k in ("color", "light"):
        assert np.all(np.isfinite(got[k]))
    colour = got["color"][m][:, :3]
    top = max(max(params.brick_color), max(params.mortar_color))
    assert colour.min() >= 0.0 and colour.max() <= top + 1e-6
    assert got["light"][m].min() >= 0.0 and got["light"][m].max() <= 1.0 + 1e-6
    near = edge_distance(texel_positions(mesh, ext)[:, :2], params) < EDGE_EPS
    err = np.abs(got["color"][m] - ref["color"][m]).max(axis=1)
    tol = prop_tolerance(params)
    assert (err[~near] <= tol).all(), f"max error {err[~near].max():.3g}"
    assert near.mean() < 0.5  # (exact binary layouts put whole rows on edges)
    np.testing.assert_allclose(got["light"][m], ref["light"][m], atol=tol)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(scene=scenes(), shift=st.tuples(st.integers(-10**6, 10**6), st.integers(-10**6, 10**6),
                                       st.floats(-1e5, 1e5)))
def test_property_bake_is_finite_and_translation_free(scene, shift):
    """End to end through bake() (raster, shade, gutter): finite, in range,
    and unchanged by a whole-period translation with a compensating modelview."""
    mesh, params = scene
    md = build_mesh(mesh.positions, mesh.faces, mesh.normals, mesh.uvs)
    kw = dict(resolution="40x32", uv="keep", lighting=params.lighting, margin=params.margin,
              brick_size=params.brick_size, brick_pct=params.brick_pct,
              brick_color=params.brick_color, mortar_color=params.mortar_color,
              light_position=params.light_position, specular=params.specular,
              shininess=params.shininess)
    a = bake(md, None, modelview=params.modelview, **kw)
    t = np.array([shift[0] * params.brick_size[0], 2 * shift[1] * params.brick_size[1], shift[2]])
    md2 = build_mesh(mesh.positions + t, mesh.faces, mesh.normals, mesh.uvs)
    b = bake(md2, None, modelview=(params.modelview_matrix @ translate(-t)).reshape(-1), **kw)
    for r in (a, b):
        assert np.all(np.isfinite(r.color))
        assert r.color.min() >= 0.0 and r.color[..., :3].max() <= 1.0 + 1e-6
    covered = a.mask > 0
    np.testing.assert_array_equal(a.mask, b.mask)
    assert_images_close("property_translate", b.color[..., :3], a.color[..., :3], valid=covered)
