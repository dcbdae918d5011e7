"""kernels/brick.cl (shade, vertex_light) against the float64 NumPy reference.

Tolerance: the kernel runs in float32.  Away from pattern edges its colour
differs from float64 by rounding only: positions carry ~1e-7 relative error,
and pow(x, 16) magnifies the relative error of the specular term 16-fold,
so 2e-5 absolute in colour is a safe bound (it is ~200x tighter than one
8-bit code value) and anything wrong in the formulas fails it by far.  The
brick/mortar decision may flip only where the float64 position lies within
1e-5 (in pattern-cell units) of a brick edge, where float32 cannot decide.
"""

import numpy as np
import pytest
from scripts_meshes import grid_faces

from baker.params import make_params
from baker.raster import rasterize
from baker.reference.book import edge_distance
from baker.reference.gutter import gutter_ids
from baker.reference.kernels import barycentrics, shade_reference, vertex_light_reference
from baker.shade import Shader, light_vector
from baker.unwrap.atlas import UVMesh

COLOR_TOL = 2e-5
EDGE_EPS = 1e-5


def wavy_grid(rng, n=10, offset=(0.0, 0.0)):
    """A displaced n x n grid with jittered normals and an affine UV layout."""
    t = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(t, t)
    pos = np.stack([x.ravel() + offset[0], y.ravel() + offset[1],
                    0.2 * rng.standard_normal(x.size)], 1)
    nrm = np.c_[0.3 * rng.standard_normal((x.size, 2)), np.ones(x.size)]
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    uv = (np.stack([x.ravel(), y.ravel()], 1) + 1) * 0.45 + 0.05
    faces = grid_faces(n, n, False, False)
    return UVMesh(pos, nrm, uv, faces, np.arange(len(pos)), "test")


def compare(device, uvmesh, params, res=(96, 80), outputs=("light", "position", "normal")):
    w, h = res
    ids = rasterize(device, uvmesh.uvs, uvmesh.faces, w, h)
    ext = gutter_ids(ids, params.margin)
    got = Shader(device, uvmesh, w, h, params, outputs).tile(ext)
    ref = shade_reference(uvmesh, ext, params, outputs)
    m = ext != 0
    rows, cols = np.nonzero(m)
    tri = np.abs(ext[m]) - 1
    b = barycentrics(uvmesh.uvs, uvmesh.faces, tri, cols + 0.5, h - rows - 0.5, w, h)
    pos = np.einsum("nk,nki->ni", b, uvmesh.positions[uvmesh.faces[tri]])
    near_edge = edge_distance(pos[:, :2], params) < EDGE_EPS
    err = np.abs(got["color"][m] - ref["color"][m]).max(axis=1)
    bad = (err > COLOR_TOL) & ~near_edge
    assert not bad.any(), f"{bad.sum()} texels off by up to {err[bad].max():.3g}"
    assert near_edge.mean() < 0.01
    if "light" in outputs:
        np.testing.assert_allclose(got["light"][m], ref["light"][m], atol=COLOR_TOL)
    if "position" in outputs:
        np.testing.assert_allclose(got["position"][m], ref["position"][m], atol=1e-5)
    if "normal" in outputs:
        np.testing.assert_allclose(got["normal"][m], ref["normal"][m], atol=1e-5)
    return got, ref, ext


@pytest.mark.parametrize("lighting", ["vertex", "texel", "none"])
def test_shade_matches_reference_random_inputs(device, lighting):
    rng = np.random.default_rng({"vertex": 1, "texel": 2, "none": 3}[lighting])
    for _trial in range(3):
        params = make_params(
            lighting=lighting,
            brick_size=rng.uniform(0.05, 0.5, 2),
            brick_pct=rng.uniform(0.5, 0.95, 2),
            brick_color=rng.uniform(0, 1, 3),
            mortar_color=rng.uniform(0, 1, 3),
            light_position=rng.uniform(-3, 3, 3) + [0, 0, 4],
            specular=rng.uniform(0, 1),
            shininess=rng.uniform(1, 64),
            margin=4,
        )
        # negative coordinates and an offset grid exercise fract() below zero
        compare(device, wavy_grid(rng, offset=rng.uniform(-3, 3, 2)), params)


