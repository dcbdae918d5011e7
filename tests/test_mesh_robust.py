"""Mesh intake repairs, and an unwrap that cannot take the process down.

The icosphere test is slow (one xatlas unwrap of 81,920 faces, about a minute
on two cores); everything else here is quick.  Tests that read the real-world
meshes in ../shared/meshes skip when the file they read is absent.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
import trimesh
from conftest import shared_mesh

import baker.unwrap.atlas as unwrap_mod
from baker import bake
from baker.errors import BakeInputError
from baker.io.mesh import build_mesh, load_mesh, merge_duplicates, mesh_from_trimesh


def test_merge_duplicates_keeps_seams_and_file_order():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 0, 0], [5, 5, 5.0]])
    uv = np.array([[0, 0], [1, 0], [0, 1], [1, 0], [0.5, 0.5], [0, 0]])
    faces = np.array([[0, 1, 2], [0, 3, 2], [0, 4, 2]])
    p, f, n, u, merged = merge_duplicates(pos, faces, None, uv)
    # vertex 3 duplicates 1 (same uv); vertex 4 shares the position but not the
    # UV (a seam) and stays; vertex 5 is unused and goes
    assert merged == 1
    assert n is None
    np.testing.assert_array_equal(p, pos[[0, 1, 2, 4]])
    np.testing.assert_array_equal(u, uv[[0, 1, 2, 4]])
    np.testing.assert_array_equal(f, [[0, 1, 2], [0, 1, 2], [0, 3, 2]])


def test_build_mesh_repairs_with_notes():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [1, 1, 0.0]])
    faces = np.array([[0, 1, 2], [0, 1, 3], [1, 4, 2], [1, 1, 2]])
    nrm = np.array([[0, 0, 1], [0, 0, 0], [np.nan, 0, 1], [0, 0, 2], [0, 0, -1.0]])
    m = build_mesh(pos, faces, nrm)
    assert m.dropped_degenerate == 2  # collinear (0, 1, 3) and repeated index (1, 1, 2)
    assert m.n_faces == 2
    assert any("2 zero or non-finite normals replaced" in w for w in m.warnings)
    assert np.all(np.isfinite(m.normals))
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1.0)
    # the replaced normals are the smooth ones of this flat, +z facing mesh
    np.testing.assert_allclose(m.normals[[1, 2]], [[0, 0, 1], [0, 0, 1]], atol=1e-12)


def test_build_mesh_all_normals_bad_and_missing():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    faces = np.array([[0, 1, 2]])
    m = build_mesh(pos, faces, np.zeros((3, 3)))
    assert any("all zero or invalid" in w for w in m.warnings)
    np.testing.assert_allclose(m.normals, np.tile([0, 0, 1.0], (3, 1)))
    m = build_mesh(pos, faces, None)
    assert any("no normals" in w for w in m.warnings)
    with pytest.raises(BakeInputError, match="every face is degenerate"):
        build_mesh(np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2.0]]), faces)
    with pytest.raises(BakeInputError, match="out of range"):
        build_mesh(pos, np.array([[0, 1, 3]]))
    with pytest.raises(BakeInputError, match="out of range"):
        build_mesh(pos, np.array([[0, 1, -1]]))


def test_sliver_triangles_are_kept():
    """A very thin (but not zero-area) triangle is real geometry: kept."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1e-9, 0], [0, 1, 0]])
    m = build_mesh(pos, np.array([[0, 1, 2], [0, 1, 3]]))
    assert m.n_faces == 2 and m.dropped_degenerate == 0


@pytest.mark.parametrize("name,degenerate", [("wallhole.obj", 11), ("capsule.obj", 200)])
def test_shared_meshes_with_degenerate_faces(name, degenerate):
    m = load_mesh(shared_mesh(name))
    assert m.dropped_degenerate == degenerate
    assert f"dropped {degenerate} degenerate (zero-area) triangles" in m.warnings
    assert np.all(np.isfinite(m.normals)) and np.all(np.isfinite(m.positions))


