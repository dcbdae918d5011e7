"""baker/texel.py, the texel conventions that both the kernels' host side and
their NumPy reference stand on: vertex snapping to 1/SUBPIXEL of a texel, the
counter-clockwise order, and each triangle's texel bounds, each checked
against a brute-force evaluation of its definition."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from baker.texel import SUBPIXEL, fixed_triangles, texel_coords, triangle_texel_bounds

# UVs beyond [0, 1] too: charts off the texture (and negative coordinates,
# where floor division and truncation differ) are snapped and bounded alike
coords = st.floats(-1.5, 2.5, allow_nan=False, width=64)
sizes = st.integers(1, 96)


@st.composite
def uv_triangles(draw, max_faces=6):
    """(uvs (3F, 2), faces (F, 3), width, height): F independent triangles."""
    f = draw(st.integers(1, max_faces))
    uvs = draw(arrays(np.float64, (3 * f, 2), elements=coords))
    return uvs, np.arange(3 * f).reshape(f, 3), draw(sizes), draw(sizes)


def _edge(ax, ay, bx, by, px, py):
    """Integer edge function of a -> b at p (> 0: p left of the edge)."""
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax)


@settings(max_examples=200, deadline=None)
@given(uv_triangles())
def test_snapping_rounds_to_the_nearest_subpixel(tri):
    """Every snapped vertex is the multiple of 1/SUBPIXEL of a texel nearest
    the exact texel coordinate (within half a step; floor or truncation is up
    to a whole step off), and the triangles keep their vertices: the same
    snapped points, vertex 0 first, at most 1 and 2 swapped."""
    uvs, faces, w, h = tri
    fx = fixed_triangles(uvs, faces, w, h)
    assert fx.dtype == np.int64 and fx.shape == (len(faces), 6)
    exact = texel_coords(uvs, w, h)[faces] * SUBPIXEL  # (F, 3, 2) in subpixels
    got = fx.reshape(-1, 3, 2)

    def nearest(snapped):  # (F,): every vertex within half a step of its own
        return (np.abs(snapped - exact) <= 0.5 + 1e-9).all(axis=(1, 2))

    assert (nearest(got) | nearest(got[:, [0, 2, 1]])).all()


def test_snapping_of_known_values():
    """Hand values: u*W*SUBPIXEL rounded, halves to even (NumPy's rint, the
    kernel's convert_int_rte), negatives symmetric."""
    w = h = 1
    s = SUBPIXEL
    uvs = np.array([[0.3 / s, 0.7 / s], [-0.3 / s, -0.7 / s], [2.5 / s, -2.5 / s]])
    fx = fixed_triangles(uvs, np.array([[0, 1, 2]]), w, h)
    pts = {tuple(p) for p in fx.reshape(3, 2)}
    assert pts == {(0, 1), (0, -1), (2, -2)}


@settings(max_examples=200, deadline=None)
@given(uv_triangles())
def test_triangles_come_out_counter_clockwise(tri):
    """Signed area >= 0 for every snapped triangle (mirrored UV charts are
    clockwise before), and a triangle already counter-clockwise keeps its order."""
    uvs, faces, w, h = tri
    fx = fixed_triangles(uvs, faces, w, h)
    x0, y0, x1, y1, x2, y2 = fx.T
    assert (_edge(x0, y0, x1, y1, x2, y2) >= 0).all()
    plain = np.rint(texel_coords(uvs, w, h) * SUBPIXEL).astype(np.int64)[faces].reshape(-1, 6)
    ccw = _edge(*plain.T) >= 0
    np.testing.assert_array_equal(fx[ccw], plain[ccw])


def _check_bounds(fx):
    """Brute force over a window of texels wider than each triangle."""
    bounds = triangle_texel_bounds(fx)
    s, half = SUBPIXEL, SUBPIXEL // 2
    for t, (i_lo, i_hi, j_lo, j_hi) in zip(fx, bounds, strict=True):
        x, y = t[0::2], t[1::2]
        ii = np.arange(x.min() // s - 2, x.max() // s + 3)
        jj = np.arange(y.min() // s - 2, y.max() // s + 3)
        cx, cy = ii * s + half, jj * s + half
        in_x = (cx >= x.min()) & (cx <= x.max())
        in_y = (cy >= y.min()) & (cy <= y.max())
        np.testing.assert_array_equal(in_x, (ii >= i_lo) & (ii <= i_hi))
        np.testing.assert_array_equal(in_y, (jj >= j_lo) & (jj <= j_hi))
        if _edge(*t) == 0:
            continue  # no area: covers nothing
        px, py = np.meshgrid(cx, cy, indexing="ij")
        inside = ((_edge(x[0], y[0], x[1], y[1], px, py) >= 0)
                  & (_edge(x[1], y[1], x[2], y[2], px, py) >= 0)
                  & (_edge(x[2], y[2], x[0], y[0], px, py) >= 0))
        ci, cj = np.nonzero(inside)
        assert ((ii[ci] >= i_lo) & (ii[ci] <= i_hi)).all()
        assert ((jj[cj] >= j_lo) & (jj[cj] <= j_hi)).all()


@settings(max_examples=200, deadline=None)
@given(uv_triangles())
def test_texel_bounds_are_the_centres_in_the_bounding_box(tri):
    """The centres ((i + 1/2), (j + 1/2)) * SUBPIXEL inside a snapped
    triangle (edges included, so any tie rule's texels) all lie within its
    bounds, and the bounds are exactly the centres inside its bounding box
    (no texel outside it is visited, none inside it is missed)."""
    uvs, faces, w, h = tri
    _check_bounds(fixed_triangles(uvs, faces, w, h))


# snapped coordinates at and one or two subpixels either side of a texel
# centre or a texel edge, where an off-by-one in the bounds shows
_near_centres = st.builds(lambda k, at, d: k * SUBPIXEL + at + d, st.integers(-4, 4),
                          st.sampled_from([0, SUBPIXEL // 2]), st.integers(-2, 2))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.lists(_near_centres, min_size=6, max_size=6), min_size=1, max_size=6))
def test_texel_bounds_where_vertices_touch_centres(rows):
    """The same, for fixed-point triangles whose vertices sit on, or a
    subpixel or two from, texel centres and edges (hit rarely by random UVs)."""
    _check_bounds(np.array(rows, dtype=np.int64))


def test_texel_bounds_of_known_triangles():
    """A triangle over texel centres (0.5, 0.5) .. (2.5, 1.5): bounds 0..2 x
    0..1; one between centres in x: empty there (lo > hi); a vertex on a centre counts."""
    s, half = SUBPIXEL, SUBPIXEL // 2
    fx = np.array([
        [0, 0, 3 * s, 0, 0, 2 * s],  # covers centres i 0..2, j 0..1
        [s - half + 1, 1, s + half - 1, 1, s, s - 1],  # between centres in x
        [half, half, half + s, half, half, half + s],  # vertices on centres
        [-3 * s, -s, -s, -s, -2 * s, 0],  # off the texture, negative
    ], dtype=np.int64)
    np.testing.assert_array_equal(triangle_texel_bounds(fx), [
        [0, 2, 0, 1],
        [1, 0, 0, 0],
        [0, 1, 0, 1],
        [-3, -2, -1, -1],
    ])
