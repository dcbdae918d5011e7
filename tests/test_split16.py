"""kernels/builtins.h BAKER_SPLIT16: the kernel library's sixteen-lane calls
(vload16, vstore16, rint, clamp, select, convert_*16, vstore_half16_rte) as
two eight-lane calls, which is how kernels/encode.cl and kernels/fill.cl make
them wherever the CPU model PoCL compiles for has no AVX-512 (there LLVM 14
crashes or hangs on a 512-bit vector passed to PoCL's AVX-512 library).

Tolerance: none.  Each half is the same exact function of the same lanes
(loads, stores, rounding to an integer, clamping, selecting and converting
whole numbers are exact), so both ways give the same bits; here the split
is forced with -DBAKER_SPLIT16=1 and compared with the way the compiler
target chose by itself (the same way where it has no AVX-512: then the test
only shows that forcing it builds and runs).
"""

import numpy as np
import pytest

from baker.fill import push_pull_device
from baker.io.textures import DeviceEncoding
from baker.shade import encode_tile


def _encode(device, color, ext, encoding):
    cl = device.cl
    mf = cl.mem_flags
    cbuf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=color)
    ebuf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=ext)
    return encode_tile(device, encoding, cbuf, ebuf, *ext.shape)


def _sample(seed, h=37, w=131):
    rng = np.random.default_rng(seed)
    color = rng.uniform(-0.2, 1.3, (h, w, 4)).astype(np.float32)
    color.reshape(-1)[rng.integers(0, color.size, 40)] = np.float32(0.04045)
    ext = rng.integers(-2, 3, (h, w)).astype(np.int32)
    color[..., 3] = (ext > 0).astype(np.float32)
    return color, ext


@pytest.mark.parametrize("encoding", [
    DeviceEncoding(half=False, bits=8, alpha=False), DeviceEncoding(half=False, bits=8, alpha=True),
    DeviceEncoding(half=False, bits=16, alpha=False), DeviceEncoding(half=True, raw=True),
    DeviceEncoding(half=True), DeviceEncoding(half=True, table=False),
], ids=["png8", "png8-alpha", "png16", "exr-raw", "exr-table", "exr-decode"])
def test_encode_split_is_the_same_bits(device, monkeypatch, encoding):
    color, ext = _sample(3)
    chosen = _encode(device, color, ext, encoding)
    real = DeviceEncoding.defines
    monkeypatch.setattr(DeviceEncoding, "defines", lambda self: {**real(self), "BAKER_SPLIT16": 1})
    assert encoding.defines()["BAKER_SPLIT16"] == 1
    split = _encode(device, color, ext, encoding)
    assert split["encoded"].dtype == chosen["encoded"].dtype
    np.testing.assert_array_equal(split["encoded"].view(np.uint8),
                                  chosen["encoded"].view(np.uint8))
    assert split["stats"] == chosen["stats"]


def test_fill_split_is_the_same_bits(device, monkeypatch):
    color, ext = _sample(4, h=45, w=93)
    ext[ext < 0] = 0
    chosen = push_pull_device(device, color, ext)
    real = type(device).kernel
    built = []

    def kernel(self, filename, name, defines=None):
        if filename == "fill.cl":
            defines = {**(defines or {}), "BAKER_SPLIT16": 1}
            built.append(name)
        return real(self, filename, name, defines)

    monkeypatch.setattr(type(device), "kernel", kernel)
    split = push_pull_device(device, color, ext)
    assert "pp_reduce0" in built and "pp_fill" in built
    np.testing.assert_array_equal(split.view(np.uint32), chosen.view(np.uint32))
