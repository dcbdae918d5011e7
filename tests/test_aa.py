"""Antialiasing: kernels vs their float64 NumPy twins, and everything vs the
ground truth (baker/reference/truth.py, the box filter over each texel's footprint).

Tolerances (the reason for each is in the test's docstring) are stated in
display values; 1/255 is one 8-bit code value.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scripts_meshes import grid_faces
from test_shade import edge_distance, wavy_grid

from baker.params import make_params
from baker.patterns.brick import coverage_analytic, crosses_edge, dense_coverage, exact_coverage
from baker.raster import rasterize
from baker.reference.gutter import gutter_ids
from baker.reference.kernels import barycentrics, shade_reference, texel_footprint
from baker.reference.truth import texel_footprints, truth_color
from baker.shade import Shader
from baker.unwrap.atlas import UVMesh

CODE = 1.0 / 255.0
PCT = (0.9, 0.85)


def plane(uv_affine, n=4, size=2.0, tilt=None):
    """n x n grid over [-size/2, size/2]^2 (z = 0, or tilted by the 3x3 `tilt`),
    UVs = uv_affine (2, 3) applied to (x, y, 1) of the untilted grid."""
    t = np.linspace(-size / 2, size / 2, n + 1)
    x, y = np.meshgrid(t, t)
    flat = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    uv = np.c_[flat[:, :2], np.ones(len(flat))] @ np.asarray(uv_affine, np.float64).T
    nrm = np.tile([0.0, 0.0, 1.0], (len(flat), 1))
    pos = flat
    if tilt is not None:
        pos, nrm = flat @ tilt.T, nrm @ tilt.T
    return UVMesh(pos, nrm, uv, grid_faces(n, n, False, False), np.arange(len(pos)), "test")


def rotation_uv(deg, scale=0.45, shear=0.0, centre=(0.5, 0.5)):
    th = np.deg2rad(deg)
    r = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    m = r @ np.array([[1.0, shear], [0.0, 1.0]]) * scale
    return np.c_[m, centre]


def tilt_matrix(deg, axis_deg=45.0):
    ax = np.deg2rad(axis_deg)
    u = np.array([np.cos(ax), np.sin(ax), 0.0])
    k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    t = np.deg2rad(deg)
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * k @ k


def bake_tile(device, mesh, params, res, margin=0):
    w, h = (res, res) if np.isscalar(res) else res
    ids = rasterize(device, mesh.uvs, mesh.faces, w, h)
    ext = gutter_ids(ids, margin)
    color = Shader(device, mesh, w, h, params).tile(ext)["color"]
    return ids, ext, color


def errors_vs_truth(device, mesh, params, res):
    """Kernel colour vs ground truth on covered texels: (max, rmse) in code values."""
    ids, _, color = bake_tile(device, mesh, params, res)
    truth = truth_color(mesh, ids, params)
    m = ids > 0
    e = np.abs(color[m][:, :3] - truth[m]) * 255
    return e.max(), np.sqrt((e**2).mean())


# ------------------------------------------------------ kernel vs twin ---
def sample_edge_distance(mesh, ext, params, n):
    """Per texel: smallest edge distance (cell units) over its n x n samples."""
    h, w = ext.shape
    rows, cols = np.nonzero(ext)
    tri = np.abs(ext[rows, cols]) - 1
    b = barycentrics(mesh.uvs, mesh.faces, tri, cols + 0.5, h - rows - 0.5, w, h)
    pos = np.einsum("nk,nki->ni", b, mesh.positions[mesh.faces[tri]])
    qi, qj = texel_footprint(mesh.uvs, mesh.faces, mesh.positions, tri, w, h)
    dist = np.full(len(tri), np.inf)
    offs = (np.arange(n) + 0.5) / n - 0.5
    for t in offs:
        for s in offs:
            p = pos + s * qi + t * qj
            dist = np.minimum(dist, edge_distance(p[:, :2], params))
    return dist


@pytest.mark.parametrize("aa", ["smooth", "analytic", "ssaa:3", "adaptive:3"])
def test_aa_kernel_matches_reference(device, aa):
    """Kernel (float32) vs its float64 twin, covered and gutter texels, random
    geometry, normals and parameters, texel lighting.

    Tolerance 2e-4 (0.05 code values): float32 positions carry ~1e-7 relative
    error; analytic divides integrals by the footprint area (conditioning up to
    ~1e3 for the thinnest footprints it integrates), smooth's smoothstep has
    slope <= 1.5 / (half the footprint width).  Excluded: texels with a sample
    point (the centre for smooth, every sample for ssaa/adaptive) within 1e-5
    cell units of an edge, where float32 and float64 may decide differently."""
    rng = np.random.default_rng(11)
    for trial in range(2):
        params = make_params(
            aa=aa, lighting="texel", margin=3,
            brick_size=rng.uniform(0.08, 0.4, 2), brick_pct=rng.uniform(0.5, 0.95, 2),
            brick_color=rng.uniform(0, 1, 3), mortar_color=rng.uniform(0, 1, 3),
        )
        mesh = wavy_grid(rng, offset=rng.uniform(-3, 3, 2))
        res = (72, 64) if trial == 0 else (40, 48)
        ids, ext, got = bake_tile(device, mesh, params, res, margin=3)
        ref = shade_reference(mesh, ext, params)["color"]
        m = ext != 0
        n = params.aa_samples if aa.startswith(("ssaa", "adaptive")) else 1
        near = sample_edge_distance(mesh, ext, params, n) < 1e-5
        err = np.abs(got[m] - ref[m]).max(axis=1)
        bad = (err > 2e-4) & ~near
        assert not bad.any(), f"{aa}: {bad.sum()} texels off by up to {err[bad].max():.3g}"
        assert near.mean() < 0.05
        assert (ext < 0).any()  # gutter texels were compared too


@pytest.mark.parametrize("aa", ["smooth", "analytic", "ssaa:3", "adaptive:3"])
def test_fp64_kernels_match_reference(device, aa):
    """The double-precision variants agree with the float64 twins to 1e-6 on
    rotated, sheared, tilted footprints (the same algorithms, both in double;
    sample decisions may differ only for samples within rounding of an edge,
    so 99.9 % of the texels are required, all of them for analytic)."""
    if not device.has_fp64:
        pytest.skip("device has no fp64")
    mesh = plane(rotation_uv(23, shear=0.4), tilt=tilt_matrix(70))
    params = make_params(aa=aa, lighting="texel", precision="fp64")
    ids, _, got = bake_tile(device, mesh, params, 64)
    ref = shade_reference(mesh, ids, params)["color"]
    m = ids > 0
    err = np.abs(got[m][:, :3] - ref[m][:, :3]).max(axis=1)
    assert (err <= 1e-6).mean() >= (1.0 if aa == "analytic" else 0.999), err.max()


# (UV affine, tilt) per footprint shape.  The near-aligned footprints are off
# an axis by ~5e-3 (0.3 degrees) and ~5e-5 (0.003 degrees): above the one-box
# shortcut's 1e-6 test, so they take the general path, and close enough to an
# axis that a shortcut looser than 1e-4 would take them to the bounding box.
GENERAL_FOOTPRINTS = {
    "rotated": (rotation_uv(23), None),
    "sheared": (rotation_uv(-31, shear=0.6), None),
    "tilted": (rotation_uv(11, shear=0.2), tilt_matrix(65)),
    "near-aligned": (rotation_uv(0.3), None),
    "near-aligned-tilted": (rotation_uv(90.2, shear=0.002), tilt_matrix(1)),
    "barely-rotated": (rotation_uv(0.003), None),
}


@pytest.mark.parametrize("case", list(GENERAL_FOOTPRINTS))
@pytest.mark.parametrize("aa", ["analytic", "smooth"])
def test_aa_kernel_matches_reference_on_general_footprints(device, aa, case):
    """Kernel (float32) vs its float64 twin on rotated, sheared, tilted and
    nearly axis-aligned footprints, so the general analytic integrator (the
    parallelogram split into rows and vertex intervals, its chains and the
    pulse integral's kink and wide forms) meets its twin in float32, not only
    in the fp64 test.  Brick colour 1, mortar 0, unlit: colour = coverage.
    Footprints under one cell (the kink form, two brick fractions, so each
    kink meets a range) and over one (the wide form).

    Tolerance 1e-5 in coverage: float32 footprints carry ~1e-7 relative
    error and these footprints' area is at least a tenth of their bounding
    box, so the division by the area keeps the error near 3e-6 (the most
    seen on PoCL); 1e-5 leaves room for another device's float32 and stays
    5x under a 0.1 % change of one kink term (>= 5e-5 here) and 4x under
    the bounding box that a shortcut looser than 1e-4 would take (4e-5 on
    the barely-rotated case, 2e-3 on the near-aligned ones)."""
    uv, tilt = GENERAL_FOOTPRINTS[case]
    mesh = plane(uv, tilt=tilt)
    for size, pct in ((0.05, (0.8, 0.7)), (0.05, (0.35, 0.6)), (0.02, (0.8, 0.7))):
        params = make_params(aa=aa, lighting="none", brick_size=(size, 0.6 * size),
                             brick_pct=pct, brick_color=(1, 1, 1),
                             mortar_color=(0, 0, 0))
        ids, _, got = bake_tile(device, mesh, params, 64)
        ref = shade_reference(mesh, ids, params)["color"]
        m = ids > 0
        err = np.abs(got[m][:, :3] - ref[m][:, :3]).max(axis=1)
        # smooth decides the row offset at the texel centre: not where that
        # centre is within rounding of a row edge
        near = sample_edge_distance(mesh, ids, params, 1) < 1e-5 if aa == "smooth" else False
        bad = (err > 1e-5) & ~near
        assert not bad.any(), f"{size}: {bad.sum()} texels off by up to {err[bad].max():.3g}"
        # most footprints straddle an edge: the integrator is compared, not constants
        assert ((ref[m][:, 0] > 0.01) & (ref[m][:, 0] < 0.99)).mean() > 0.5


def test_adaptive_equals_ssaa_and_skips_interior(device):
    """adaptive:N is ssaa:N: on texels the (reference) edge test calls
    interior every sample agrees with the centre, so the kernel's one sample
    gives the same value within float rounding; elsewhere it runs the same
    N x N code.  Most texels of a typical bake are interior."""
    mesh = plane(rotation_uv(17))
    for n in (2, 5):
        p_ss = make_params(aa=f"ssaa:{n}", lighting="vertex", margin=2)
        p_ad = make_params(aa=f"adaptive:{n}", lighting="vertex", margin=2)
        ids, ext, ss = bake_tile(device, mesh, p_ss, 128, margin=2)
        _, _, ad = bake_tile(device, mesh, p_ad, 128, margin=2)
        m = ext != 0
        fp = texel_footprints(mesh, ext, p_ss)
        interior = ~crosses_edge(fp["c"], fp["a"], fp["b"], p_ss.brick_pct)
        assert interior.mean() > 0.5
        diff = np.abs(ad[m] - ss[m]).max(axis=1)
        assert diff[interior].max() <= 1e-6
        assert diff.max() <= 1e-6


# ------------------------------------------------------- ground truth ---
def test_exact_coverage_known_values():
    """Parallelograms spanned by lattice periods ((1, 0) and (k, 2): one brick
    cell pair, any shear) are fundamental domains: coverage = pct.x * pct.y
    exactly, wherever they sit; a box inside one brick is 1, in mortar 0."""
    rng = np.random.default_rng(3)
    c = rng.uniform(-50, 50, (200, 2))
    k = rng.integers(-3, 4, 200).astype(float)
    a = np.tile([1.0, 0.0], (200, 1))
    b = np.stack([k, np.full(200, 2.0)], 1)
    for pct in ((0.9, 0.85), (0.3, 0.7), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)):
        np.testing.assert_allclose(exact_coverage(c, a, b, pct), pct[0] * pct[1], atol=1e-12)
        np.testing.assert_allclose(exact_coverage(c, b, a, pct), pct[0] * pct[1], atol=1e-12)
    small = np.full((2, 2), 0.01)
    small[:, 1] = [0.0, 0.0]
    other = np.array([[0.0, 0.01], [0.0, 0.01]])
    centre = np.array([[0.4, 0.4], [0.95, 0.4]])  # in a brick / in a vertical joint
    np.testing.assert_allclose(exact_coverage(centre, small, other, PCT), [1.0, 0.0])


@settings(max_examples=60, deadline=None)
@given(
    cx=st.floats(-20, 20), cy=st.floats(-20, 20),
    ax=st.floats(-1, 1), ay=st.floats(-1, 1), bx=st.floats(-1, 1), by=st.floats(-1, 1),
    px=st.floats(0, 1), py=st.floats(0, 1),
)
def test_exact_coverage_is_additive_and_matches_dense(cx, cy, ax, ay, bx, by, px, py):
    """Exact integration is additive: a footprint's coverage is the mean of its
    four quarters' (to 1e-9).  Against 256 x 256 stratified point samples it
    agrees within 0.01 (the Riemann sum's error: strata cut by an edge, for
    footprints up to one cell a side)."""
    c = np.array([[cx, cy]])
    a, b = np.array([[ax, ay]]), np.array([[bx, by]])
    assume(abs(ax * by - ay * bx) >= 1e-3)
    pct = (px, py)
    whole = exact_coverage(c, a, b, pct)
    quarters = [exact_coverage(c + s * a / 4 + t * b / 4, a / 2, b / 2, pct)
                for s in (-1, 1) for t in (-1, 1)]
    np.testing.assert_allclose(whole, np.mean(quarters, axis=0), atol=1e-9)
    np.testing.assert_allclose(whole, dense_coverage(c, a, b, pct, 256), atol=0.01)


@settings(max_examples=80, deadline=None)
@given(
    cx=st.floats(-1e3, 1e3), cy=st.floats(-1e3, 1e3),
    ax=st.floats(-0.6, 0.6), ay=st.floats(-0.6, 0.6), bx=st.floats(-0.6, 0.6),
    by=st.floats(-0.6, 0.6), px=st.floats(0, 1), py=st.floats(0, 1),
)
def test_analytic_matches_dense_supersampling(cx, cy, ax, ay, bx, by, px, py):
    """--aa analytic (float64 twin) on random footprints and parameters: within
    0.01 of 256 x 256 dense supersampling (its Riemann error), and within 1e-6
    of the exact integral: it is exact, not an approximation, for every
    footprint with area >= 1e-4 of its bounding box (thinner ones: bounding box).
    1e-6, not float64's 1e-16: an edge within ~1e-7 of an axis makes the
    closed form divide by that component, amplifying rounding by up to 1e9
    (found by hypothesis: ax = 1.19e-7, ay = 0.5 is off by 1.8e-7)."""
    c = np.array([[cx, cy]])
    a, b = np.array([[ax, ay]]), np.array([[bx, by]])
    area, box = abs(ax * by - ay * bx), (abs(ax) + abs(bx)) * (abs(ay) + abs(by))
    assume(area >= 1e-3 * box and area >= 1e-4)
    pct = (px, py)
    got = coverage_analytic(c, a, b, pct)
    np.testing.assert_allclose(got, dense_coverage(c, a, b, pct, 256), atol=0.01)
    np.testing.assert_allclose(got, exact_coverage(c, a, b, pct), atol=1e-6)


# most random footprints cross an edge of the pattern (a run may keep one
# draw in seven), so the filter health check would fail a correct kernel
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    cx=st.floats(-30, 30), cy=st.floats(-30, 30),
    ax=st.floats(-0.4, 0.4), ay=st.floats(-0.4, 0.4), bx=st.floats(-0.4, 0.4),
    by=st.floats(-0.4, 0.4), px=st.floats(0, 1), py=st.floats(0, 1),
)
def test_edge_test_is_conservative(cx, cy, ax, ay, bx, by, px, py):
    """crosses_edge False => the pattern is constant on the footprint: all of
    64 x 64 samples and the four corners equal the centre's value."""
    c = np.array([[cx, cy]])
    a, b = np.array([[ax, ay]]), np.array([[bx, by]])
    pct = (px, py)
    assume(not crosses_edge(c, a, b, pct)[0])
    cov = dense_coverage(c, a, b, pct, 64)[0]
    corners = [dense_coverage(c + s * a / 2 + t * b / 2, 0 * a, 0 * b, pct, 1)[0]
               for s in (-1, 1) for t in (-1, 1)]
    assert cov in (0.0, 1.0)
    assert all(v == cov for v in corners)


def test_lit_truth_converges():
    """The lit truth's light quadrature (S x S sub-footprints, light at each
    centre, pattern exact) converges: on a coarse grid with jittered normals
    (the light varies fast: a harsh case) S = 16 changes no texel by more than
    0.25 code values from the default S = 8, a quarter of the S = 4 -> 8 step
    (second order), and the centre-only light (S = 1) is far off there."""
    rng = np.random.default_rng(2)
    mesh = wavy_grid(rng)
    from baker.reference.kernels import raster_reference

    ids = raster_reference(mesh.uvs, mesh.faces, 48, 48)
    for lighting in ("vertex", "texel"):
        params = make_params(lighting=lighting)
        t = {s: truth_color(mesh, ids, params, light_samples=s) for s in (1, 4, 8, 16)}
        d48 = np.abs(t[4] - t[8]).max() * 255
        d816 = np.abs(t[8] - t[16]).max() * 255
        assert d816 < 0.25 and d816 < 0.4 * d48
        assert np.abs(t[1] - t[16]).max() * 255 > 1.0


# --------------------------------------------------- error bounds ---
@pytest.mark.parametrize("lighting", ["none", "vertex", "texel"])
def test_analytic_exact_on_axis_aligned_plane(device, lighting):
    """Issue bound: analytic max error <= 1/255 and RMSE <= 0.25/255 against
    ground truth on a plane whose UVs are an axis-aligned affine image of its
    xy (anisotropic scale, mirrored v, offset), lit or not; and 'none' is far
    from it (the test can fail)."""
    uv = np.array([[0.41, 0.0, 0.52], [0.0, -0.37, 0.49]])
    mesh = plane(uv)
    params = make_params(aa="analytic", lighting=lighting)
    mx, rmse = errors_vs_truth(device, mesh, params, 160)
    assert mx <= 1.0 and rmse <= 0.25, (mx, rmse)
    mx0, rmse0 = errors_vs_truth(device, mesh, make_params(aa="none", lighting=lighting), 160)
    assert mx0 > 20 and rmse0 > 5


@pytest.mark.parametrize("case", ["rotated", "sheared", "tilted"])
def test_analytic_on_rotated_and_sheared_planes(device, case):
    """Issue bound: RMSE <= 1.5/255 on rotated or sheared footprints.  Ours is
    exact there too, so max <= 1/255 is asserted as well; ssaa:4 for scale."""
    uv = rotation_uv(30) if case == "rotated" else rotation_uv(-12, shear=0.6)
    tilt = tilt_matrix(80, 30) if case == "tilted" else None
    mesh = plane(uv, tilt=tilt)
    params = make_params(aa="analytic", lighting="vertex")
    mx, rmse = errors_vs_truth(device, mesh, params, 128)
    assert rmse <= 1.5 and mx <= 1.0, (mx, rmse)
    mx4, rmse4 = errors_vs_truth(device, mesh, make_params(aa="ssaa:4", lighting="vertex"), 128)
    assert rmse4 > rmse


def riemann_error(c, a, b, pct, n):
    """(N,) float64 bound on how far ``dense_coverage(c, a, b, pct, n)`` can
    be from the exact brick fraction of each footprint: 1 / (2n) per pattern
    edge line crossing it.  A straight edge cuts each of the n sample rows
    (or columns, whichever it is not parallel to) of the footprint's
    midpoint rule at one place, where the rule errs by at most half a
    sample's share; the lines are y = k and k + pct_y (row edges), x = k,
    k + pct_x, k + 1/2 and k + 1/2 + pct_x (joints, both row parities), in
    the pattern space of ``_pattern_samples`` (unit bricks).  Thin bricks
    put several in one texel (0.02 held for one or two)."""
    half = 0.5 * (np.abs(a) + np.abs(b))  # the footprint's half extent per axis
    lo, hi = c - half, c + half

    def lines(axis, offsets):
        return sum(np.maximum(0, np.floor(hi[:, axis] - o) - np.ceil(lo[:, axis] - o) + 1)
                   for o in offsets)

    px, py = pct[0], pct[1]
    crossing = lines(0, (0.0, px, 0.5, 0.5 + px)) + lines(1, (0.0, py))
    return crossing / (2.0 * n)


def test_riemann_error_bounds_the_dense_sum():
    """The bound holds against exact coverage on random footprints, small
    and large against a brick (thin bricks), and is not vacuous: some
    footprint's error comes within a factor 2 of it."""
    rng = np.random.default_rng(7)
    pct = (0.8, 0.35)
    for size in (0.1, 0.6):
        c = rng.uniform(-3, 3, (2000, 2))
        a, b = rng.normal(0, size, (2000, 2)), rng.normal(0, size, (2000, 2))
        err = np.abs(dense_coverage(c, a, b, pct, 16) - exact_coverage(c, a, b, pct))
        bound = riemann_error(c, a, b, pct, 16)
        assert (err <= bound + 1e-9).all()  # + 1e-9: exact_coverage's rounding
    small = rng.normal(0, 0.05, (2000, 2))
    c = rng.uniform(-3, 3, (2000, 2))
    err = np.abs(dense_coverage(c, small, small[::-1], pct, 16)
                 - exact_coverage(c, small, small[::-1], pct))
    bound = riemann_error(c, small, small[::-1], pct, 16)
    assert (err / np.where(bound > 0, bound, np.inf)).max() > 0.5


@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    deg=st.floats(-90, 90), shear=st.floats(-0.8, 0.8), scale=st.floats(0.2, 0.45),
    tilt=st.floats(0, 85), sx=st.floats(0.05, 0.5), sy=st.floats(0.03, 0.3),
    px=st.floats(0.05, 1.0), py=st.floats(0.05, 1.0),
)
def test_analytic_kernel_vs_dense_truth_property(device, deg, shear, scale, tilt, sx, sy, px,
                                                 py):
    """Kernel analytic on random planes (rotation, shear, scale of the UVs,
    tilt of the geometry) and random brick parameters, against a dense
    (48 x 48 per texel) supersampled box filter: within the dense sum's own
    error per texel (``riemann_error``), and RMSE within 0.25/255 of the
    exact truth."""
    mesh = plane(rotation_uv(deg, scale, shear), tilt=tilt_matrix(tilt))
    params = make_params(aa="analytic", lighting="none", brick_size=(sx, sy),
                         brick_pct=(px, py))
    ids, _, got = bake_tile(device, mesh, params, 40)
    fp = texel_footprints(mesh, ids, params)
    dense = dense_coverage(fp["c"], fp["a"], fp["b"], params.brick_pct, 48)
    brick, mortar = np.array(params.brick_color), np.array(params.mortar_color)
    col = mortar + (brick - mortar) * dense[:, None]
    kern = got[fp["rows"], fp["cols"], :3]
    bound = riemann_error(fp["c"], fp["a"], fp["b"], params.brick_pct, 48)
    # + 1e-5: the kernel's float32 colour
    assert (np.abs(kern - col) <= bound[:, None] * np.abs(brick - mortar) + 1e-5).all()
    exact = truth_color(mesh, ids, params)[fp["rows"], fp["cols"]]
    assert np.sqrt(((kern - exact) ** 2).mean()) * 255 <= 0.25


