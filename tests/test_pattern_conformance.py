"""One conformance suite for every registered pattern (baker.patterns.PATTERNS:
the package's and the tests' checker, tests/patterns/, which conftest.py
registers): a pattern is tested by being registered.

Each test takes the pattern from the registry and uses only its contract
(baker/patterns/__init__.py): the kernel against its NumPy twin in every AA
mode, the twin against its exact integral, adaptive:N against ssaa:N, a far
translation by whole periods, and the pattern transform.  Parameters are the
pattern's defaults; the geometry and a random pattern transform (rotation,
shear, scale) vary the footprints instead.  Tolerances are display values
(1/255 is one 8-bit code value); each has its reason beside it.
"""

import example_patterns
import numpy as np
import pytest
from conftest import assert_images_close
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_aa import bake_tile, plane, rotation_uv, tilt_matrix
from test_numerical import bake_translated
from test_shade import wavy_grid

from baker.errors import BakeInputError
from baker.params import make_params
from baker.patterns import PATTERNS
from baker.reference.kernels import shade_reference
from baker.reference.truth import texel_footprints
from baker.shade import Shader

# the registered patterns and the pattern files of examples/patterns/ (each
# with its NumPy twin: tests/example_patterns.py)
NAMES = example_patterns.suite_names()
get_pattern, value = example_patterns.get, example_patterns.value


def point_value(pattern, q, params):
    """The pattern's value at points q: its weight, or a colour-form
    pattern's colour (N, 3)."""
    if getattr(pattern, "colour_form", False):
        return pattern.colour(q, params)
    return pattern.point(q, params)


def changed(a, b):
    return (a != b).any(axis=1) if a.ndim == 2 else a != b


def aa_params(name, aa, **kw):
    """make_params for the pattern, skipping an AA mode it does not have
    (a pattern file without pattern_analytic refuses --aa analytic)."""
    try:
        return make_params(pattern=value(name), aa=aa, **kw)
    except BakeInputError as exc:
        if f"aa {aa}:" in str(exc):  # (the API's words: aa, not --aa)
            pytest.skip(str(exc))
        raise
# a pattern transform: rotation about z, translation (modeling -> pattern)
PATTERN_MATRIX = np.array([[0.8, -0.6, 0.0, 0.37], [0.6, 0.8, 0.0, -1.1],
                           [0.0, 0.0, 1.0, 0.25], [0.0, 0.0, 0.0, 1.0]])
AA_MODES = ["none", "smooth", "analytic", "ssaa:3", "adaptive:3"]
# float32 and float64 may decide a sample's side differently this close to
# an edge (pattern-space units: one cell is 1)
EDGE_EPS = 1e-5


def random_transform(rng) -> dict:
    """pattern_matrix (rotation, shear, offset) and pattern_scale: generic
    footprints of any orientation for any pattern, without its parameters."""
    th = rng.uniform(0, 2 * np.pi)
    rot = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rot @ np.array([[1, rng.uniform(-0.5, 0.5), 0], [0, 1, 0], [0, 0, 1]])
    m[:3, 3] = rng.uniform(-2, 2, 3)
    return dict(pattern_matrix=m.reshape(-1), pattern_scale=rng.uniform(0.7, 1.6))


def near_change(pattern, params, fp, n: int) -> np.ndarray:
    """(N,) bool per texel of fp (truth.texel_footprints): one of its n x n
    sample points (its centre for n = 1) has the pattern's point value
    change within EDGE_EPS along a pattern-space axis."""
    c, a, b = fp["c"], fp["a"], fp["b"]
    offs = (np.arange(n) + 0.5) / n - 0.5 if n > 1 else [0.0]
    near = np.zeros(len(c), bool)
    for t in offs:
        for s in offs:
            q = c + s * a + t * b
            v = point_value(pattern, q, params)
            for k in range(q.shape[1]):
                for d in (-EDGE_EPS, EDGE_EPS):
                    moved = q.copy()
                    moved[:, k] += d
                    near |= changed(point_value(pattern, moved, params), v)
    return near