@pytest.mark.parametrize("lighting", ["vertex", "texel", "none"])
def test_vector_path_matches_reference(device, lighting):
    """Colour only: kernels/shade.cl's vector path (SHADE_W texels a
    work-item; the AOV outputs above take the scalar one), same tolerance."""
    rng = np.random.default_rng({"vertex": 21, "texel": 22, "none": 23}[lighting])
    params = make_params(lighting=lighting, brick_size=rng.uniform(0.05, 0.5, 2),
                         light_position=rng.uniform(-3, 3, 3) + [0, 0, 4], margin=4)
    mesh = wavy_grid(rng, offset=rng.uniform(-3, 3, 2))
    assert Shader(device, mesh, 8, 8, params, ()).shade_w > 1
    compare(device, mesh, params, res=(101, 77), outputs=())


@pytest.mark.parametrize("aa", ["none", "analytic", "adaptive"])
@pytest.mark.parametrize("lighting", ["vertex", "texel", "none"])
def test_vector_path_bits_equal_scalar_path(device, monkeypatch, lighting, aa):
    """The vector path gives the scalar path's bits: the same operations lane
    by lane.  101 texels a row: runs cut by the tile's edge; runs over
    several triangles, gutter and empty texels mixed, with small bricks so
    that analytic lanes meet edges."""
    import baker.shade as shade

    rng = np.random.default_rng(31)
    mesh = wavy_grid(rng, n=12, offset=(-0.7, 1.3))
    params = make_params(lighting=lighting, aa=aa, brick_size=(0.07, 0.03), margin=3)
    w, h = 101, 77
    ext = gutter_ids(rasterize(device, mesh.uvs, mesh.faces, w, h), params.margin)
    vector = Shader(device, mesh, w, h, params, ())
    monkeypatch.setattr(shade, "SHADE_VECTOR_WIDTH", 1)
    scalar = Shader(device, mesh, w, h, params, ())
    assert vector.shade_w > 1 and scalar.shade_w == 1
    np.testing.assert_array_equal(vector.tile(ext)["color"], scalar.tile(ext)["color"])


@pytest.mark.parametrize("lighting", ["vertex", "texel"])
def test_shade_without_specular_variant(device, lighting):
    """specular 0 builds the NO_SPECULAR variant, which matches the reference
    and has no specular code at all: a specular contribution handed to its
    kernel anyway changes no pixel, while the full variant's pixels do change
    with it (so this fails if the variant is not built)."""
    rng = np.random.default_rng(7)
    mesh = wavy_grid(rng)
    params = make_params(lighting=lighting, specular=0.0)
    got, ref, ext = compare(device, mesh, params)
    w, h = 96, 80
    shader = Shader(device, mesh, w, h, params)
    assert shader.defines.get("NO_SPECULAR")
    plain = shader.tile(ext)["color"].copy()
    lit = make_params(lighting=lighting, specular=0.5)
    # the light vector the kernel reads, now with SpecularContribution 0.5
    # (vertex lighting evaluated its light at construction: for it, the check
    # that counts is the NO_SPECULAR define above)
    cl = device.cl
    hacked = light_vector(lit, shader.real)
    shader.l_buf = cl.Buffer(device.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                             hostbuf=hacked)
    np.testing.assert_array_equal(shader.tile(ext)["color"], plain)
    full = Shader(device, mesh, w, h, lit).tile(ext)["color"]
    assert np.abs(full - plain).max() > 1e-3