def test_smooth_pulse_limits():
    """smooth (twin) at BrickPct 0 and 1 is all mortar / all brick whatever
    the filter width, and tends to the point sample as the width shrinks."""
    from baker.patterns.brick import coverage_smooth, pattern_mask

    rng = np.random.default_rng(4)
    c = rng.uniform(-5, 5, (500, 2))
    for w in (1e-9, 0.05, 0.3):
        a = np.tile([w, 0.0], (500, 1))
        b = np.tile([0.0, w], (500, 1))
        np.testing.assert_allclose(coverage_smooth(c, a, b, (0.0, 0.7)), 0.0, atol=1e-12)
        np.testing.assert_allclose(coverage_smooth(c, a, b, (0.6, 0.0)), 0.0, atol=1e-12)
        np.testing.assert_allclose(coverage_smooth(c, a, b, (1.0, 1.0)), 1.0, atol=1e-12)
    a, b = np.tile([1e-9, 0.0], (500, 1)), np.tile([0.0, 1e-9], (500, 1))
    np.testing.assert_allclose(coverage_smooth(c, a, b, PCT), pattern_mask(c, PCT), atol=1e-6)


@pytest.mark.parametrize("aa", ["analytic", "adaptive:3", "smooth"])
def test_aa_invariant_under_whole_period_translation(device, aa):
    """A mesh moved by whole pattern periods T = (k BrickSize.x, 2 m BrickSize.y,
    z), |T| ~ 1e7, bakes the same (the kernel works on per-triangle cell-local
    positions, footprints are translation-free): within 1e-4 in float32."""
    params = make_params(aa=aa, lighting="none")
    mesh = plane(rotation_uv(21, shear=0.3))
    k, m = 33_333_333, 33_333_333
    t = np.array([k * params.brick_size[0], 2 * m * params.brick_size[1], 5e6])
    moved = UVMesh(mesh.positions + t, mesh.normals, mesh.uvs, mesh.faces, mesh.vmapping, "t")
    _, _, a = bake_tile(device, mesh, params, 64)
    _, _, b = bake_tile(device, moved, params, 64)
    assert np.abs(a - b).max() <= 1e-4
    assert np.ptp(a[..., 0]) > 0.05  # the pattern is there


