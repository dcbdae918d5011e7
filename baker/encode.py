"""A band's texture pixels made on the device and handed over in blocks of
rows as they are ready (kernels/encode.cl; the blocking, whole-tile form is
baker/shade.py encode_tile, which the kernel tests use).

Nothing here waits for the device: each block of rows is encoded and copied
to the host by commands enqueued behind the band's shading and fill, and
its ``ready()`` (called on the encoder thread, baker/io/textures.py) waits for
that block alone.  So OpenImageIO starts compressing a band's first rows
while the device still encodes its last ones, and the device shades the
next band while OpenImageIO compresses this one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .errors import BakeInternalError

# rows a block of the encode covers (a whole number of EXR zip blocks, 16 rows)
BLOCK_ROWS = 256


@dataclass
class EncodedBlock:
    """Rows r0 : r0 + pixels.shape[0] of the texture file's pixels.

    pixels: (rows, W, C) array of the file's dtype, a map of the device's
    buffer (no copy), filled once ``ready()`` has returned; ready() also
    raises BakeInternalError when the rows hold a non-finite texel (nothing
    of them is written then); ``release()`` unmaps them once written."""

    r0: int
    pixels: np.ndarray
    ready: Callable[[], None]
    release: Callable[[], None]


class NonFiniteBlock(BakeInternalError):
    """A block of rows holding a non-finite texel: rows r0 : r0 + rows."""

    def __init__(self, r0: int, rows: int):
        super().__init__("refusing to write non-finite values in color")
        self.r0, self.rows = r0, rows


class BandEncoder:
    """Encodes bands for one texture into two device buffers used in turn
    (the writer holds at most one band queued while the next is encoded:
    textures.TextureSink flushes before each band), mapped for the writer
    block by block, and sums the bands' counts (covered texels, covered
    texels with no light).

    encoding: a textures.DeviceEncoding; width: the image's.  The first
    band sizes the buffers: later bands may not have more rows (bands.bands)."""

    def __init__(self, device, encoding, width: int, interruptible: bool = False):
        """interruptible: the writer waits for a block by polling
        (device.wait_event), as for a user's pattern file, which may not return."""
        self.device, self.encoding, self.width = device, encoding, width
        self.interruptible = interruptible
        self.chunks = -(-width // encoding.defines()["ENC_CHUNK"])
        self.kernel = device.kernel("encode.cl", "encode", encoding.defines())
        self.table = ()
        if encoding.uses_table:
            from .encode_table import encode_table

            self.table = encode_table(device).args()
        self.row_bytes = width * encoding.channels * np.dtype(encoding.dtype).itemsize
        self.max_rows = 0
        self.stats: list[np.ndarray] = []
        self.bands = 0
        self.covered = self.dark = 0

    def _buffers(self, rows: int, pool) -> tuple[object, np.ndarray]:
        """This band's device buffer of pixels and host array of (rows,
        chunks, 4) int32 per work-item counts (summed here: no atomics)."""
        if not self.max_rows:
            self.max_rows = rows
            self.stats = [np.empty((rows, self.chunks, 4), np.int32) for _ in range(2)]
        if rows > self.max_rows:
            raise BakeInternalError("a band has more rows than the first")
        side = self.bands % 2
        self.bands += 1
        return (pool.get(f"encoded {side}", self.max_rows * self.row_bytes),
                self.stats[side][:rows])

    def enqueue(self, color_buf, id_buf, r0: int, rows: int, pool) -> list[EncodedBlock]:
        """Enqueue the encode of a band behind what the queue holds.

        color_buf: (rows, W, 4) float32 display RGB + coverage (filled) on
        the device; id_buf: (rows, W) int32 ext ids (> 0 covered); pool: a
        device.BufferPool for the device-side buffers.  Returns the band's
        blocks, top first."""
        cl, q, w = self.device.cl, self.device.queue, self.width
        pix_buf, stats = self._buffers(rows, pool)
        stat_buf = pool.get("stats", self.max_rows * stats[0].nbytes)
        shape = (w, self.encoding.channels)
        blocks = []
        for b0 in range(0, rows, BLOCK_ROWS):
            b1 = min(rows, b0 + BLOCK_ROWS)
            self.kernel(q, (self.chunks, b1 - b0), None, color_buf, id_buf, np.int32(w),
                        pix_buf, stat_buf, *self.table, global_offset=(0, b0))
            pixels, mapped = cl.enqueue_map_buffer(
                q, pix_buf, cl.map_flags.READ, b0 * self.row_bytes, (b1 - b0, *shape),
                self.encoding.dtype, is_blocking=False)
            counted = cl.enqueue_copy(q, stats[b0:b1], stat_buf,
                                      src_offset=b0 * stats[0].nbytes, is_blocking=False)
            blocks.append(EncodedBlock(r0 + b0, pixels, self._ready([mapped, counted],
                                                                    stats[b0:b1], r0 + b0),
                                       self._release(pixels)))
        return blocks

    def _release(self, pixels: np.ndarray):
        queue = self.device.queue
        return lambda: pixels.base.release(queue)

    def _ready(self, events: list, stats: np.ndarray, r0: int):
        def ready() -> None:
            for ev in events:
                if self.interruptible:
                    from .device import wait_event

                    wait_event(ev)
                else:
                    ev.wait()
            covered, dark, bad = (int(v) for v in stats.reshape(-1, 4)[:, :3].sum(0, np.int64))
            if bad:
                raise NonFiniteBlock(r0, stats.shape[0])
            self.covered += covered
            self.dark += dark

        return ready