def test_texels_exactly_on_edges_and_row_boundaries(device):
    """Texel centres land exactly (in binary) on brick edges, mortar edges and
    row boundaries, at negative and positive coordinates: float32 and float64
    compute the same exact values there, so the kernel must equal the
    reference on every texel with no edge exclusion."""
    params = make_params(lighting="none", brick_size=(0.25, 0.125), brick_pct=(0.75, 0.5),
                         margin=0)
    # plane x, y in [-2, 2]; 128 texels across -> texel centres at multiples of 1/32
    # (+1/64), uv chosen so centres hit x = k/32 exactly: shift by half a texel
    n = 4
    t = np.linspace(-2, 2, n + 1)
    x, y = np.meshgrid(t, t)
    pos = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    res = 128
    # centre of texel i is at x = -2 + (i + 0.5) * 4/res - 2/res = -2 + i/32
    uv = (np.stack([x.ravel(), y.ravel()], 1) + 2 + 2 / res) / 4
    mesh = UVMesh(pos, np.tile([0, 0, 1.0], (len(pos), 1)), uv, grid_faces(n, n, False, False),
                  np.arange(len(pos)), "test")
    from baker.device import get_device

    ids = rasterize(device, mesh.uvs, mesh.faces, res, res)
    got = Shader(get_device(), mesh, res, res, params, ()).tile(ids)
    ref = shade_reference(mesh, ids, params)
    m = ids > 0
    assert m.sum() > 120 * 120
    # every brick/mortar decision identical: colours agree to float32 rounding of
    # mix() (a flipped decision would differ by >= 0.01 with these colours)
    np.testing.assert_allclose(got["color"][m], ref["color"][m], atol=1e-6, rtol=0)
    mask = np.isclose(ref["color"][m][:, 1], params.brick_color[1])
    assert 0.2 < mask.mean() < 0.8  # both bricks and mortar were exercised


def test_vertex_light_kernel_matches_reference(device):
    rng = np.random.default_rng(5)
    params = make_params(lighting="vertex")
    pos = rng.uniform(-2, 2, (500, 3))
    nrm = rng.standard_normal((500, 3))
    # awkward vertices: at the light (eye (0,0,4) = model (0,0,9)), a zero normal,
    # the eye itself (model (0,0,5))
    pos[0] = (0, 0, 9)
    nrm[1] = 0
    pos[2] = (0, 0, 5)
    uvm = UVMesh(pos, nrm, np.zeros((500, 2)), np.zeros((0, 3), np.int64), np.arange(500), "t")
    shader = Shader(device, uvm, 4, 4, params)
    got = shader.vertex_light(pos, nrm)
    ref = vertex_light_reference(pos, nrm, params)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, ref, atol=COLOR_TOL)
    assert got[0] == 0 and got[1] == 0  # no direction to the light / no normal: no light


def _spec_power(device, params, x):
    """spec_pow of x (float32) in the build that params select."""
    from baker.shade import shade_defines

    cl = device.cl
    mf = cl.mem_flags
    defines = shade_defines(params, ())
    k = device.kernel("shade.cl", "spec_power", defines)
    x = np.ascontiguousarray(x, np.float32)
    y = np.empty_like(x)
    x_buf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=x)
    l_buf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR,
                      hostbuf=light_vector(params, np.float32))
    y_buf = cl.Buffer(device.context, mf.WRITE_ONLY, y.nbytes)
    k(device.queue, (x.size,), None, x_buf, np.int32(x.size), l_buf, y_buf)
    cl.enqueue_copy(device.queue, y, y_buf)
    return y, defines