# ------------------------------------------------------ lit filtering ---
NEAR_LIGHT = (0.0, 0.0, -4.8)  # eye space: 0.2 above the plane z = 0 (modelview z - 5)


def turned_plane(tilt=None):
    """The test plane with its UVs rotated 30° (rotated footprints), turned
    `tilt` degrees out of xy if given; under NEAR_LIGHT the light changes
    fast across each footprint."""
    return plane(rotation_uv(30), tilt=None if tilt is None else tilt_matrix(tilt))


def centre_light_errors(device, mesh, params, res):
    """Kernel colour vs ground truth, and the colour the light taken at the
    texel centre alone would give (the albedo of the filtered weight times
    the light there: the covariance of albedo and light dropped), both as
    max code values over covered texels."""
    w = h = res
    ids = rasterize(device, mesh.uvs, mesh.faces, w, h)
    got = Shader(device, mesh, w, h, params, outputs=("color", "light")).tile(ids)
    unlit = Shader(device, mesh, w, h, dataclasses.replace(params, lighting="none"))
    albedo = unlit.tile(ids)["color"][..., :3]
    truth = truth_color(mesh, ids, params)
    m = ids > 0
    err = np.abs(got["color"][m][:, :3] - truth[m]).max() * 255
    centre = np.abs(albedo[m] * got["light"][m][:, None] - truth[m]).max() * 255
    return err, centre