# ------------------------------------------------------ kernel vs twin ---
@pytest.mark.parametrize("aa", AA_MODES)
@pytest.mark.parametrize("name", NAMES)
def test_kernel_matches_twin(device, name, aa):
    """Kernel (float32) vs the float64 twin, covered and gutter texels, on a
    displaced grid and a tilted plane, under random pattern transforms
    (rotated, sheared, scaled footprints), texel lighting.

    Tolerance 2e-4 (0.05 code values): float32 positions carry ~1e-7
    relative error; analytic divides integrals by the footprint's area
    (conditioning up to ~1e3), smooth's smoothstep has slope <= 1.5 / (half
    the footprint width).  Texels with a sample within EDGE_EPS of an edge
    are left out (at most 5 %: the test can still fail)."""
    pattern = get_pattern(name)
    rng = np.random.default_rng(5)
    meshes = [wavy_grid(rng, offset=rng.uniform(-3, 3, 2)),
              plane(rotation_uv(23, shear=0.3), tilt=tilt_matrix(62, 20))]
    for mesh in meshes:
        params = aa_params(name, aa, lighting="texel", margin=3, **random_transform(rng))
        _, ext, got = bake_tile(device, mesh, params, (64, 56), margin=3)
        ref = shade_reference(mesh, ext, params)["color"]
        m = ext != 0
        n = params.aa_samples if aa.startswith(("ssaa", "adaptive")) else 1
        near = near_change(pattern, params, texel_footprints(mesh, ext, params), n)
        err = np.abs(got[m] - ref[m]).max(axis=1)
        bad = (err > 2e-4) & ~near
        assert not bad.any(), f"{name} {aa}: {bad.sum()} texels off by up to {err[bad].max():.3g}"
        assert near.mean() < 0.05 and (ext < 0).any()
        assert np.ptp(ref[m][:, :3]) > 0.1  # the pattern is there


@pytest.mark.parametrize("name", NAMES)
def test_adaptive_equals_ssaa(device, name):
    """adaptive:N is ssaa:N: where the (twin's) edge test calls a footprint
    constant every sample equals the centre, elsewhere it runs the same
    N x N code: equal within float rounding (1e-6), and the test is not
    vacuous (over half of the texels skip the samples)."""
    pattern = get_pattern(name)
    mesh = plane(rotation_uv(17), tilt=tilt_matrix(55, 70))
    for n in (2, 5):
        p_ss = make_params(pattern=value(name), aa=f"ssaa:{n}", lighting="vertex", margin=2)
        p_ad = make_params(pattern=value(name), aa=f"adaptive:{n}", lighting="vertex", margin=2)
        _, ext, ss = bake_tile(device, mesh, p_ss, 128, margin=2)
        _, _, ad = bake_tile(device, mesh, p_ad, 128, margin=2)
        m = ext != 0
        fp = texel_footprints(mesh, ext, p_ss)
        assert (~pattern.may_cross(fp["c"], fp["a"], fp["b"], p_ss)).mean() > 0.5
        assert np.abs(ad[m] - ss[m]).max() <= 1e-6


# ------------------------------------------------- twin vs exact integral ---
def footprints(name, draw_c, draw_a, draw_b):
    """One pattern-space footprint (c, a, b), each (1, k), k the pattern's
    dimension, from hypothesis draws of three 3-vectors."""
    params = make_params(pattern=value(name))
    k = get_pattern(name).pattern_space(np.zeros((1, 3)), params).shape[1]
    jitter = np.array([0.00314159, 0.00271828, 0.00141421])[:k]  # off hypothesis' 0.0
    return (np.array([draw_c[:k]]) + jitter, np.array([draw_a[:k]]), np.array([draw_b[:k]]),
            params)


