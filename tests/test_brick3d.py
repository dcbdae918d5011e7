"""The 3D brick (--pattern brick3d, SPEC §2): kernels vs their float64 NumPy
twins (baker/patterns/brick3d.py), the twins and the kernels vs the ground
truth (an exact integral by another route, itself checked against dense
supersampling), its parameters and its degenerate cases.

Tolerances are display values; 1/255 is one 8-bit code value.  The reason
for each is in the test's docstring.
"""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_aa import bake_tile, plane, rotation_uv, sample_edge_distance, tilt_matrix
from test_shade import wavy_grid

from baker import bake
from baker.errors import BakeInputError
from baker.params import make_params
from baker.patterns import brick3d
from baker.patterns.brick3d import (
    brick3d_mask,
    coverage_analytic3,
    crosses_edge3,
    dense_coverage3,
    exact_coverage3,
)
from baker.reference.kernels import shade_reference
from baker.reference.truth import texel_footprints, truth_color
from baker.samples import uv_cube
from baker.unwrap.atlas import UVMesh

CODE = 1.0 / 255.0
PCT3 = (0.9, 0.85, 0.85)


def cube(n=4, size=1.6, centre=(0.061, 0.033, 0.047), rotate=None):
    """baker.samples.uv_cube as a UVMesh (faces off the default joint planes:
    a face on one is a separate case, test_brick3d_face_exactly_on_a_joint_plane);
    `rotate` (3, 3) turns it."""
    pos, nrm, faces, uv = uv_cube(n, size, centre)
    if rotate is not None:
        pos, nrm = pos @ rotate.T, nrm @ rotate.T
    return UVMesh(pos, nrm, uv, faces, np.arange(len(pos)), "cube")


def face_distance(mesh, ext, params, n):
    """Per texel of ext != 0: the smallest distance (cell units) of its n x n
    sample points (its centre for n = 1) to a brick face or a row boundary,
    in brick3d's pattern space: where float32 and float64 may disagree."""
    from baker.pattern_coords import to_pattern_points, to_pattern_vectors
    from baker.reference.glsl import fract
    from baker.reference.kernels import barycentrics, texel_footprint

    h, w = ext.shape
    rows, cols = np.nonzero(ext)
    tri = np.abs(ext[rows, cols]) - 1
    bary = barycentrics(mesh.uvs, mesh.faces, tri, cols + 0.5, h - rows - 0.5, w, h)
    pos = to_pattern_points(np.einsum("nk,nki->ni", bary, mesh.positions[mesh.faces[tri]]),
                            params)
    qi, qj = (to_pattern_vectors(q, params) for q in
              texel_footprint(mesh.uvs, mesh.faces, mesh.positions, tri, w, h))
    size, pct = np.asarray(params.brick_size), params.brick_pct
    dist = np.full(len(tri), np.inf)
    offs = (np.arange(n) + 0.5) / n - 0.5 if n > 1 else [0.0]
    for t in offs:
        for s in offs:
            q = (pos + s * qi + t * qj) / size
            half = fract(q[:, 1] * 0.5)
            off = np.where(half > 0.5, 0.5, 0.0)
            d = [np.abs(half - 0.5) * 2]
            for k, shift in ((0, off), (1, 0.0), (2, off)):
                f = fract(q[:, k] + shift)
                d += [f, np.abs(f - pct[k]), 1 - f]
            dist = np.minimum(dist, np.minimum.reduce(d))
    return dist


def unlit_errors(device, mesh, params, res):
    """Kernel colour vs the exact ground truth on covered texels: (max, rmse)
    in code values, and how many texels the footprints' edges cross."""
    ids, _, color = bake_tile(device, mesh, params, res)
    truth = truth_color(mesh, ids, params)
    m = ids > 0
    e = np.abs(color[m][:, :3] - truth[m]) * 255
    fp = texel_footprints(mesh, ids, params)
    mixed = brick3d.may_cross(fp["c"], fp["a"], fp["b"], params).sum()
    return e.max(), np.sqrt((e**2).mean()), mixed