@pytest.mark.parametrize("pattern, tilt, centre_min", [
    ("brick", None, 0.5), pytest.param("brick3d", 45, 0.2, marks=pytest.mark.slow)])
def test_lit_analytic_is_exact_for_vertex_light(device, pattern, tilt, centre_min):
    """Vertex light is affine over a footprint, so lit analytic (the filtered
    albedo times the centre light, plus (brick - mortar) grad L . M with M
    the first moment of the footprint's brick part) is the exact box filter
    of albedo x light: max <= 0.05 code values against the float64 truth
    (float32 kernels; the truth's own light quadrature, S = 8, is below 0.01
    here: S = 16 moves no texel by more).  The light at the centre alone is
    off by 0.65 (brick) and 0.23 (brick3d on the plane turned 45°) code
    values on the same texels: the test can fail."""
    params = make_params(pattern=pattern, aa="analytic", lighting="vertex",
                         light_position=NEAR_LIGHT)
    err, centre = centre_light_errors(device, turned_plane(tilt), params, 128)
    assert err <= 0.05, err
    assert centre > centre_min, centre


def test_lit_analytic_texel_light(device):
    """Texel light (Listing 6.1 per texel) is smooth, not affine: lit
    analytic takes it to second order over every lit footprint (its values
    at the centre and the four edge midpoints: Simpson's mean, and with the
    brick part's first and second moments where the pattern has an edge).
    With the light 0.4 above the plane at 128²: max <= 0.05 code values
    (0.014 measured, about the truth's own quadrature at S = 8), where the
    centre light alone is off by 0.66."""
    params = make_params(aa="analytic", lighting="texel", light_position=(0.0, 0.0, -4.6))
    err, centre = centre_light_errors(device, turned_plane(), params, 128)
    assert err <= 0.05, err
    assert centre > 0.5, centre