def well_conditioned(a, b) -> bool:
    """The footprint's area is at least 1e-3 of |a| |b| and 1e-4: thinner
    ones take a bounding box (analytic) or a sampled line (exact) by design."""
    area = np.sqrt(max(0.0, (a @ a.T)[0, 0] * (b @ b.T)[0, 0] - (a @ b.T)[0, 0] ** 2))
    return bool(area >= 1e-3 * np.linalg.norm(a) * np.linalg.norm(b) and area >= 1e-4)


vec = st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3)
centre = st.lists(st.floats(-50, 50), min_size=3, max_size=3)


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=60, deadline=None)
@given(c=centre, a=vec, b=vec)
def test_analytic_twin_is_the_exact_integral(name, c, a, b):
    """--aa analytic (twin) equals the pattern's exact integral within 1e-6
    on well-conditioned footprints.  1e-6, not float64's 1e-16: an edge
    within ~1e-7 of an axis makes a closed form divide by that component."""
    c, a, b, params = footprints(name, c, a, b)
    pattern = get_pattern(name)
    if getattr(pattern, "USER_FILE", False) and "analytic" not in pattern.has:
        pytest.skip("no pattern_analytic: --aa analytic is refused for it")
    assume(well_conditioned(a, b))
    got = pattern.analytic(c, a, b, params)
    np.testing.assert_allclose(got, pattern.exact(c, a, b, params), atol=1e-6)


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=40, deadline=None)
@given(c=centre, a=vec, b=vec)
def test_exact_is_additive_and_the_edge_test_conservative(name, c, a, b):
    """The exact integral is additive over the quarters of well-conditioned
    footprints (1e-9, its rounding); where the twin's edge test says
    "constant", 24 x 24 point samples all equal the centre's value (the test
    is exact, with a margin, so no tolerance)."""
    c, a, b, params = footprints(name, c, a, b)
    pattern = get_pattern(name)
    has_exact = not getattr(pattern, "USER_FILE", False) or "analytic" in pattern.has
    if has_exact and well_conditioned(a, b):
        whole = pattern.exact(c, a, b, params)
        quarters = [pattern.exact(c + s * a / 4 + t * b / 4, a / 2, b / 2, params)
                    for s in (-1, 1) for t in (-1, 1)]
        np.testing.assert_allclose(whole, np.mean(quarters, axis=0), atol=1e-9)
    if not pattern.may_cross(c, a, b, params)[0]:
        g = (np.arange(24) + 0.5) / 24 - 0.5
        q = (c + g[:, None, None] * a + g[None, :, None] * b).reshape(-1, c.shape[1])
        assert not changed(point_value(pattern, q, params),
                           point_value(pattern, c, params)[[0] * len(q)]).any()


# --------------------------------------------- translation and transform ---
@pytest.mark.parametrize("transform", [False, True])
@pytest.mark.parametrize("name", NAMES)
def test_far_translation_by_whole_periods(tmp_path, name, transform):
    """A mesh moved ~1e7 by whole periods of the pattern as it reads it
    (its ``period``; with a pattern transform M, T = M^-1 of those), the
    modelview compensating, bakes the same in float32: the host moves each
    triangle's pattern coordinates by whole periods in float64 (the image
    rule of conftest: 99.9 % of texels within 1/255)."""
    extra = dict(pattern=value(name))
    lin = np.eye(3)
    if transform:
        extra.update(pattern_matrix=PATTERN_MATRIX.reshape(-1), pattern_scale=1.7)
        lin = 1.7 * PATTERN_MATRIX[:3, :3]
    period = get_pattern(name).period(make_params(**extra))
    target = np.array([1.0e7, -0.6e7, 0.4e7])
    whole = np.where(period > 0, np.round(target / np.where(period > 0, period, 1)) * period,
                     target)
    t = np.linalg.solve(lin, whole)
    assert 1e6 < np.linalg.norm(t) < 2e7
    base, far = bake_translated(tmp_path, t, "texel", extra=extra)
    covered = base.mask > 0
    assert_images_close(f"translate_{name.replace('/', '_')}_{transform}", far.color[..., :3],
                        base.color[..., :3], valid=covered)
    assert np.ptp(base.color[covered][:, 1]) > 0.2  # the light varies: it is tested too


