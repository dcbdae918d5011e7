"""Banded (bounded-memory) bakes give the same texels as one-band bakes."""

import os

import numpy as np
import OpenImageIO as oiio
from conftest import MESHES

import baker
from baker.reference.gutter import gutter_ids


def test_bands_match_single_band_on_charts_and_gutter(tmp_path):
    mesh = os.path.join(MESHES, "torus.obj")
    one = baker.bake(mesh, str(tmp_path / "one.exr"), resolution=160, margin=6,
                     lighting="texel", outputs="mask,light")
    # 7 rows a band: the gutter halo crosses band borders everywhere
    many = baker.bake(mesh, str(tmp_path / "many.exr"), resolution=160, margin=6,
                      lighting="texel", outputs="mask,light", band_texels=160 * 7,
                      keep_arrays=True)
    np.testing.assert_array_equal(one.ids, many.ids)
    shaded = gutter_ids(one.ids, 6) != 0  # covered + gutter: decided per texel
    np.testing.assert_array_equal(one.color[shaded], many.color[shaded])
    np.testing.assert_array_equal(one.aovs["light"], many.aovs["light"])
    a = oiio.ImageBuf(str(tmp_path / "one.exr")).get_pixels(oiio.FLOAT)
    b = oiio.ImageBuf(str(tmp_path / "many.exr")).get_pixels(oiio.FLOAT)
    np.testing.assert_array_equal(a[shaded], b[shaded])
    assert np.isfinite(b).all()


def test_streamed_bake_keeps_no_arrays(tmp_path):
    r = baker.bake(os.path.join(MESHES, "plane.obj"), str(tmp_path / "p.png"), resolution=64,
                   band_texels=64 * 16, keep_arrays=False)
    assert r.color is None and r.summary()["resolution"] == [64, 64]
    px = oiio.ImageBuf(str(tmp_path / "p.png")).get_pixels(oiio.FLOAT)
    assert px.shape == (64, 64, 3) and px.max() > 0
