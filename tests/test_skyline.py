"""The skyline layout kernel (kernels/skyline.cl, baker/unwrap/skyline.py)
against its NumPy twin (layouts.numpy_skyline_layout).

Tolerance: none, exact equality of every box's (x, y) and of None.  The
layout is integer placement on whole cells (no floating point anywhere),
so any difference is a different layout: a different atlas and different
output files.
"""

from __future__ import annotations

import types

import numpy as np
import pytest

from baker.unwrap import layouts, skyline
from baker.unwrap.layouts import SKYLINE_CELLS, numpy_skyline_layout, skyline_layout


@pytest.fixture(scope="module")
def dev():
    d = skyline.layout_device()
    if d is None:
        pytest.skip("no OpenCL CPU device")
    return d


def _same(nx, ny, width, height, gap):
    want = numpy_skyline_layout(nx, ny, width, height, gap)
    got = skyline_layout(nx, ny, width, height, gap)
    if want is None:
        assert got is None
    else:
        assert got is not None and got.dtype == np.int64 and got.shape == (nx.size, 2)
        assert np.array_equal(got, want)
    return want


def test_random_box_sets_are_laid_out_exactly_as_the_twin(dev):
    rng = np.random.default_rng(22)
    fits = none = 0
    for _ in range(400):
        n = int(rng.integers(1, 300))
        width, height = int(rng.integers(1, 400)), int(rng.integers(1, 400))
        gap = int(rng.integers(0, 7))
        # boxes from thin slivers to ones wider than the texture
        nx = rng.integers(1, max(2, width // int(rng.integers(1, 9)) + 3), n)
        ny = rng.integers(1, max(2, height // int(rng.integers(1, 9)) + 3), n)
        if _same(nx, ny, width, height, gap) is None:
            none += 1
        else:
            fits += 1
    assert fits > 50 and none > 50  # both answers were tried


@pytest.mark.parametrize("gap", [0, 1, 6])
def test_width_one_boxes_and_many_steps(dev, gap):
    rng = np.random.default_rng(gap)
    # width-1 columns of every height: a skyline of hundreds of steps
    _same(np.ones(700, np.int64), rng.integers(1, 60, 700), 300, 4000, gap)
    _same(np.ones(50, np.int64), np.ones(50, np.int64), 50, 1, gap)  # (one row, gap 0 fits)
    # a few wide boxes above many thin ones
    nx = np.concatenate([rng.integers(1, 3, 500), rng.integers(100, 300, 5)])
    ny = np.concatenate([rng.integers(1, 80, 500), rng.integers(1, 20, 5)])
    _same(nx, ny, 300, 5000, gap)


def test_cells_of_several_texels(dev):
    rng = np.random.default_rng(5)
    for width in (SKYLINE_CELLS + 1, 2 * SKYLINE_CELLS + 100, 5 * SKYLINE_CELLS):
        assert layouts._cell_size(width, 4) > 1
        nx, ny = rng.integers(1, 300, 2000), rng.integers(1, 300, 2000)
        at = _same(nx, ny, width, 40000, 4)
        assert at is not None and (at % layouts._cell_size(width, 4) == 0).all()
        _same(nx, ny, width, 2000, 4)  # (does not fit)


def test_thousands_of_boxes(dev):
    rng = np.random.default_rng(3000)
    nx, ny = rng.integers(3, 70, 3000), rng.integers(3, 70, 3000)
    assert _same(nx, ny, 2600, 2600, 2) is not None
    assert _same(nx, ny, 2000, 2000, 2) is None  # (the boxes' area with gaps is 2091^2)


def test_boxes_that_cannot_fit(dev):
    one = np.array([1])
    assert _same(np.array([101]), one, 100, 30, 4) is None  # wider than the texture
    assert _same(one, np.array([31]), 100, 30, 4) is None  # taller
    assert _same(np.array([100]), np.array([30]), 100, 30, 4) is not None  # exactly
    assert _same(np.full(10, 30), np.full(10, 30), 100, 30, 4) is None  # too many
    assert _same(np.full(3, 30), np.full(3, 30), 100, 30, 4) is not None
    # huge sides (past int32) are refused on the host, as the twin refuses them
    assert _same(np.array([2**40]), one, 100, 30, 0) is None
    assert _same(one, np.array([2**40]), 100, 30, 0) is None
    # a height past int32: the twin's
    assert _same(np.array([3, 5]), np.array([2**31, 7]), 10, 2**32, 1) is not None
    # no boxes: an empty layout
    assert skyline_layout(np.zeros(0, np.int64), np.zeros(0, np.int64), 10, 10, 0).shape == (0, 2)


def test_without_a_device_the_twin_lays_out(monkeypatch):
    from baker import device

    monkeypatch.setattr(device, "cpu_device", lambda create=True: None)
    assert skyline.layout_device() is None
    called = []
    real = layouts.numpy_skyline_layout
    monkeypatch.setattr(layouts, "numpy_skyline_layout",
                        lambda *a: called.append(1) or real(*a))
    rng = np.random.default_rng(1)
    nx, ny = rng.integers(1, 30, 200), rng.integers(1, 30, 200)
    at = skyline_layout(nx, ny, 300, 300, 2)
    assert called and np.array_equal(at, real(nx, ny, 300, 300, 2))


def test_a_kernel_that_does_not_build_means_the_twin(monkeypatch):
    from baker import device

    class Unbuildable:
        cl = types.SimpleNamespace(Error=OSError)  # (pyopencl's Error, never raised here)

        def kernel(self, *args):
            raise RuntimeError("building skyline.cl failed")

    monkeypatch.setattr(device, "cpu_device", lambda create=True: Unbuildable())
    monkeypatch.setattr(skyline, "_BUILT", {})
    assert skyline.layout_device() is None


def test_few_boxes_start_no_context_of_their_own(dev, monkeypatch):
    from baker import device

    monkeypatch.setattr(device, "_default", {})  # no device made yet (a bake on a GPU)
    assert skyline.layout_device(skyline.OWN_CONTEXT_BOXES - 1) is None
    assert device._default == {}
    assert skyline.layout_device(skyline.OWN_CONTEXT_BOXES) is not None
    assert len(device._default) == 1
