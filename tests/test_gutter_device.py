"""kernels/gutter.cl against baker/reference/gutter.py gutter_ids (scipy's chessboard
distance transform): identical ext ids, ties included.

Blocky random masks (k x k blocks of a few ids) put many empty texels at the
same chessboard distance from several covered ones, so the tie rule is
exercised; small strip widths put strip edges (and their aprons) everywhere.
"""

import numpy as np
import pytest

from baker.gutter import DeviceGutter, strip_width
from baker.raster import Rasterizer
from baker.reference.gutter import gutter_ids


@pytest.fixture(scope="module")
def gutter(device):
    return DeviceGutter(device)


def _blocky(rng, h, w):
    k = int(rng.integers(1, 5))
    hb, wb = h // k + 1, w // k + 1
    keep = rng.random((hb, wb)) < rng.uniform(0.02, 0.6)
    base = rng.integers(1, 6, (hb, wb)) * keep
    return np.kron(base, np.ones((k, k), np.int64))[:h, :w].astype(np.int32)


@pytest.mark.parametrize("margin", range(17))
def test_matches_gutter_ids_on_random_masks(gutter, margin):
    rng = np.random.default_rng(margin)
    for _ in range(12):
        h, w = (int(v) for v in rng.integers(1, 70, 2))
        ids = _blocky(rng, h, w)
        want = gutter_ids(ids, margin)
        for sw in (1, int(rng.integers(2, 24)), None):
            np.testing.assert_array_equal(gutter.ext(ids, h, w, margin, sw), want)


def test_edge_cases(gutter):
    for ids in (np.zeros((5, 7), np.int32), np.full((5, 7), 3, np.int32)):
        np.testing.assert_array_equal(gutter.ext(ids, 5, 7, 4), gutter_ids(ids, 4))
    one = np.zeros((9, 9), np.int32)
    one[4, 4] = 2  # a single texel: its square dilation, clipped at margin
    ext = gutter.ext(one, 9, 9, 3)
    assert (ext == -2).sum() == 7 * 7 - 1 and ext[4, 4] == 2


def test_bands_with_halos_match_the_whole_image(device, gutter):
    """As geometry.RasterizedIds does: a band's rows plus margin rows each
    side; the band's rows equal the whole image's gutter."""
    rng = np.random.default_rng(7)
    uvs = rng.uniform(0, 1, (400, 2))
    faces = rng.integers(0, 400, (60, 3))
    h, w, margin, band = 90, 110, 6, 17
    ras = Rasterizer(device, uvs, faces, w, h)
    whole = gutter_ids(ras.tile(), margin)
    for r0 in range(0, h, band):
        rows = min(band, h - r0)
        h0, h1 = max(0, r0 - margin), min(h, r0 + rows + margin)
        ids, buf = ras.tile_on_device(0, h0, w, h1 - h0)
        ext = gutter.ext(buf, h1 - h0, w, margin, 13)
        np.testing.assert_array_equal(ext, gutter_ids(ids, margin))
        np.testing.assert_array_equal(ext[r0 - h0 : r0 - h0 + rows], whole[r0 : r0 + rows])


def test_strip_width_leaves_every_core_work():
    assert strip_width(16384, 8) * 32 >= 16384
    assert strip_width(256, 8) == 128 and strip_width(4096, 64) == 512
