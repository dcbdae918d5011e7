"""--png-compression: the zlib level of PNG textures, pixels unchanged."""

import os
import struct
import zlib

import numpy as np
import OpenImageIO as oiio
import pytest

from baker.cli import main
from baker.errors import BakeInputError
from baker.params import PNG_COMPRESSION, make_params

MESHES = os.path.join(os.path.dirname(__file__), "..", "meshes")


def png_stream(path) -> tuple[int, int, int, bytes]:
    """(width, bytes per pixel, zlib FLEVEL, inflated IDAT) of an 8-bit PNG."""
    data = open(path, "rb").read()
    i, idat = 8, b""
    while i < len(data):
        (n,) = struct.unpack(">I", data[i:i + 4])
        kind = data[i + 4:i + 8]
        if kind == b"IHDR":
            width, _, depth, colour = struct.unpack(">IIBB", data[i + 8:i + 18])
            bpp = {0: 1, 2: 3, 6: 4}[colour] * depth // 8
        elif kind == b"IDAT":
            idat += data[i + 8:i + 8 + n]
        i += 12 + n
    return width, bpp, idat[1] >> 6, zlib.decompress(idat)


def row_filters(path) -> set[int]:
    width, bpp, _, raw = png_stream(path)
    stride = width * bpp + 1
    return {raw[r] for r in range(0, len(raw), stride)}


def bake_png(tmp_path, name, *args):
    out = tmp_path / name
    assert main([os.path.join(MESHES, "torus.obj"), "--out", str(out), "--resolution", "128",
                 "--outputs", "color,light", "--quiet", *args]) == 0
    return out


def pixels(path):
    return oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8)


def test_levels_change_the_file_not_its_pixels(tmp_path):
    fast = bake_png(tmp_path, "fast.png")
    stored = bake_png(tmp_path, "stored.png", "--png-compression", "0")
    small = bake_png(tmp_path, "small.png", "--png-compression", "9")
    for a, b in ((fast, stored), (fast, small)):
        assert np.array_equal(pixels(a), pixels(b))
    # level 0 stores the rows as they are; the default deflates them (level
    # 9's filtered rows are not always smaller than 1's unfiltered ones: on
    # this small lit torus they are larger)
    assert os.path.getsize(fast) < 0.5 * os.path.getsize(stored)
    # zlib's header says the level class: 0 for levels 0-1, 3 for 7-9
    assert png_stream(fast)[2] == 0 and png_stream(small)[2] == 3
    # the default and the low levels leave every row unfiltered (type 0);
    # level 9 lets libpng filter them
    assert PNG_COMPRESSION <= 3 and row_filters(fast) == {0} and row_filters(stored) == {0}
    assert row_filters(small) != {0}


def test_the_extra_outputs_siblings_take_the_level(tmp_path):
    bake_png(tmp_path, "a.png", "--png-compression", "9")
    bake_png(tmp_path, "b.png", "--png-compression", "1")
    la, lb = tmp_path / "a_light.png", tmp_path / "b_light.png"
    assert np.array_equal(pixels(la), pixels(lb))
    assert png_stream(la)[2] == 3 and png_stream(lb)[2] == 0 and row_filters(lb) == {0}


@pytest.mark.parametrize("value", ["10", "-1", "fast", "1.5"])
def test_a_level_outside_0_9_is_refused(value):
    with pytest.raises(BakeInputError, match="png.compression"):
        make_params(png_compression=value)


def test_a_level_outside_0_9_exits_2_before_writing(tmp_path, capsys):
    out = tmp_path / "x.png"
    assert main([os.path.join(MESHES, "plane.obj"), "--out", str(out),
                 "--png-compression", "12"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "between 0 and 9" in err[0] and not out.exists()