def test_lit_analytic_texel_light_on_the_sphere(device):
    """The bundled sphere (xatlas UVs) at 128², texel light, lit analytic
    against the lit truth (S = 16): max <= 0.12 code values (0.072
    measured, on the terminator, where the diffuse term's kink is filtered
    as a ramp), highlight and terminator included; the light at the texel
    centre alone is off by more than 1."""
    from baker.bake import bake
    from baker.bench.cases import error_stats, load_bench_mesh, mesh_dir

    md = load_bench_mesh("sphere", 128, mesh_dir())
    kw = dict(resolution=128, lighting="texel", aa="analytic", uv="keep")
    r = bake(md, outputs="color,light", **kw)
    unlit = bake(md, **{**kw, "lighting": "none"})
    truth = truth_color(r.uvmesh, r.ids, r.params, light_samples=16)
    m = r.ids > 0
    err = error_stats(r.color, truth, m)["max"]
    centre = error_stats(unlit.color[..., :3] * r.aovs["light"][..., None], truth, m)["max"]
    assert err <= 0.12, err
    assert centre > 1.0, centre


@pytest.mark.parametrize("lighting,light", [("vertex", NEAR_LIGHT),
                                            ("texel", (0.0, 0.0, -4.6))])
def test_lit_supersampling_converges_to_the_lit_truth(device, lighting, light):
    """ssaa:N lights each sample: vertex light with the light there (it is
    affine), texel light by the texel's second-order light model at the
    sample's point (adaptive's one sample on a texel the pattern is constant
    on takes the samples' mean light in closed form).  So ssaa:N converges
    to the lit truth (ssaa:12 within 1/4 of ssaa:3's RMSE), and adaptive:N
    stays ssaa:N's pixels (1e-6) under a near light."""
    mesh = turned_plane()
    kw = dict(lighting=lighting, light_position=light)
    rmse = {n: errors_vs_truth(device, mesh, make_params(aa=f"ssaa:{n}", **kw), 96)[1]
            for n in (3, 12)}
    assert rmse[12] < 0.25 * rmse[3], rmse
    _, ext, ss = bake_tile(device, mesh, make_params(aa="ssaa:4", margin=2, **kw), 96, margin=2)
    _, _, ad = bake_tile(device, mesh, make_params(aa="adaptive:4", margin=2, **kw), 96, margin=2)
    assert np.abs(ad[ext != 0] - ss[ext != 0]).max() <= 1e-6