# ------------------------------------------------------ parameters ---
def test_brick3d_parameters_default_and_refuse_per_spec():
    p = make_params(pattern="brick3d")
    assert p.brick_size == (0.30, 0.15, 0.15) and p.brick_pct == (0.90, 0.85, 0.85)
    p = make_params(pattern="brick3d", brick_size="0.2,0.1", brick_pct="0.8 0.7")
    assert p.brick_size == (0.2, 0.1, 0.15) and p.brick_pct == (0.8, 0.7, 0.85)
    p = make_params(pattern="brick3d", brick_size="0.2,0.1,0.3", brick_pct="0.8,0.7,0.6")
    assert p.brick_size == (0.2, 0.1, 0.3) and p.brick_pct == (0.8, 0.7, 0.6)
    assert p.output_key()["brick_size"] == [0.2, 0.1, 0.3]
    with pytest.raises(BakeInputError, match="two numbers .* for pattern brick"):
        make_params(brick_size="0.2,0.1,0.3")
    with pytest.raises(BakeInputError, match="brick-pct must be 2 or 3 numbers"):
        make_params(pattern="brick3d", brick_pct="0.5")
    with pytest.raises(BakeInputError, match="brick-pct must be fractions"):
        make_params(pattern="brick3d", brick_pct="0.5,0.5,1.5")
    assert make_params().brick_size == (0.30, 0.15)  # the book's brick unchanged


# ------------------------------------------------------ kernel vs twin ---
@pytest.mark.parametrize("aa", ["none", "smooth", "analytic", "ssaa:3", "adaptive:3"])
def test_brick3d_kernel_matches_reference(device, aa):
    """Kernel (float32) vs the float64 twin, covered and gutter texels, on a
    displaced grid and a tilted, rotated plane (z varies), random
    parameters, texel lighting.

    Tolerance 2e-4 (0.05 code values), as the brick's: float32 positions
    carry ~1e-7 relative error; analytic's clipped polygon vertices move by
    that over the footprint's gradients (it has no division by the
    footprint's area: the (s, t) square has area 1).  Excluded: texels with
    a sample point within 1e-5 cell units of a brick face (float32 and
    float64 may decide differently there)."""
    rng = np.random.default_rng(7)
    meshes = [wavy_grid(rng, offset=rng.uniform(-3, 3, 2)),
              plane(rotation_uv(23, shear=0.3), tilt=tilt_matrix(62, 20))]
    for mesh in meshes:
        params = make_params(
            pattern="brick3d", aa=aa, lighting="texel", margin=3,
            brick_size=rng.uniform(0.08, 0.4, 3), brick_pct=rng.uniform(0.5, 0.95, 3),
            brick_color=rng.uniform(0, 1, 3), mortar_color=rng.uniform(0, 1, 3))
        _, ext, got = bake_tile(device, mesh, params, (64, 56), margin=3)
        ref = shade_reference(mesh, ext, params)["color"]
        m = ext != 0
        n = params.aa_samples if aa.startswith(("ssaa", "adaptive")) else 1
        near = face_distance(mesh, ext, params, n) < 1e-5
        err = np.abs(got[m] - ref[m]).max(axis=1)
        bad = (err > 2e-4) & ~near
        assert not bad.any(), f"{aa}: {bad.sum()} texels off by up to {err[bad].max():.3g}"
        assert near.mean() < 0.05 and (ext < 0).any()


