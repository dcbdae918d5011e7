"""Gutter ids on the OpenCL device (kernels/gutter.cl): the same ext ids as
baker/reference/gutter.py ``gutter_ids``, ties included, for cold bakes."""

from __future__ import annotations

import numpy as np

from .device import BufferPool

# Columns per work-item: wide enough that the apron (margin columns each
# side, scanned twice) costs little, narrow enough for a few dozen strips a
# band so every core has work.
_MIN_STRIP = 128
_STRIPS = 32


def strip_width(width: int, margin: int) -> int:
    """Columns per work-item for an image `width` wide."""
    return max(_MIN_STRIP, 8 * margin, -(-width // _STRIPS))


class DeviceGutter:
    """Assigns the gutter of (h, w) id tiles on the device; scratch buffers
    are kept from one band to the next (BufferPool)."""

    def __init__(self, device):
        self.device = device
        self.kernel = device.kernel("gutter.cl", "gutter_strips")
        self.pool = BufferPool(device)

    def ext(self, ids, h: int, w: int, margin: int, strip_w: int | None = None) -> np.ndarray:
        """(h, w) int32 ext ids of `ids`: an (h, w) int32 array, or a device
        buffer holding one (the raster's, so the ids need not travel back
        and forth).  strip_w: columns per work-item (tests make it small)."""
        cl = self.device.cl
        q = self.device.queue
        ext = np.empty((h, w), np.int32)
        if h == 0 or w == 0:
            return ext
        if isinstance(ids, np.ndarray):
            ids_buf = self.pool.get("ids", ids.nbytes)
            cl.enqueue_copy(q, ids_buf, np.ascontiguousarray(ids, np.int32))
        else:
            ids_buf = ids
        strip_w = strip_width(w, margin) if strip_w is None else strip_w
        n_strips = -(-w // strip_w)
        scratch_w = min(w, strip_w + 2 * margin)
        texels = n_strips * h * scratch_w
        dist = self.pool.get("dist", 2 * texels)
        tri = self.pool.get("tri", 4 * texels)
        out = self.pool.get("ext", ext.nbytes)
        self.kernel(q, (n_strips,), None, ids_buf, np.int32(h), np.int32(w), np.int32(margin),
                    np.int32(strip_w), np.int32(scratch_w), dist, tri, out)
        cl.enqueue_copy(q, ext, out)
        return ext