def test_shared_stl_duplicates_are_merged():
    m = load_mesh(shared_mesh("teapot.stl"))
    assert any(w.startswith("merged ") for w in m.warnings)
    # an STL stores three vertices per triangle; after merging far fewer remain
    assert m.positions.shape[0] < m.n_faces


def test_unwrap_crash_becomes_exit_2(monkeypatch):
    """With no fallbacks left, the xatlas segfault on icosphere(6) is a clear
    BakeInputError naming the crash, never a crash of this process."""
    monkeypatch.setattr(unwrap_mod, "ATTEMPTS", ({},))
    mesh = mesh_from_trimesh(trimesh.creation.icosphere(subdivisions=6), "icosphere6")
    notes: list[str] = []
    with pytest.raises(BakeInputError, match=r"xatlas could not unwrap icosphere6 .*SIGSEGV"):
        unwrap_mod.unwrap(mesh, 64, 64, 1, 120.0, notes)


@pytest.mark.slow
def test_icosphere6_bakes_through_a_fallback():
    """xatlas-python 0.0.11 segfaults in PackCharts on icosphere(6) (81,920
    faces) unwrapped whole; the jittered fallback unwraps it and the bake
    completes. (The partitioned unwrap, the default, packs it without a crash:
    test_unwrap_partition.py.)"""
    ico = trimesh.creation.icosphere(subdivisions=6)
    result = bake(ico, None, resolution=128, margin=1, lighting="none", unwrap_method="whole")
    assert any("xatlas needed a fallback" in w and "SIGSEGV" in w for w in result.warnings)
    uvm = result.uvmesh
    assert uvm.faces.shape[0] == 81920
    # the bake uses the real positions, not the jittered copy xatlas saw
    np.testing.assert_array_equal(uvm.positions, np.asarray(ico.vertices)[uvm.vmapping])
    assert 0.0 <= uvm.uvs.min() and uvm.uvs.max() <= 1.0
    assert np.all(np.isfinite(result.color))
    assert result.mask.mean() > 0.3


def _sphere_and_translated(scale):
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    m = load_mesh(os.path.join(here, "meshes", "sphere.obj"))
    k = round(scale / 0.3)
    t = np.array([k * 0.3, -2 * k * 0.15, scale / 3])  # whole periods of the default BrickSize
    return m, build_mesh(m.positions + t, m.faces, m.normals), t


def test_unwrap_of_a_far_away_mesh_is_the_same_at_1e3():
    """xatlas works in float32; the mesh is centred in float64 before it gets
    there, so a translated copy unwraps to the very same atlas (without the
    centring it does not, even at 1e3), and the bake is unchanged when the
    modelview compensates."""
    m, far, t = _sphere_and_translated(1e3)
    a = unwrap_mod.unwrap(m, 128, 128, 2, 120.0, [])
    b = unwrap_mod.unwrap(far, 128, 128, 2, 120.0, [])
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.uvs, b.uvs)
    mv = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -5.0], [0, 0, 0, 1]])
    mv_far = mv.copy()
    mv_far[:3, 3] -= t
    ra = bake(m, None, resolution=128, margin=2, uv="unwrap", lighting="texel",
              modelview=mv.reshape(-1))
    rb = bake(far, None, resolution=128, margin=2, uv="unwrap", lighting="texel",
              modelview=mv_far.reshape(-1))
    np.testing.assert_array_equal(ra.mask, rb.mask)
    cov = ra.mask > 0
    err = np.abs(ra.color[..., :3] - rb.color[..., :3]).max(-1)[cov]
    assert (err <= 1 / 255).mean() >= 0.999