@pytest.mark.parametrize("aa", ["smooth", "analytic", "adaptive:3"])
def test_brick3d_fp64_kernels_match_reference(device, aa):
    """Double-precision kernels agree with the twins to 1e-6 on a tilted,
    sheared plane (the same algorithms, both in double; sample decisions
    may differ within rounding of a face: 99.9 %, all for analytic)."""
    if not device.has_fp64:
        pytest.skip("device has no fp64")
    mesh = plane(rotation_uv(23, shear=0.4), tilt=tilt_matrix(70, 35))
    params = make_params(pattern="brick3d", aa=aa, lighting="texel", precision="fp64")
    ids, _, got = bake_tile(device, mesh, params, 64)
    ref = shade_reference(mesh, ids, params)["color"]
    m = ids > 0
    err = np.abs(got[m][:, :3] - ref[m][:, :3]).max(axis=1)
    assert (err <= 1e-6).mean() >= (1.0 if aa == "analytic" else 0.999), err.max()


# ------------------------------------------------------- ground truth ---
# added to hypothesis's centres: its favourite 0.0 puts axis-aligned
# footprints exactly on joint planes, where point samples and exact
# integrals may take either side (a separate, deterministic test)
JITTER = np.array([0.00314159, 0.00271828, 0.00141421])
FOOTPRINT = dict(cx=st.floats(-30, 30), cy=st.floats(-30, 30), cz=st.floats(-30, 30),
                 a=st.lists(st.floats(-1, 1), min_size=3, max_size=3),
                 b=st.lists(st.floats(-1, 1), min_size=3, max_size=3),
                 pct=st.lists(st.floats(0, 1), min_size=3, max_size=3))


@settings(max_examples=60, deadline=None)
@given(**FOOTPRINT)
def test_exact_truth_is_additive_and_matches_dense(cx, cy, cz, a, b, pct):
    """The ground truth (cell polygons by half-plane intersection) is
    additive over the footprint's quarters (1e-9) and within 0.01 of
    200 x 200 stratified samples (their Riemann error, footprints up to
    two cells a side, any orientation; not collapsed ones, whose filter is
    a point or line sample that rounding may put on either side of a face)."""
    c, a, b = np.array([[cx, cy, cz]]) + JITTER, np.array([a]), np.array([b])
    assume(np.linalg.norm(np.cross(a[0], b[0])) >= 1e-4)
    whole = exact_coverage3(c, a, b, pct)
    quarters = [exact_coverage3(c + s * a / 4 + t * b / 4, a / 2, b / 2, pct)
                for s in (-1, 1) for t in (-1, 1)]
    np.testing.assert_allclose(whole, np.mean(quarters, axis=0), atol=1e-9)
    np.testing.assert_allclose(whole, dense_coverage3(c, a, b, pct, 200), atol=0.01)


@settings(max_examples=100, deadline=None)
@given(**FOOTPRINT)
def test_analytic3_is_exact(cx, cy, cz, a, b, pct):
    """--aa analytic (twin) equals the ground truth to 1e-9 on random
    footprints in any orientation (collapsed ones too: it integrates over
    the (s, t) square, whose area is 1, so nothing is divided by the
    footprint's area), and so is within 0.01 of dense supersampling."""
    c, a, b = np.array([[cx, cy, cz]]) + JITTER, np.array([a]), np.array([b])
    got = coverage_analytic3(c, a, b, pct)
    np.testing.assert_allclose(got, exact_coverage3(c, a, b, pct), atol=1e-9)
    if np.linalg.norm(np.cross(a[0], b[0])) >= 1e-4:
        np.testing.assert_allclose(got, dense_coverage3(c, a, b, pct, 128), atol=0.02)


