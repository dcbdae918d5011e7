"""The shade kernel's per-triangle records (baker/shade.py triangle_setup)
do not depend on how they are made: in blocks on threads or in one pass,
straight into float32 or in float64 then cast, with the pattern fields
copied from the modeling ones or computed."""

from __future__ import annotations

import os
from types import SimpleNamespace

import numpy as np
import pytest

from baker import shade
from baker.abi import TRI_OFFSETS
from baker.io.mesh import load_mesh
from baker.params import make_params

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def torus():
    m = load_mesh(os.path.join(ROOT, "meshes", "torus.obj"))
    rng = np.random.default_rng(2)
    uvs = rng.random((m.positions.shape[0], 2))  # any UVs: the records are per triangle
    return SimpleNamespace(positions=m.positions, normals=m.normals, uvs=uvs, faces=m.faces)


@pytest.mark.parametrize("extra", [{}, {"pattern_scale": 2.5}, {"lighting": "none"}])
def test_blocks_and_dtypes_give_the_same_bytes(torus, monkeypatch, extra):
    p = make_params(resolution=256, **{"lighting": "vertex", **extra})
    vi = None if p.lighting == "none" else np.linspace(0.1, 0.9, torus.positions.shape[0])
    whole, anchor = shade.triangle_setup(torus, 256, 256, p, vi)
    monkeypatch.setattr(shade, "SETUP_BLOCK", 1000)  # ten blocks on threads
    blocks, anchor_b = shade.triangle_setup(torus, 256, 256, p, vi)
    assert np.array_equal(blocks, whole) and np.array_equal(anchor_b, anchor)
    single, _ = shade.triangle_setup(torus, 256, 256, p, vi, np.float32)
    assert single.dtype == np.float32
    assert np.array_equal(single, whole.astype(np.float32))


def test_pattern_fields_follow_the_transform(torus):
    """For the identity the pattern fields are the modeling ones; a scaled
    pattern scales the footprint edges."""
    tri, _ = shade.triangle_setup(torus, 256, 256, make_params(resolution=256), None)
    scaled, _ = shade.triangle_setup(torus, 256, 256,
                                     make_params(resolution=256, pattern_scale=2.0), None)

    def field(t, name):
        return t[:, TRI_OFFSETS[name]:TRI_OFFSETS[name] + 3]

    for pattern, model in (("P0", "Q0"), ("PI", "QI"), ("PJ", "QJ")):
        assert np.array_equal(field(tri, pattern), field(tri, model))
    np.testing.assert_allclose(field(scaled, "PI"), 2.0 * field(tri, "QI"), rtol=1e-12,
                               atol=1e-12)