def test_unwrap_of_a_mesh_at_1e7_is_still_a_good_atlas():
    """At 1e7 the float64 positions themselves carry ~2e-9 of rounding, so
    xatlas may break its ties differently, but the atlas stays as good (in
    float32 without centring it collapses: ~7x the charts, a quarter of the
    coverage)."""
    from baker.reference.kernels import raster_reference

    m, far, _ = _sphere_and_translated(1e7)
    a = unwrap_mod.unwrap(m, 128, 128, 2, 120.0, [])
    b = unwrap_mod.unwrap(far, 128, 128, 2, 120.0, [])
    cover_a = (raster_reference(a.uvs, a.faces, 128, 128) > 0).mean()
    cover_b = (raster_reference(b.uvs, b.faces, 128, 128) > 0).mean()
    assert b.charts <= 2 * a.charts
    assert cover_b >= 0.8 * cover_a


def test_garbage_from_xatlas_is_rejected():
    """Native code can answer garbage without crashing: each kind is caught
    (and then the next fallback is tried)."""
    mesh = build_mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]))
    good = {"uvs": np.array([[0, 0], [1, 0], [0, 1.0]]), "vmapping": np.arange(3),
            "faces": np.array([0, 1, 2]), "width": 8, "height": 8}
    assert unwrap_mod._result_problem(good, mesh) is None
    cases = {
        "non-finite": {"uvs": np.array([[0, 0], [np.nan, 0], [0, 1.0]])},
        "out of range": {"vmapping": np.array([0, 1, 7])},
        "do not match": {"faces": np.array([0, 1, 5])},
        "malformed": {"width": 0},
    }
    for fragment, change in cases.items():
        assert fragment in unwrap_mod._result_problem({**good, **change}, mesh)
    assert "incomplete" in unwrap_mod._result_problem({"uvs": good["uvs"]}, mesh)


def test_unwrap_time_out_skips_fallbacks_that_cannot_help(monkeypatch):
    """A hang is killed at the time budget; the fallbacks (jitter, other
    chart options: none does less work) are for crashes and are not tried,
    and the failure is a BakeInputError naming the time-out."""
    tried = []

    def fake_worker(arrays, options, timeout):
        tried.append({k: v for k, v in options.items()
                      if k not in ("width", "height", "padding", "budget")})
        import subprocess

        raise subprocess.TimeoutExpired("xatlas", timeout)

    monkeypatch.setattr(unwrap_mod, "_run_worker", fake_worker)
    mesh = build_mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]))
    with pytest.raises(BakeInputError, match="timed out after 7 s"):
        unwrap_mod.unwrap(mesh, 32, 32, 1, 7.0, [])
    assert tried == [{}]


def test_unwrap_worker_really_is_killed_at_the_budget():
    """The time budget is enforced on the real subprocess (a tiny budget that
    no unwrap can meet: the worker is killed and reported, not waited for)."""
    mesh = mesh_from_trimesh(trimesh.creation.icosphere(subdivisions=3), "ico3")
    with pytest.raises(BakeInputError, match="timed out after 0.01 s"):
        unwrap_mod.unwrap(mesh, 64, 64, 1, 0.01, [])


def test_worker_keeps_its_atlas_when_the_budget_allows_no_refinement():
    """With no time left for another chart computation the worker returns
    the atlas it has (larger than asked), and unwrap() scales it down
    uniformly into the texture with a warning instead of timing out."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    m = load_mesh(os.path.join(here, "meshes", "sphere.obj"))
    arrays = {"positions": m.positions, "faces": m.faces.astype(np.uint32),
              "normals": m.normals.astype(np.float32)}
    opts = {"padding": 4, "width": 48, "height": 48}
    refined = unwrap_mod._run_worker(arrays, opts, 120.0)
    hurried = unwrap_mod._run_worker(arrays, {**opts, "budget": 1e-6}, 120.0)
    assert refined["width"] <= 48 and refined["height"] <= 48
    assert max(hurried["width"], hurried["height"]) > 48  # one generate only
    assert unwrap_mod._result_problem(hurried, m) is None