def test_analytic3_known_values():
    """Footprints spanned by lattice periods ((1, 0, 0) and (0, 2, 0): a
    cell pair in an xy plane; on a z-plane at a brick's depth) cover
    pct.x pct.y; in a plane of constant x inside a brick, pct.y pct.z in
    shape (0, 2, 0) x (0, 0, 1); a tiny box inside a brick is 1."""
    rng = np.random.default_rng(3)
    c = rng.uniform(-50, 50, (100, 3))
    c[:, 2] = np.round(c[:, 2]) + 0.3  # in the brick band of z in even rows...
    a = np.tile([1.0, 0.0, 0.0], (100, 1))
    b = np.tile([0.0, 2.0, 0.0], (100, 1))
    pct = (0.7, 0.6, 0.9)  # ...and of odd rows (0.3 + 0.5 < 0.9)
    np.testing.assert_allclose(coverage_analytic3(c, a, b, pct), 0.7 * 0.6, atol=1e-12)
    c[:, 0] = np.round(c[:, 0]) + 0.1  # x in the brick band for both parities (0.6 < 0.7)
    a, b = np.tile([0.0, 2.0, 0.0], (100, 1)), np.tile([0.0, 0.0, 1.0], (100, 1))
    np.testing.assert_allclose(coverage_analytic3(c, a, b, pct), 0.6 * 0.9, atol=1e-12)
    tiny = np.full((1, 3), 1e-3)
    inside = np.array([[0.3, 0.3, 0.3]])
    assert coverage_analytic3(inside, tiny, tiny * [1, -1, 1], PCT3)[0] == 1.0


@settings(max_examples=60, deadline=None)
@given(**FOOTPRINT)
def test_brick3d_edge_test_is_conservative(cx, cy, cz, a, b, pct):
    """crosses_edge3 False => the pattern is constant on the footprint: 48 x 48
    samples all equal the centre's value."""
    c, a, b = np.array([[cx, cy, cz]]) + JITTER, np.array([a]) * 0.4, np.array([b]) * 0.4
    assume(not crosses_edge3(c, a, b, pct)[0])
    cov = dense_coverage3(c, a, b, pct, 48)[0]
    assert cov in (0.0, 1.0) and cov == brick3d_mask(c, pct)[0]


# --------------------------------------------------- error bounds ---
ROT = tilt_matrix(37, 60) @ tilt_matrix(50, -20)


def moved(mesh, t):
    """mesh translated by t (so a plane through the origin leaves the joints)."""
    return UVMesh(mesh.positions + np.asarray(t), mesh.normals, mesh.uvs, mesh.faces,
                  mesh.vmapping, "moved")


BOUND_CASES = {
    "plane-tilted-rotated": lambda: plane(rotation_uv(27, shear=0.2), tilt=tilt_matrix(65, 25)),
    "plane-vertical": lambda: moved(plane(rotation_uv(-15), tilt=tilt_matrix(90, 0)),
                                    (0.01, 0.021, 0.013)),
    "cube": lambda: cube(),
    "cube-rotated": lambda: cube(rotate=ROT),
}


@pytest.mark.parametrize("case", sorted(BOUND_CASES))
def test_brick3d_analytic_error_bounds(device, case):
    """Issue 11 bound: analytic max error <= 1/255 and RMSE <= 0.1/255
    against the float64 ground truth, unlit, on planes tilted out of xy and
    rotated, and on a cube (axis-aligned and turned); 'none' is far off
    (the test can fail) and many texels straddle faces."""
    mesh = BOUND_CASES[case]()
    params = make_params(pattern="brick3d", aa="analytic", lighting="none")
    mx, rmse, mixed = unlit_errors(device, mesh, params, 128)
    assert mx <= 1.0 and rmse <= 0.1, (mx, rmse)
    assert mixed > 300
    mx0, rmse0, _ = unlit_errors(device, mesh, make_params(pattern="brick3d", lighting="none"),
                                 128)
    assert mx0 > 20 and rmse0 > 3


def test_brick3d_analytic_error_bounds_on_the_sphere(device, tmp_path):
    """The same bound on the bundled sphere, unwrapped by xatlas (every
    orientation of the surface at once)."""
    from conftest import MESHES

    r = bake(f"{MESHES}/sphere.obj", None, pattern="brick3d", aa="analytic", lighting="none",
             resolution=160, margin=2, cache=False)
    truth = truth_color(r.uvmesh, r.ids, r.params)
    m = r.ids > 0
    e = np.abs(r.color[m][:, :3] - truth[m]) * 255
    assert e.max() <= 1.0 and np.sqrt((e**2).mean()) <= 0.1, (e.max(), np.sqrt((e**2).mean()))


