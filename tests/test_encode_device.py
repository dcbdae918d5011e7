"""baker/encode.py (a band's pixels encoded block by block behind its
shading, mapped for the writer) against the whole-tile encode
(shade.encode_tile, whose NumPy twin tests/test_encode.py checks): the same
kernel on the same colour, so the same bits (tolerance 0), the counts
exact; and a bake through it writes the whole-tile encode of its colour."""

import os

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import MESHES

import baker
from baker.device import BufferPool
from baker.encode import BLOCK_ROWS, BandEncoder
from baker.errors import BakeInternalError
from baker.io.textures import DeviceEncoding
from baker.shade import encode_tile


def buffers(device, color: np.ndarray, ext: np.ndarray):
    cl = device.cl
    mf = cl.mem_flags
    return (cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=color),
            cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=ext))


def sample(rng, h: int, w: int):
    color = rng.uniform(-0.2, 1.3, (h, w, 4)).astype(np.float32)
    ext = rng.integers(-3, 4, (h, w)).astype(np.int32)
    color[..., 3] = (ext > 0).astype(np.float32)
    return color, ext


@pytest.mark.parametrize("encoding", [DeviceEncoding(half=True), DeviceEncoding(half=False),
                                      DeviceEncoding(half=False, bits=16, alpha=True)])
def test_blocks_are_the_whole_tile_encode(device, encoding):
    rng = np.random.default_rng(3)
    w = 203  # not a whole number of encode chunks
    enc = BandEncoder(device, encoding, w)
    pool = BufferPool(device)
    # three bands, the last shorter, each over several blocks (the last partial)
    for r0, rows in ((0, 2 * BLOCK_ROWS + 7), (2 * BLOCK_ROWS + 7, 2 * BLOCK_ROWS + 7),
                     (4 * BLOCK_ROWS + 14, 5)):
        color, ext = sample(rng, rows, w)
        cbuf, ebuf = buffers(device, color, ext)
        want = encode_tile(device, encoding, cbuf, ebuf, rows, w)
        covered, dark = enc.covered, enc.dark
        blocks = enc.enqueue(cbuf, ebuf, r0, rows, pool)
        assert [b.r0 for b in blocks] == list(range(r0, r0 + rows, BLOCK_ROWS))
        got = []
        for b in blocks:
            b.ready()
            got.append(b.pixels.copy())
            b.release()
        np.testing.assert_array_equal(np.concatenate(got).view(np.uint8),
                                      want["encoded"].view(np.uint8))
        assert (enc.covered - covered, enc.dark - dark) == want["stats"][:2]


def test_a_block_with_a_non_finite_texel_is_refused(device):
    rng = np.random.default_rng(4)
    rows, w = BLOCK_ROWS + 10, 70
    color, ext = sample(rng, rows, w)
    color[BLOCK_ROWS + 3, 5, 1] = np.inf
    cbuf, ebuf = buffers(device, color, ext)
    first, second = BandEncoder(device, DeviceEncoding(half=True), w).enqueue(
        cbuf, ebuf, 0, rows, BufferPool(device))
    first.ready()
    first.release()
    with pytest.raises(BakeInternalError, match="non-finite"):
        second.ready()
    second.release()


@pytest.mark.parametrize("ext", ["exr", "png"])
def test_a_warm_banded_bake_writes_the_encode_of_its_colour(tmp_path, device, ext):
    """Warm bakes take the block path; bands of 290 rows (two blocks, the
    last band 20 rows) stitch into the whole-image encode of the returned
    colour, and the cold bake (also the block path) wrote the same file."""
    mesh, cache = os.path.join(MESHES, "torus.obj"), str(tmp_path / "cache")
    kw = dict(resolution=600, band_texels=600 * 290, cache_dir=cache, mesh_out="",
              keep_arrays=True)
    cold = baker.bake(mesh, str(tmp_path / f"cold.{ext}"), **kw)
    warm = baker.bake(mesh, str(tmp_path / f"warm.{ext}"), **kw)
    assert warm.stages["raster"] == "cached"
    np.testing.assert_array_equal(cold.color, warm.color)
    encoding = DeviceEncoding(half=ext == "exr")
    cbuf, ebuf = buffers(device, warm.color, np.ascontiguousarray(warm.ids))
    want = encode_tile(device, encoding, cbuf, ebuf, 600, 600)["encoded"]
    for name in ("cold", "warm"):
        inp = oiio.ImageInput.open(str(tmp_path / f"{name}.{ext}"))
        got = inp.read_image(0, 0, 0, inp.spec().nchannels, "unknown")
        inp.close()
        np.testing.assert_array_equal(got.view(np.uint8), want.view(np.uint8))
