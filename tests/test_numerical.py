"""Numerical behaviour (docs/numerical.md): large coordinates, --precision
fp64, degenerate cases, and hypothesis property tests against the reference.

Image comparisons use the project's one rule (tests/conftest.py): at least
99.9 % of the compared texels within 1/255 in every channel.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_images_close
from scripts_meshes import grid_faces

from baker import bake
from baker.gutter import gutter_ids
from baker.mesh import build_mesh, load_mesh
from baker.output import obj_text
from baker.params import make_params
from baker.raster import rasterize
from baker.reference import (
    barycentrics,
    fract,
    shade_reference,
)
from baker.shade import Shader
from baker.unwrap import UVMesh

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


def bake_translated(tmp_path, t, lighting, precision="fp32", res=160):
    """Bake the patch at the origin (arrays) and translated by t (through an
    OBJ file written with %.17g, read back by trimesh), the modelview
    compensating; return both colour images and the coverage."""
    pos, nrm, faces, uv = torus_patch()
    common = dict(resolution=res, margin=2, lighting=lighting, uv="keep",
                  precision=precision)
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
def _wavy(rng, n=10, offset=(0.0, 0.0)):
    t = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(t, t)
    pos = np.stack([x.ravel() + offset[0], y.ravel() + offset[1],
                    0.2 * rng.standard_normal(x.size)], 1)
    nrm = np.c_[0.3 * rng.standard_normal((x.size, 2)), np.ones(x.size)]
    uv = (np.stack([x.ravel(), y.ravel()], 1) + 1) * 0.45 + 0.05
    return UVMesh(pos, nrm, uv, grid_faces(n, n, False, False), np.arange(len(pos)), "test")


def kernel_and_reference(device, uvmesh, params, res=(64, 56), outputs=("light",)):
    w, h = res
    ids = rasterize(device, uvmesh.uvs, uvmesh.faces, w, h)
    ext = gutter_ids(ids, params.margin)
    got = Shader(device, uvmesh, w, h, params, outputs).tile(ext)
    ref = shade_reference(uvmesh, ext, params, outputs)
    return got, ref, ext


def edge_distance(pos_xy, params):
    px = pos_xy[:, 0] / params.brick_size[0]
    py = pos_xy[:, 1] / params.brick_size[1]
    px = np.where(fract(py * 0.5) > 0.5, px + 0.5, px)
    fx, fy = fract(px), fract(py)
    dx = np.minimum.reduce([fx, np.abs(fx - params.brick_pct[0]), 1 - fx])
    dy = np.minimum.reduce([fy, np.abs(fy - params.brick_pct[1]), 1 - fy])
    return np.minimum.reduce([dx, dy, np.abs(fract(py * 0.5) - 0.5) * 2])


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
    mesh = _wavy(rng, offset=(-1.3, 0.7))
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
        Shader(device, _wavy(np.random.default_rng(0)), 8, 8, params)
