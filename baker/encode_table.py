"""The sRGB decode's halves as a table (kernels/encode.cl -DENC_TABLE).

The EXR encode turns each display value x into the half of its linear value,
``half(srgb_decode(x))``, and the decode's power costs about 20 ns a value
on a CPU device (double-precision Newton steps, see encode.cl).  On the
power branch, x in (0.04045, 1], that composite is a monotone step function
of x's float bits with ~8600 steps, so the device finds each step's first
float once (``enc_thresholds``: bisection with the exact decode, ~10 ms)
and the encode then reads the half off the table: the same bits as the
decode by construction, wherever the decode is monotone, which
tests/test_encode.py checks for every float in the range.  The table is
one packed 32-bit entry per bucket of 2^ENC_SHIFT floats (the bucket's
first half and where in it the half steps up), so a value costs one load
that a vector of values can gather (~150 KB: it stays in cache).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

# floats a bucket spans: consecutive thresholds are >= 2^10.8 floats apart
# (the decode's log-slope is <= 2.4 / 1.055 and a half's relative step
# >= 2^-11), so a 2^10 bucket holds at most one; the host checks the table
# it built for that
ENC_SHIFT = 10
_NONE = 1 << ENC_SHIFT  # an entry's offset when its bucket holds no threshold
_LO = np.float32(0.04045).view(np.uint32)  # the linear branch ends here (<= lo)
_HI = np.float32(1.0).view(np.uint32)


@dataclass
class EncodeTable:
    """The table on the device: ((hi - lo) >> ENC_SHIFT) + 1 uint32 entries,
    entry j for the float bits b with (b - lo) >> ENC_SHIFT == j: the half
    bits of the bucket's first float in its low 16 bits, and in its high 16
    the offset in the bucket of the threshold where the half steps up by one
    (1 << ENC_SHIFT: none); lo, hi the float bits it covers ((lo, hi])."""

    buf: object
    lo: int
    hi: int

    def args(self) -> tuple:
        """The encode kernel's trailing arguments (-DENC_TABLE)."""
        return (self.buf, np.uint32(self.lo), np.uint32(self.hi))


_tables: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def encode_table(device) -> EncodeTable:
    """The device's table, built on first use (once per process and device)."""
    table = _tables.get(device)
    if table is None:
        table = _tables[device] = _build(device)
    return table


def decoded_halves(device, base: int, n: int, table: EncodeTable | None = None) -> np.ndarray:
    """(n,) uint16 half bits of the floats with bits base .. base + n - 1:
    the exact device decode's, or with `table` the table's (kernel enc_range)."""
    cl = device.cl
    out = np.empty(n, np.uint16)
    out_buf = cl.Buffer(device.context, cl.mem_flags.WRITE_ONLY, max(out.nbytes, 2))
    defines = _program_defines()
    if table is not None:
        defines.update(ENC_TABLE=True, ENC_SHIFT=ENC_SHIFT)
    k = device.kernel("encode.cl", "enc_range", defines)
    args = () if table is None else table.args()
    k(device.queue, (max(n, 1),), None, np.uint32(base), np.int32(n), out_buf, *args)
    cl.enqueue_copy(device.queue, out, out_buf)
    return out


def thresholds(device, lo: int, hi: int, h0: int, n: int) -> np.ndarray:
    """(n,) uint32: the least float bits in (lo, hi] decoding to h0 + 1 + i."""
    cl = device.cl
    thr = np.empty(n, np.uint32)
    buf = cl.Buffer(device.context, cl.mem_flags.WRITE_ONLY, thr.nbytes)
    k = device.kernel("encode.cl", "enc_thresholds", _program_defines())
    k(device.queue, (n,), None, np.uint32(lo), np.uint32(hi), np.uint16(h0), np.int32(n), buf)
    cl.enqueue_copy(device.queue, thr, buf)
    return thr


def _program_defines() -> dict[str, object]:
    """The encode program the table kernels live in (the exact half decode;
    ENC_CHUNK only shapes the encode kernel, which the table kernels do not use)."""
    return {"ENC_CHUNK": 1, "ENC_HALF": True}


def packed_entries(thr: np.ndarray, lo: int, hi: int, h0: int) -> np.ndarray:
    """The table's entries (see EncodeTable) from thr (n,) uint32 ascending
    thresholds: the least float bits in (lo, hi] decoding to h0 + 1 + i."""
    from .errors import BakeInternalError

    starts = lo + (np.arange(((hi - lo) >> ENC_SHIFT) + 1, dtype=np.int64) << ENC_SHIFT)
    before = np.searchsorted(thr, starts, side="left")  # thresholds below each bucket
    inside = np.searchsorted(thr, starts + _NONE, side="left") - before
    if thr.size and (np.any(np.diff(thr.astype(np.int64)) <= 0) or inside.max() > 1):
        # not monotone or denser than assumed: the table would be wrong
        raise BakeInternalError("sRGB decode table: thresholds out of order or too dense")
    offset = np.full(starts.size, _NONE, np.int64)
    has = inside > 0
    offset[has] = thr[before[has]].astype(np.int64) - starts[has]
    return ((h0 + before) | (offset << 16)).astype(np.uint32)


def _build(device) -> EncodeTable:
    lo, hi = int(_LO), int(_HI)
    h0, h_hi = int(decoded_halves(device, lo + 1, 1)[0]), int(decoded_halves(device, hi, 1)[0])
    thr = thresholds(device, lo + 1, hi, h0, h_hi - h0)
    entries = packed_entries(thr, lo, hi, h0)
    cl = device.cl
    buf = cl.Buffer(device.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                    hostbuf=entries)
    return EncodeTable(buf, lo, hi)