@pytest.mark.parametrize("n", [16, 1, 2, 5, 7, 13])
def test_whole_shininess_is_squarings_within_the_bound(device, n):
    """A whole shininess n <= 16 builds -DSPEC_POW_N: x^n by squarings, not
    pow (kernels/baker.h spec_pow), against float64 x**n.  The chain's n - 1
    products each round once: in double (a device with fp64) that is n 2^-53
    relative, then one rounding to float, 2^-24 relative (2^-150 absolute
    where the result is subnormal); in float (no fp64) (n - 1) 2^-24
    (1 + 2^-24)^n relative plus n 2^-149 absolute.  A wrong chain (one
    squaring too few or too many, a lost odd factor) is off by a factor x,
    far more than either bound."""
    from baker.shade import spec_pow_n

    rng = np.random.default_rng(n)
    # dense near 1 (the highlight), spread over (0, 1) on a log scale, and a
    # few exact values
    x = np.concatenate([1 - rng.uniform(0, 0.05, 200_000), 2.0 ** -rng.uniform(0, 12, 200_000),
                        [1.0, 0.5, 2.0 ** -10, 2.0 ** -100, np.nextafter(1, 0)]])
    x = x.astype(np.float32)
    params = make_params(lighting="texel", shininess=float(n))
    assert spec_pow_n(params.shininess) == n
    y, defines = _spec_power(device, params, x)
    assert defines["SPEC_POW_N"] == n
    exact = x.astype(np.float64) ** n
    u = 2.0 ** -24
    if device.has_fp64:
        bound = (u + n * 2.0 ** -53) * exact + 2.0 ** -150
    else:
        bound = (n - 1) * u * (1 + u) ** n * exact + n * 2.0 ** -149
    err = np.abs(y - exact)
    assert (err <= bound).all(), f"max excess {np.max(err - bound):.3g}"
    if n > 1:
        assert err.max() > 0  # not vacuous: the results are rounded


@pytest.mark.parametrize("shininess", [40.0, 16.5, 0.0])
def test_other_shininess_keeps_pow(device, shininess):
    """Exponents outside the whole [1, 16] keep pow (no SPEC_POW_N): within
    OpenCL's 16 ulp of float64 x**s."""
    x = np.linspace(0.01, 1, 10_001).astype(np.float32)
    params = make_params(lighting="texel", shininess=shininess)
    y, defines = _spec_power(device, params, x)
    assert "SPEC_POW_N" not in defines
    exact = x.astype(np.float64) ** shininess
    np.testing.assert_allclose(y, exact, rtol=16 * 2.0 ** -23, atol=2.0 ** -149)


