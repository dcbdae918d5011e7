"""A bake's memory is bounded by the image, not by the options: the extra
outputs are shaded and written a block of rows at a time after the band's
colour (baker/bands.py), the CLI keeps no arrays of them, a .tx is gathered
in the one float buffer make_texture reads, and the bands' device buffers
are let go before the writer commits.  Each mechanism is checked here; the
figures are scripts/bench_memory.py --options' (docs/performance.md)."""

import os

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import MESHES

import baker
import baker.bands as bands
from baker.device import BufferPool
from baker.io.textures import EPOCH_STAMP, _ImageFile, _restamp_mip_dates, date_stamp
from baker.io.write import OutputWriter

W, H = 72, 150
OUTPUTS = ("mask", "light", "position", "normal")
KW = dict(resolution=(W, H), lighting="texel", aa="analytic", outputs=OUTPUTS, margin=2)


def spied_bake(tmp_path, monkeypatch, name, block_rows, band_texels):
    """A bake of the plane with every extra output, AOV_BLOCK_ROWS =
    block_rows; returns (result, texture path, the sizes of the buffers
    asked of every BufferPool by name, whether every pool was empty when
    the writer committed)."""
    monkeypatch.setattr(bands, "AOV_BLOCK_ROWS", block_rows)
    asked: dict[str, int] = {}
    pools: list[BufferPool] = []
    get, init, commit = BufferPool.get, BufferPool.__init__, OutputWriter.commit
    empty = []

    def spy_get(self, key, nbytes):
        asked[key] = max(asked.get(key, 0), nbytes)
        return get(self, key, nbytes)

    def spy_init(self, device):
        pools.append(self)
        init(self, device)

    def spy_commit(self, color):
        empty.append(all(not p._bufs for p in pools))
        return commit(self, color)

    monkeypatch.setattr(BufferPool, "get", spy_get)
    monkeypatch.setattr(BufferPool, "__init__", spy_init)
    monkeypatch.setattr(OutputWriter, "commit", spy_commit)
    out = str(tmp_path / f"{name}.exr")
    r = baker.bake(os.path.join(MESHES, "plane.obj"), out, mesh_out="", keep_arrays=True,
                   band_texels=band_texels, cache=False, **KW)
    return r, out, asked, empty == [True]


@pytest.mark.parametrize("band_rows", [H, 40])
def test_extra_outputs_by_blocks_equal_one_launch_a_band(tmp_path, monkeypatch, band_rows):
    """Blocks of 16 rows (bands of 40: blocks of 16, 16 and 8) give the
    arrays and the EXR's bytes of one block a band (one launch over the
    band, which shades the colour and the outputs together); no buffer of
    an extra output is larger than a block's."""
    r1, one, _, _ = spied_bake(tmp_path, monkeypatch, "one", 1 << 20, W * band_rows)
    rb, blocks, asked, empty = spied_bake(tmp_path, monkeypatch, "blocks", 16, W * band_rows)
    np.testing.assert_array_equal(rb.color, r1.color)
    for k in OUTPUTS:
        np.testing.assert_array_equal(rb.aovs[k], r1.aovs[k], err_msg=k)
    with open(one, "rb") as a, open(blocks, "rb") as b:
        assert a.read() == b.read()
    block = 16 * W * 12  # a block's position or normal, the widest output
    outputs = {k: v for k, v in asked.items()
               if any(o in k for o in ("light", "position", "normal"))}
    assert outputs and max(outputs.values()) <= block, outputs
    assert empty, "a device buffer was still held when the writer committed"


def test_keep_outputs_false_keeps_the_colour_alone_and_writes_every_output(tmp_path):
    """The CLI's bake(keep_outputs=False): no output arrays, the same colour
    and the same file."""
    plane = os.path.join(MESHES, "plane.obj")
    kept = baker.bake(plane, str(tmp_path / "k.exr"), mesh_out="", cache=False, **KW)
    bare = baker.bake(plane, str(tmp_path / "b.exr"), mesh_out="", cache=False,
                      keep_outputs=False, **KW)
    assert set(kept.aovs) == set(OUTPUTS) and bare.aovs == {}
    np.testing.assert_array_equal(bare.color, kept.color)
    np.testing.assert_array_equal(bare.mask, kept.mask)
    with open(tmp_path / "k.exr", "rb") as a, open(tmp_path / "b.exr", "rb") as b:
        assert a.read() == b.read()


@pytest.mark.parametrize("fmt", ["half", "float"])
def test_tx_top_level_is_the_one_float_buffer_and_gives_the_same_file(tmp_path, fmt):
    """A .tx gathered band by band in a float ImageBuf (rounded to the
    file's type on the way in) is the file make_texture makes of a whole
    image in a buffer of that type."""
    rng = np.random.default_rng(5)
    w, h, chans = 40, 24, ["R", "G", "B", "A", "light.Y"]
    image = (rng.standard_normal((h, w, len(chans))) * 3).astype(np.float32)
    image[0, 0, 0] = 70000.0  # beyond half's range: OpenImageIO's rounding either way
    attrs = {"Software": "test", "DateTime": date_stamp()}
    f = _ImageFile(str(tmp_path / "bands.tx"), w, h, chans, fmt, attrs, mipmapped=True)
    assert isinstance(f.full, oiio.ImageBuf) and f.full.spec().format == oiio.FLOAT
    for r0 in range(0, h, 10):
        f.write_rows(r0, image[r0 : r0 + 10])
    f.close()
    # the whole image in a buffer of the file's type, as make_texture is given one
    ref = str(tmp_path / "whole.tx")
    spec = oiio.ImageSpec(f.spec)
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(0, w, 0, h), image)
    config = oiio.ImageSpec(spec)
    config.attribute("maketx:filtername", "box")
    assert oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, buf, ref, config)
    _restamp_mip_dates(ref, date_stamp() or EPOCH_STAMP)
    with open(ref, "rb") as a, open(tmp_path / "bands.tx", "rb") as b:
        assert a.read() == b.read()