# ------------------------------------------------------- degenerate ---
@pytest.mark.parametrize("aa", ["none", "analytic", "ssaa:3", "smooth"])
def test_brick3d_on_z0_and_with_pct_z_1_is_the_books_brick(device, aa):
    """SPEC §2: on the plane z = 0 brick3d is the book's pattern; and with
    BrickPct.z = 1 it is the book's pattern on any surface (z is brick
    everywhere): within 2e-4 (two kernels, float32) of --pattern brick."""
    flat = plane(rotation_uv(21, shear=0.3))
    tilted = plane(rotation_uv(21, shear=0.3), tilt=tilt_matrix(50, 30))
    for mesh, pz in ((flat, 0.85), (tilted, 1.0)):
        p2 = make_params(aa=aa, lighting="none")
        p3 = make_params(pattern="brick3d", aa=aa, lighting="none", brick_pct=(0.9, 0.85, pz))
        ids, _, a = bake_tile(device, mesh, p2, 64)
        _, _, b = bake_tile(device, mesh, p3, 64)
        m = ids > 0
        near = sample_edge_distance(mesh, ids, p2, 3 if aa == "ssaa:3" else 1) < 1e-5
        err = np.abs(a[m] - b[m]).max(axis=1)
        assert (err[~near] <= 2e-4).all(), err.max()


@pytest.mark.parametrize("aa", ["none", "analytic", "ssaa:3", "adaptive:3", "smooth"])
def test_brick3d_pct_z_0_is_all_mortar(device, aa):
    """BrickPct.z = 0: no brick has depth, so every texel off the joint
    planes is mortar, in every AA mode (a face exactly on a joint plane:
    see the next test)."""
    mesh = plane(rotation_uv(21), tilt=tilt_matrix(50, 30))
    params = make_params(pattern="brick3d", aa=aa, lighting="none", brick_pct=(0.9, 0.85, 0.0))
    ids, _, got = bake_tile(device, mesh, params, 64)
    m = ids > 0
    np.testing.assert_allclose(got[m][:, :3], np.tile(params.mortar_color, (m.sum(), 1)),
                               atol=2e-4 if aa == "analytic" else 1e-6)


@pytest.mark.parametrize("aa", ["none", "analytic", "ssaa:3", "adaptive:3"])
def test_brick3d_face_exactly_on_a_joint_plane(device, aa):
    """A face of constant z exactly on a joint plane (z / BrickSize.z =
    BrickPct.z in even rows, a whole number in odd rows) takes the brick
    side, as GLSL's step does (position == BrickPct is brick): the book's
    pattern there, in every mode, and finite (the host keeps z exact: the
    float64 twin's barycentric interpolation does not, so it is compared a
    hair above the plane, z + 1e-3, where even rows turn to mortar)."""
    size, pct = (0.3, 0.15, 0.25), (0.9, 0.85, 0.5)
    for z, book in ((0.125, True), (0.126, False)):
        pos = plane(rotation_uv(13)).positions.copy()
        pos[:, 2] = z
        base = plane(rotation_uv(13))
        mesh = UVMesh(pos, base.normals, base.uvs, base.faces, base.vmapping, "joint")
        p3 = make_params(pattern="brick3d", aa=aa, lighting="none", brick_size=size,
                         brick_pct=pct)
        ids, _, got = bake_tile(device, mesh, p3, 64)
        m = ids > 0
        assert np.isfinite(got).all()
        if not book:
            ref = shade_reference(mesh, ids, p3)["color"]
            assert np.abs(got[m] - ref[m]).max() <= 2e-4
        _, _, flat = bake_tile(device, mesh, make_params(aa=aa, lighting="none",
                                                          brick_size=size[:2],
                                                          brick_pct=pct[:2]), 64)
        same = np.abs(got[m] - flat[m]).max(axis=1) <= 2e-4
        assert same.all() if book else same.mean() < 0.8