def test_inline_builtins_are_the_librarys(device):
    """The kernels' inline select/fmax/fmin/fabs/isfinite/floor/rsqrt/any/
    mix (kernels/shade.cl's vector path, baker.h's floor1 ... clamp1, the
    brick's mix_v) replace PoCL's calls: they must be the same functions,
    bit for bit, on every pair of special values (signed zeros, ties, NaN,
    infinities, subnormals, integers at 2^23 and 2^24, halves) and on
    random ones; kernel builtins_check xors our bits with the library's."""
    from baker.shade import shade_defines

    special = np.array([0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1.5, -2.5, 0.49999997, 2.0 ** 23,
                        -(2.0 ** 23) - 1, 2.0 ** 24 + 2, 1e9, -1e-30, 1e-45, -1e-40,
                        3.4e38, -3.4e38, np.inf, -np.inf, np.nan, 0.3, -0.7, 7.25],
                       np.float32)
    a, b = (g.ravel() for g in np.meshgrid(special, special))
    rng = np.random.default_rng(41)
    a = np.concatenate([a, rng.standard_normal(4000).astype(np.float32) * 10])
    b = np.concatenate([b, rng.standard_normal(4000).astype(np.float32) * 10])
    params = make_params(lighting="texel", aa="analytic")
    defines = shade_defines(params, ())
    w = defines["SHADE_W"]
    n = -(-a.size // w) * w
    a, b = (np.resize(v, n).astype(np.float32) for v in (a, b))
    cl = device.cl
    mf = cl.mem_flags
    bufs = [cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=v) for v in (a, b)]
    checks = 15
    out = np.full((checks, n), -1, np.int32)
    out_buf = cl.Buffer(device.context, mf.WRITE_ONLY, out.nbytes)
    k = device.kernel("shade.cl", "builtins_check", defines)
    k(device.queue, (n // w,), None, *bufs, np.int32(n), out_buf)
    cl.enqueue_copy(device.queue, out, out_buf)
    names = ["vmax", "vmin", "vabs", "vfinite", "vfloor", "vrsqrt", "VSEL", "mix_v", "vany",
             "fmin1", "fmax1", "fabs1", "floor1", "clamp1", "fract1"]
    bad = {names[c]: int((out[c] != 0).sum()) for c in range(checks) if (out[c] != 0).any()}
    assert not bad, f"differ from the library on {bad} of {n} pairs"


@pytest.mark.parametrize("lighting", ["vertex", "texel"])
def test_without_clang_builtins_same_bits(device, monkeypatch, lighting):
    """A compiler without clang's element-wise and vector builtins gets the
    OpenCL builtins instead (kernels/baker.h BAKER_CLANG_BUILTINS): the same
    bits, vector and one-texel paths, here forced by -DBAKER_NO_CLANG_BUILTINS
    (analytic AA: the brick integrals' floor1 and fabs1 too)."""
    import baker.shade as shade

    rng = np.random.default_rng(51)
    mesh = wavy_grid(rng, n=12, offset=(-0.7, 1.3))
    params = make_params(lighting=lighting, aa="analytic", brick_size=(0.07, 0.03), margin=3)
    w, h = 101, 77
    ext = gutter_ids(rasterize(device, mesh.uvs, mesh.faces, w, h), params.margin)
    plain = Shader(device, mesh, w, h, params, ())
    real_defines = shade.shade_defines
    monkeypatch.setattr(shade, "shade_defines",
                        lambda *a: {**real_defines(*a), "BAKER_NO_CLANG_BUILTINS": True})
    fallback = Shader(device, mesh, w, h, params, ())
    assert fallback.defines["BAKER_NO_CLANG_BUILTINS"] and fallback.shade_w == plain.shade_w > 1
    np.testing.assert_array_equal(fallback.tile(ext)["color"], plain.tile(ext)["color"])


@pytest.mark.parametrize(("lighting", "aa", "precision"),
                         [("texel", "analytic", "fp32"), ("vertex", "ssaa:2", "fp32"),
                          ("none", "adaptive:2", "fp32"), ("texel", "none", "fp32"),
                          ("texel", "adaptive:2", "fp64")])
def test_block_colour_and_aov_only_outputs_equal_one_launch(device, lighting, aa, precision):
    """A band shaded as bands.py shades it with extra outputs: its colour a
    block of rows at a time (aov_rows, the outputs' buffers a block's size)
    and the outputs by the AOV_ONLY variant a block at a time (aov_block),
    gives the bits of one launch over the band, which computes them all
    (the lit filters' light, LIT_FILTER, and the plain one)."""
    rng = np.random.default_rng(41)
    mesh = wavy_grid(rng, n=12, offset=(-0.7, 1.3))
    if precision == "fp64" and not device.has_fp64:
        pytest.skip("no double support on this device")
    params = make_params(lighting=lighting, aa=aa, precision=precision,
                         brick_size=(0.07, 0.03), margin=3)
    w, h, rows = 101, 77, 16  # a last block of 13 rows
    ext = gutter_ids(rasterize(device, mesh.uvs, mesh.faces, w, h), params.margin)
    outputs = ("light", "position", "normal")
    whole = Shader(device, mesh, w, h, params, outputs).tile(ext, 0, 5, fill=True)
    blocks = Shader(device, mesh, w, h, params, outputs)
    color = blocks.tile(ext, 0, 5, fill=True, aov_rows=rows)
    assert set(color) == {"color"}
    np.testing.assert_array_equal(color["color"], whole["color"])
    for a in range(0, h, rows):
        got = blocks.aov_block(ext[a : a + rows], 5 + a)
        assert set(got) == set(outputs)
        for k in outputs:
            np.testing.assert_array_equal(got[k], whole[k][a : a + rows], err_msg=k)