@pytest.mark.parametrize("dim", [2, 3])
def test_moment_twin_matches_dense_supersampling(dim):
    """The first and second moments of a footprint's brick part (the lit
    filter's M, _pulse.moment2 / _pulse3.moment3, twins of pulse2_moment /
    pulse3_moment) against a 256 x 256 midpoint sum of s, t, s^2 and t^2
    times the weight, on random rotated, sheared, stretched footprints over
    several bricks: within 1e-3 (the sum's error: 1/256 per edge crossing,
    times |s| <= 1/2, over at most a few edges)."""
    from baker.patterns import _pulse, _pulse3
    from baker.patterns.brick import pattern_mask
    from baker.patterns.brick3d import brick3d_mask

    rng = np.random.default_rng(11)
    n_fp, n = 120, 256
    c = rng.uniform(-6, 6, (n_fp, dim))
    a = rng.uniform(-0.8, 0.8, (n_fp, dim))
    b = rng.uniform(-0.8, 0.8, (n_fp, dim))
    pct = (0.9, 0.85, 0.8)[:dim]
    m = (_pulse.moment2 if dim == 2 else _pulse3.moment3)(c, a, b, pct, 0.5)
    g = (np.arange(n) + 0.5) / n - 0.5
    s, t = (v.ravel() for v in np.meshgrid(g, g))
    for k in range(n_fp):
        q = c[k] + s[:, None] * a[k] + t[:, None] * b[k]
        w = pattern_mask(q, pct) if dim == 2 else brick3d_mask(q, pct)
        dense = np.array([(w * s).mean(), (w * t).mean(), (w * s * s).mean(), (w * t * t).mean()])
        np.testing.assert_allclose(m[k], dense, atol=1e-3)
    assert np.abs(m).max() > 0.05  # the moments are not all ~0


