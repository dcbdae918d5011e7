"""kernels/raster.cl against the NumPy reference rasterizer.

Coverage uses fixed-point vertices and exact integer edge functions in both,
so the comparison is exact (texel for texel, ties included), not approximate.
"""

import numpy as np
import pytest
from scripts_meshes import grid_faces, torus

from baker.io.mesh import build_mesh
from baker.raster import Rasterizer, rasterize
from baker.reference.kernels import raster_coverage_count, raster_reference
from baker.unwrap.atlas import unwrap


@pytest.fixture(scope="module")
def torus_atlas():
    pos, nrm, faces = torus(48, 24)
    mesh = build_mesh(pos, faces, nrm, source="torus")
    return unwrap(mesh, 257, 129, 4, 120.0, [])


def test_kernel_matches_reference_on_xatlas_atlas(device, torus_atlas):
    u = torus_atlas
    ids = rasterize(device, u.uvs, u.faces, 257, 129)
    ref = raster_reference(u.uvs, u.faces, 257, 129)
    assert ids.shape == (129, 257)
    assert (ids > 0).mean() > 0.1  # the atlas really covers the image
    np.testing.assert_array_equal(ids, ref)


def test_kernel_matches_reference_on_random_overlapping_triangles(device):
    rng = np.random.default_rng(1)
    uvs = rng.uniform(-0.1, 1.1, (300, 2))
    faces = rng.integers(0, 300, (100, 3))
    ids = rasterize(device, uvs, faces, 96, 80)
    np.testing.assert_array_equal(ids, raster_reference(uvs, faces, 96, 80))
    # overlaps resolve to the highest triangle index (deterministic)
    count = raster_coverage_count(uvs, faces, 96, 80)
    assert (count > 1).any()


def test_tie_rule_gives_each_texel_to_exactly_one_triangle(device):
    # vertices exactly on texel centres: every interior centre lies on edges
    # or vertices of the grid, the hardest case for a fill rule
    n, res = 8, 64
    t = (np.arange(n + 1) * 6 + 4.5) / res
    u, v = np.meshgrid(t, t)
    uvs = np.stack([u.ravel(), v.ravel()], 1)
    faces = grid_faces(n, n, False, False)
    count = raster_coverage_count(uvs, faces, res, res)
    lo, hi = 5, 4 + 6 * n  # texel indices strictly inside the grid's hull
    inner = count[res - hi : res - lo, lo:hi]
    assert inner.min() == 1 and inner.max() == 1
    ids = rasterize(device, uvs, faces, res, res)
    assert (ids[res - hi : res - lo, lo:hi] > 0).all()
    np.testing.assert_array_equal(ids, raster_reference(uvs, faces, res, res))


def test_tiles_stitch_to_the_full_image(device, torus_atlas):
    u = torus_atlas
    r = Rasterizer(device, u.uvs, u.faces, 257, 129)
    full = r.tile()
    stitched = np.zeros_like(full)
    for r0 in range(0, 129, 50):
        for x0 in range(0, 257, 70):
            th, tw = min(50, 129 - r0), min(70, 257 - x0)
            stitched[r0 : r0 + th, x0 : x0 + tw] = r.tile(x0, r0, tw, th)
    np.testing.assert_array_equal(stitched, full)


def test_clockwise_uv_triangles_are_covered(device):
    uvs = np.array([[0.1, 0.1], [0.1, 0.9], [0.9, 0.1]])  # clockwise
    faces = np.array([[0, 1, 2]])
    ids = rasterize(device, uvs, faces, 32, 32)
    assert (ids == 1).sum() > 200
    np.testing.assert_array_equal(ids, raster_reference(uvs, faces, 32, 32))


@pytest.mark.parametrize("n", [1, 63, 64, 65, 127])
def test_any_triangle_count_rasterizes_in_padded_groups(device, n):
    # the launch is padded to whole groups of GROUP_1D (one compiled
    # work-group function for every mesh): the items past the count must
    # leave the image alone, on either side of a group's edge
    from baker.device import GROUP_1D, grid_1d

    (size,), (local,) = grid_1d(n)
    assert local == GROUP_1D and size % GROUP_1D == 0 and n <= size < n + GROUP_1D
    rng = np.random.default_rng(n)
    uvs = rng.uniform(0.0, 1.0, (3 * n, 2))
    faces = np.arange(3 * n).reshape(n, 3)
    np.testing.assert_array_equal(rasterize(device, uvs, faces, 40, 24),
                                  raster_reference(uvs, faces, 40, 24))
