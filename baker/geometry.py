"""Where each texel's triangle comes from, band by band: rasterized with its
gutter (and stored in the cache as it goes), or read back from the cache.

Both sources hand the pipeline two arrays per band of rows: ``ext``
(rows, W) int32 ext ids (> 0 covered by triangle ext - 1, < 0 a gutter texel
continuing triangle -ext - 1, 0 empty; see kernels/brick.cl) and ``ids``
(rows, W) int32, triangle id + 1, 0 = empty texel, which is always
``max(ext, 0)``: a cache hit hands None for it (made where it is needed; a
warm bake that only writes a texture needs none).
"""

from __future__ import annotations

import numpy as np

from .gutter import DeviceGutter
from .raster import Rasterizer
from .timing import StageClock


class RasterizedIds:
    """Rasterize each band with a halo of ``margin`` rows (the gutter of a
    band's texels may continue a triangle covering a texel of the next band),
    assign the gutter, and hand the band to the cache writer if there is one."""

    stages = {"raster": "ran", "gutter": "ran"}

    def __init__(self, device, uvmesh, width: int, height: int, margin: int, store,
                 clock: StageClock):
        self.height, self.width, self.margin = height, width, margin
        self.store, self.clock = store, clock
        with clock("raster"):
            self.rasterizer = Rasterizer(device, uvmesh.uvs, uvmesh.faces, width, height)
        with clock("gutter"):
            self.gutter = DeviceGutter(device)

    def band(self, r0: int, rows: int) -> tuple[np.ndarray, np.ndarray]:
        h0, h1 = max(0, r0 - self.margin), min(self.height, r0 + rows + self.margin)
        with self.clock("raster"):
            ids_halo, id_buf = self.rasterizer.tile_on_device(0, h0, self.width, h1 - h0)
        with self.clock("gutter"):
            # the same ext ids as gutter.gutter_ids(ids_halo, margin), ties
            # included (kernels/gutter.cl), from the raster's device buffer
            ext_halo = self.gutter.ext(id_buf, h1 - h0, self.width, self.margin)
        core = slice(r0 - h0, r0 - h0 + rows)
        ids, ext = ids_halo[core], ext_halo[core]
        if self.store is not None:
            with self.clock("cache"):
                self.store.write_band(r0, ext)
        return ids, ext

    def commit(self) -> None:
        """Every band is read: store them, and let the device buffers go."""
        self.rasterizer.pool.clear()
        self.gutter.pool.clear()
        if self.store is not None:
            with self.clock("cache"):
                self.store.commit()
            self.store = None

    def abort(self) -> None:
        if self.store is not None:
            self.store.abort()
            self.store = None


class CachedIds:
    """The ext ids of a cache hit (a read-only memory map), read band by band
    so a warm bake's memory stays bounded."""

    stages = {"raster": "cached", "gutter": "ran (fill only; gutter ids cached)"}

    def __init__(self, ext: np.ndarray, clock: StageClock):
        self.ext, self.clock = ext, clock

    def band(self, r0: int, rows: int) -> tuple[None, np.ndarray]:
        """(None, ext): ext the band's rows of the map itself, read-only and
        C-contiguous (no copy: the device upload reads the page cache)."""
        return None, self.ext[r0 : r0 + rows]

    def commit(self) -> None:
        pass

    def abort(self) -> None:
        pass
