"""kernels/encode.cl (the texture file's pixels, made on the device) against
its NumPy twin, the host path of baker/io/textures.py.

Tolerances: integer code values (PNG/TIFF, 8 and 16-bit) and raw half
values are bit-identical (the same float32 operations, then round to
nearest even).  The sRGB decode's power is taken in double on the device
and rounded once to float, NumPy's float32 power is within about 1 ulp of
that, so the linear values agree to 1 float32 ulp (<= 1.2e-7 absolute for
values <= 1) and their halves differ by at most 1 half ulp, only where that
float ulp straddles a half rounding boundary (about 1 value in 10^4).
The counts (covered, unlit, non-finite) are exact.  The decode's table
(baker/encode_table.py, what a bake uses) gives the evaluated decode's
half bits exactly: checked on every float of its range.
"""

import numpy as np
import pytest

from baker.colour import encode_display, srgb_to_linear
from baker.io.textures import DeviceEncoding
from baker.shade import encode_tile


def run(device, color: np.ndarray, ext: np.ndarray, encoding: DeviceEncoding) -> dict:
    cl = device.cl
    mf = cl.mem_flags
    cbuf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR,
                     hostbuf=np.ascontiguousarray(color, np.float32))
    ebuf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR,
                     hostbuf=np.ascontiguousarray(ext, np.int32))
    return encode_tile(device, encoding, cbuf, ebuf, *ext.shape)


def sample(rng, h=67, w=203):
    """Colours over [-0.2, 1.3] (out of range on purpose), some exactly 0,
    0.04045 and 1; ext ids with covered, gutter and empty texels."""
    color = rng.uniform(-0.2, 1.3, (h, w, 4)).astype(np.float32)
    color[rng.random((h, w)) < 0.2, :3] = 0.0
    color.reshape(-1)[rng.integers(0, color.size, 50)] = np.float32(0.04045)
    color.reshape(-1)[rng.integers(0, color.size, 50)] = 1.0
    ext = rng.integers(-3, 4, (h, w)).astype(np.int32)
    color[..., 3] = (ext > 0).astype(np.float32)
    return color, ext


def expected_stats(color, ext):
    covered = ext > 0
    dark = covered & (color[..., :3].max(axis=-1) <= 0)
    return int(covered.sum()), int(dark.sum()), 0


@pytest.mark.parametrize("bits,alpha", [(8, False), (8, True), (16, False), (16, True)])
def test_code_values_are_the_hosts(device, bits, alpha):
    color, ext = sample(np.random.default_rng(bits + alpha))
    got = run(device, color, ext, DeviceEncoding(half=False, bits=bits, alpha=alpha))
    want = encode_display(color if alpha else color[..., :3], bits)
    assert got["encoded"].dtype == want.dtype
    np.testing.assert_array_equal(got["encoded"], want)
    assert got["stats"] == expected_stats(color, ext)


def test_raw_halves_are_the_hosts(device):
    color, ext = sample(np.random.default_rng(5))
    got = run(device, color, ext, DeviceEncoding(half=True, raw=True))
    np.testing.assert_array_equal(got["encoded"], color.astype(np.float16))


def test_linear_halves_within_one_half_ulp(device):
    color, ext = sample(np.random.default_rng(6), 256, 509)
    got = run(device, color, ext, DeviceEncoding(half=True))["encoded"]
    want = np.empty_like(got)
    want[..., :3] = srgb_to_linear(color[..., :3])
    want[..., 3] = color[..., 3]
    np.testing.assert_array_equal(got[..., 3], want[..., 3])
    differ = got != want
    ulp = np.spacing(np.minimum(np.abs(got), np.abs(want)).astype(np.float16))
    assert np.all(np.abs(got.astype(np.float64) - want)[differ] <= ulp[differ])
    assert differ.mean() < 1e-3, f"{differ.sum()} of {differ.size} halves differ"
    # and the device's halves are the correctly rounded ones of the exact decode
    exact = np.where(color[..., :3] > np.float32(0.04045),
                     ((np.maximum(color[..., :3], 0) + np.float32(0.055)) / np.float32(1.055))
                     .astype(np.float32).astype(np.float64) ** np.float64(np.float32(2.4)),
                     np.maximum(color[..., :3], 0) / np.float32(12.92))
    assert (got[..., :3] != exact.astype(np.float32).astype(np.float16)).mean() < 1e-4


def test_non_finite_texels_are_counted(device):
    color, ext = sample(np.random.default_rng(7), 8, 130)
    color[3, 77, 1] = np.nan
    color[5, 129, 0] = np.inf
    got = run(device, color, ext, DeviceEncoding(half=True))
    assert got["stats"][2] == 2


def test_decode_table_is_the_decode_on_every_float(device):
    """The EXR encode's table (baker/encode_table.py) against the exact
    decode it was built from, on every float of its range (0.04045, 1]
    (42 M values; identical half bits, none allowed to differ), and either
    side of it."""
    from baker.encode_table import _HI, _LO, decoded_halves, encode_table

    table = encode_table(device)
    lo, hi = int(_LO), int(_HI)
    step = 1 << 23
    for base in range(lo - 4096, hi + 4096, step):
        n = min(step, hi + 4096 - base)
        exact = decoded_halves(device, base, n)
        got = decoded_halves(device, base, n, table)
        bad = np.flatnonzero(exact != got)
        assert bad.size == 0, (f"table differs at float bits {base + bad[:5]}: "
                               f"{got[bad[:5]]} != {exact[bad[:5]]}")


def test_linear_halves_table_and_decode_agree(device):
    """The encode kernel with the table and with the evaluated decode: the
    same bits on the sample (its out-of-range values included)."""
    rng = np.random.default_rng(7)
    color, ext = sample(rng)
    a = run(device, color, ext, DeviceEncoding(half=True))
    b = run(device, color, ext, DeviceEncoding(half=True, table=False))
    assert np.array_equal(a["encoded"].view(np.uint16), b["encoded"].view(np.uint16))
    assert a["stats"] == b["stats"]


def test_four_texel_path_on_special_values(device):
    """The table's four-texel path (encode4, inline builtins) against the
    one-texel path (the evaluated decode) on values where a select, fmax or
    min could go wrong: signed zeros, subnormals, NaN, infinities, the
    branch points. Non-finite lanes send their group to the one-texel path,
    so they are compared there too."""
    rng = np.random.default_rng(11)
    color, ext = sample(rng)
    special = np.array([-0.0, 0.0, 1e-45, -1e-45, 1e-38, np.nan, np.inf, -np.inf, 0.04045,
                        np.nextafter(np.float32(0.04045), np.float32(1)), 1.0,
                        np.nextafter(np.float32(1), np.float32(2)), -1.0, 65504.0, 7e4],
                       np.float32)
    flat = color.reshape(-1)
    flat[rng.integers(0, flat.size, 3000)] = special[rng.integers(0, special.size, 3000)]
    a = run(device, color, ext, DeviceEncoding(half=True))
    b = run(device, color, ext, DeviceEncoding(half=True, table=False))
    ha, hb = a["encoded"].view(np.uint16), b["encoded"].view(np.uint16)
    # NaN lanes aside: the two paths write different NaN payloads (0x7fff,
    # 0x7e00), and a bake refuses a texture with a non-finite texel anyway
    # (the stats, compared below, count them)
    nan = np.isnan(color)
    assert np.array_equal(ha[~nan], hb[~nan])
    assert a["stats"] == b["stats"]