@pytest.mark.parametrize("name", NAMES)
def test_pattern_transform(device, name):
    """The pattern transform moves the pattern and nothing else: a
    translation by whole periods (pattern_matrix) bakes the same as none
    (within 2e-4, float32 rounding of other cell origins); a rotation and
    scale changes the colour (by > 0.1 somewhere) but not the light or
    position outputs (bit for bit)."""
    mesh = plane(rotation_uv(19, shear=0.2), tilt=tilt_matrix(40, 10))
    pattern = get_pattern(name)
    aa = ("adaptive:3" if getattr(pattern, "USER_FILE", False) and "analytic" not in pattern.has
          else "analytic")
    kw = dict(pattern=value(name), aa=aa, lighting="texel", margin=2)
    plain_p = make_params(**kw)
    shift = np.eye(4)
    shift[:3, 3] = 3 * pattern.period(plain_p)
    _, ext, plain = bake_tile(device, mesh, plain_p, 64, margin=2)
    _, _, moved = bake_tile(device, mesh, make_params(pattern_matrix=shift.reshape(-1), **kw),
                            64, margin=2)
    m = ext != 0
    assert np.abs(moved[m] - plain[m]).max() <= 2e-4
    turned_p = make_params(pattern_matrix=PATTERN_MATRIX.reshape(-1), pattern_scale=1.3, **kw)
    _, _, turned = bake_tile(device, mesh, turned_p, 64, margin=2)
    assert np.abs(turned[m] - plain[m]).max() > 0.1
    outs = ("light", "position")
    a = Shader(device, mesh, 64, 64, turned_p, outs).tile(ext)
    b = Shader(device, mesh, 64, 64, plain_p, outs).tile(ext)
    for k in outs:
        np.testing.assert_array_equal(a[k], b[k])


# ------------------------------------------------------------ registry ---
def test_register_refuses_a_taken_name_a_broken_module_and_new_parameters(tmp_path):
    """register() leaves the registry as it was when it refuses: a name
    already taken, a module lacking part of the contract, a source that is
    not beside the module, or (after the table is built) a parameter the
    table lacks; the registered checker bakes by name, its source resolved
    beside its module and its output key holding its parameters only."""
    import types

    from patterns import checker

    from baker.param_table import Param, number
    from baker.patterns import kernel_defines, register

    def clone(name, **changes):
        mod = types.ModuleType(name)
        mod.__dict__.update({k: v for k, v in vars(checker).items() if not k.startswith("__")})
        mod.__file__, mod.NAME = checker.__file__, name
        mod.__dict__.update(changes)
        return mod

    before = dict(PATTERNS)
    with pytest.raises(ValueError, match="'checker' is already registered"):
        register(clone("checker"))
    broken = clone("broken")
    del broken.exact
    with pytest.raises(TypeError, match="lacks exact"):
        register(broken)
    with pytest.raises(ValueError, match="does not exist"):
        register(clone("elsewhere", __file__=str(tmp_path / "elsewhere.py")))
    wide = Param("stripe_width", 0.25, number("stripe-width"), "width", type=float, vector=1)
    with pytest.raises(ValueError, match="stripe_width"):
        register(clone("stripes", PARAMS=checker.PARAMS + (wide,)))
    assert PATTERNS == before
    p = make_params(pattern="checker")
    assert kernel_defines(checker, p)["PATTERN_SOURCE"] == checker.__file__[:-3] + ".cl"
    key = p.output_key()
    assert "brick_size" in key and "brick_pct" not in key and key["pattern"] == "checker"
