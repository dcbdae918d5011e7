"""The sRGB decode's halves as a table (kernels/encode.cl -DENC_TABLE).

The EXR encode turns each display value x into the half of its linear value,
``half(srgb_decode(x))``, and the decode's power costs about 20 ns a value
on a CPU device (double-precision Newton steps, see encode.cl).  On the
power branch, x in (0.04045, 1], that composite is a monotone step function
of x's float bits with ~8600 steps, so the device finds each step's first
float once (``enc_thresholds``: bisection with the exact decode, ~10 ms)
and the encode then reads the half off the table: the same bits as the
decode by construction, wherever the decode is monotone, which
tests/test_encode.py checks for every float in the range.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

# floats a bucket of the coarse index spans, and the thresholds one may hold:
# consecutive thresholds are >= 2^10.8 floats apart (the decode's log-slope
# is <= 2.4 / 1.055 and a half's relative step >= 2^-11), so a 2^10 bucket
# holds at most one; the host checks the table it built against ENC_STEPS
ENC_SHIFT = 10
ENC_STEPS = 2
_LO = np.float32(0.04045).view(np.uint32)  # the linear branch ends here (<= lo)
_HI = np.float32(1.0).view(np.uint32)
_SENTINEL = np.uint32(0xFFFFFFFF)


@dataclass
class EncodeTable:
    """The table on the device: thr (n + ENC_STEPS,) uint32 thresholds then
    sentinels, coarse (buckets,) uint16 thresholds <= each bucket's start;
    lo, hi the float bits it covers ((lo, hi]); h0 the half bits at lo + 1."""

    thr_buf: object
    coarse_buf: object
    lo: int
    hi: int
    h0: int

    def args(self) -> tuple:
        """The encode kernel's trailing arguments (-DENC_TABLE)."""
        return (self.thr_buf, self.coarse_buf, np.uint32(self.lo), np.uint32(self.hi),
                np.uint16(self.h0))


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
        defines.update(ENC_TABLE=True, ENC_SHIFT=ENC_SHIFT, ENC_STEPS=ENC_STEPS)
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


def _build(device) -> EncodeTable:
    from .errors import BakeInternalError

    lo, hi = int(_LO), int(_HI)
    h0, h_hi = int(decoded_halves(device, lo + 1, 1)[0]), int(decoded_halves(device, hi, 1)[0])
    thr = thresholds(device, lo + 1, hi, h0, h_hi - h0)
    starts = lo + (np.arange(((hi - lo) >> ENC_SHIFT) + 1, dtype=np.int64) << ENC_SHIFT)
    coarse = np.searchsorted(thr, starts, side="right")
    per_bucket = np.diff(np.append(coarse, thr.size))
    if thr.size and (np.any(np.diff(thr.astype(np.int64)) <= 0) or per_bucket.max() > ENC_STEPS):
        # not monotone or denser than assumed: the table would be wrong
        raise BakeInternalError("sRGB decode table: thresholds out of order or too dense")
    cl = device.cl
    mf = cl.mem_flags
    padded = np.concatenate([thr, np.full(ENC_STEPS, _SENTINEL, np.uint32)])
    thr_buf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=padded)
    coarse_buf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR,
                           hostbuf=coarse.astype(np.uint16))
    return EncodeTable(thr_buf, coarse_buf, lo, hi, h0)