@pytest.mark.parametrize("dim", [2, 3])
def test_analytic_moment_twin_is_analytic_and_moment(dim):
    """pulse2/3_analytic_moment's twins (the lit filter's one clipping for
    the weight and the moments): the summed piece areas are analytic2/3's
    weight (both exact in float64: within 1e-9) and the moments moment2/3's,
    footprints over MOMENT_MAX_CELLS cells included (analytic's weight,
    moments 0)."""
    from baker.patterns import _pulse, _pulse3

    rng = np.random.default_rng(5)
    n_fp = 300
    c = rng.uniform(-6, 6, (n_fp, dim))
    scale = np.where(np.arange(n_fp) < 40, 12.0, 0.9)[:, None]  # the first 40: many cells
    a = rng.uniform(-1, 1, (n_fp, dim)) * scale
    b = rng.uniform(-1, 1, (n_fp, dim)) * scale
    pct = (0.9, 0.85, 0.8)[:dim]
    if dim == 2:
        w, m = _pulse.analytic_moment2(c, a, b, pct, 0.5)
        w_ref, m_ref = _pulse.analytic2(c, a, b, pct, 0.5), _pulse.moment2(c, a, b, pct, 0.5)
        taken = _pulse._moment_area2(c, a, b, pct, 0.5)[2]
    else:
        w, m = _pulse3.analytic_moment3(c, a, b, pct, 0.5)
        w_ref, m_ref = _pulse3.analytic3(c, a, b, pct, 0.5), _pulse3.moment3(c, a, b, pct, 0.5)
        taken = _pulse3._moment_area3(c, a, b, pct, 0.5)[2]
    np.testing.assert_allclose(w, w_ref, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(m, m_ref)
    assert (~taken).sum() >= 20 and (~taken[40:]).sum() == 0  # the fallback was taken
    assert np.abs(m[~taken]).max() == 0
    assert ((w > 0.05) & (w < 0.95)).mean() > 0.5  # partial footprints, not constants


def test_dark_footprints_are_dark_all_over():
    """dark_footprints (twin of shade.cl dark_texel) is a proof, not a
    guess: on random footprints in eye space (affine normal and position,
    the light anywhere), every one it calls dark has Listing 6.1's dot n . l
    <= 0 at each of 33 x 33 points over its square (corners and edges
    included: the dot is a quadratic, so those and the interior decide);
    and it is not vacuous: it calls dark at least half of the footprints
    whose dot is below -0.05 (normalized) at all those points."""
    from baker.reference.kernels import dark_footprints

    rng = np.random.default_rng(3)
    n = 4000
    en = rng.normal(size=(n, 3, 3))
    en /= np.linalg.norm(en, axis=2, keepdims=True)
    b = rng.dirichlet(np.ones(3), n)
    dbx, dby = (rng.normal(scale=0.05, size=(n, 3)) for _ in range(2))
    dbx -= dbx.mean(1, keepdims=True)  # barycentrics sum to 1: their steps to 0
    dby -= dby.mean(1, keepdims=True)
    ec = rng.normal(size=(n, 3)) + [0, 0, -5]
    es, et = (rng.normal(scale=0.05, size=(n, 3)) for _ in range(2))
    params = make_params(light_position=(0.0, 4.0, 4.0))
    dark = dark_footprints(b, dbx, dby, en, ec, es, et, params)
    g = np.linspace(-0.5, 0.5, 33)
    worst = np.full(n, -np.inf)
    for s in g:
        for t in g:
            nn = np.einsum("nk,nki->ni", b + s * dbx + t * dby, en)
            ll = np.asarray(params.light_position) - (ec + s * es + t * et)
            dot = np.einsum("ij,ij->i", nn, ll)
            dot /= np.linalg.norm(nn, axis=1) * np.linalg.norm(ll, axis=1)
            worst = np.maximum(worst, dot)
    assert (worst[dark] <= 0).all(), worst[dark].max()
    clearly = worst < -0.05
    assert clearly.sum() > 500
    assert dark[clearly].mean() > 0.5, dark[clearly].mean()


def test_lit_texel_light_dark_side_is_exactly_black(device):
    """Texel light, --aa analytic on the bench sphere lit from one side: the
    dark side (a good share of the sphere, where dark_texel skips the light
    model) is exactly 0, as its box filter is, and the lit side lit; the
    kernel matches its twin on every covered texel (2e-4,
    test_aa_kernel_matches_reference's rule), the twin taking the same
    decision in float64 (dark_footprints)."""
    from baker.bake import bake
    from baker.bench.cases import load_bench_mesh, mesh_dir

    md = load_bench_mesh("sphere", 96, mesh_dir())
    r = bake(md, resolution=96, uv="keep", lighting="none")
    params = make_params(aa="analytic", lighting="texel", light_position=(6.0, 0.0, -5.0),
                         margin=2)
    ids, ext, got = bake_tile(device, r.uvmesh, params, 96, margin=2)
    ref = shade_reference(r.uvmesh, ext, params)["color"]
    m = ids > 0
    black = (got[..., :3] == 0).all(-1) & m
    assert black.sum() > 0.25 * m.sum(), black.mean()
    err = np.abs(got[ext != 0][:, :3] - ref[ext != 0][:, :3]).max(axis=1)
    assert err.max() <= 2e-4, err.max()
    # the lit side is lit: the skip did not take it
    assert (got[m][:, :3].max(axis=1) > 0.05).mean() > 0.25
