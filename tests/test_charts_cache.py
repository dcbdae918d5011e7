"""Charts cached apart from packing (baker/cache/charts_entry.py): a re-bake
at another resolution or margin re-packs the cached charts and does not chart
again, and gets the UVs a fresh charting would give.  A 1,152-face torus at
96-160 texels a side, margin 2 (one piece at every size used here)."""

from __future__ import annotations

import glob
import os

import numpy as np
import pytest

import baker
import baker.unwrap.charts as charts_mod
from baker.cache import ChartsCache
from baker.io.mesh import build_mesh
from baker.samples import torus
from baker.unwrap.atlas import choose_uvs


@pytest.fixture(scope="module")
def donut():
    p, n, f = torus(32, 18)
    return build_mesh(p, f, n)


@pytest.fixture
def chart_calls(monkeypatch):
    """Counts chart_mesh calls (the unwrap imports it from baker.unwrap.charts at call time)."""
    calls = []
    real = charts_mod.chart_mesh

    def spy(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(charts_mod, "chart_mesh", spy)
    return calls


def _bake(mesh, cache_dir, res, margin=2):
    return baker.bake(mesh, None, resolution=res, margin=margin, uv="unwrap",
                      cache_dir=cache_dir)


def test_rebake_at_another_resolution_repacks_cached_charts(donut, tmp_path, chart_calls):
    first = _bake(donut, tmp_path, 96)
    assert first.summary()["unwrap"]["charts_cached"] is False
    # one charting (two where the first spreads the density too wide:
    # atlas.MAX_SPREAD, as this coarse donut's does)
    charted = len(chart_calls)
    assert charted in (1, 2)
    assert len(glob.glob(str(tmp_path / "geometry" / "*.charts.npz"))) == 1
    second = _bake(donut, tmp_path, 160, margin=3)
    report = second.summary()["unwrap"]
    assert report["charts_cached"] is True and report["seconds_charting"] == 0.0
    assert len(chart_calls) == charted  # re-packed, not re-charted
    fresh = choose_uvs(donut, "unwrap", 160, 160, 3, 300.0, [])
    np.testing.assert_array_equal(second.uvmesh.uvs, fresh.uvs)
    np.testing.assert_array_equal(second.uvmesh.faces, fresh.faces)
    np.testing.assert_array_equal(second.uvmesh.vmapping, fresh.vmapping)


def test_corrupt_charts_entry_is_ignored_and_replaced(donut, tmp_path, chart_calls):
    _bake(donut, tmp_path, 96)
    charted = len(chart_calls)
    (path,) = glob.glob(str(tmp_path / "geometry" / "*.charts.npz"))
    with open(path, "r+b") as fh:
        fh.seek(os.path.getsize(path) // 2)
        fh.write(b"\xff" * 64)
    again = _bake(donut, tmp_path, 128)
    assert again.summary()["unwrap"]["charts_cached"] is False
    assert len(chart_calls) == 2 * charted
    assert any("corrupt charts cache entry" in w for w in again.warnings)
    third = _bake(donut, tmp_path, 112)  # the rebuild replaced the bad entry
    assert third.summary()["unwrap"]["charts_cached"] is True
    assert len(chart_calls) == 2 * charted


def test_charts_entry_refused_for_another_mesh_shape(donut, tmp_path):
    charts = charts_mod.chart_mesh(donut, jobs=1)
    cache = ChartsCache(str(tmp_path), "salt")
    assert cache.store("k", charts)
    n_f, n_v = donut.n_faces, donut.positions.shape[0]
    assert cache.load("k", n_f, n_v) is not None
    assert cache.load("k", n_f - 1, n_v) is None and "do not fit" in cache.last_error
    assert cache.load("k", n_f, 3) is None and "out of range" in cache.last_error
    assert ChartsCache(str(tmp_path), "other salt").load("k", n_f, n_v) is None
    os.replace(cache.path("k"), cache.path("j"))  # an entry under another key's name
    assert cache.load("j", n_f, n_v) is None and "does not match" in cache.last_error
