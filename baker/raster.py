"""UV-space rasterization on the OpenCL device (kernels/raster.cl)."""

from __future__ import annotations

import numpy as np

from .device import BufferPool, grid_1d
from .texel import fixed_triangles, triangle_texel_bounds


def tile_triangles(bounds: np.ndarray, height: int, x0: int, r0: int, tw: int, th: int):
    """(n,) int32 indices of triangles whose texel bounds touch the tile.

    bounds: (F, 4) int64 from texel.triangle_texel_bounds; the tile is image
    columns [x0, x0+tw) and rows [r0, r0+th) (row 0 = top)."""
    j_hi = height - 1 - r0
    j_lo = j_hi - th + 1
    hit = (
        (bounds[:, 1] >= x0)
        & (bounds[:, 0] <= x0 + tw - 1)
        & (bounds[:, 3] >= j_lo)
        & (bounds[:, 2] <= j_hi)
        & (bounds[:, 1] >= bounds[:, 0])
        & (bounds[:, 3] >= bounds[:, 2])
    )
    return np.nonzero(hit)[0].astype(np.int32)


class Rasterizer:
    """Holds one atlas' fixed-point triangles on the device; rasterizes tiles.

    uvs (V, 2) float64, faces (F, 3) int64, for a width x height image.
    """

    def __init__(self, device, uvs: np.ndarray, faces: np.ndarray, width: int, height: int):
        cl = device.cl
        self.device = device
        self.width, self.height = width, height
        self.fx = fixed_triangles(uvs, faces, width, height)
        self.bounds = triangle_texel_bounds(self.fx)
        self.n_tris = int(faces.shape[0])
        mf = cl.mem_flags
        self.fx_buf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=self.fx)
        # SUBPIXEL reaches the kernel with every build's defines (baker/abi.py)
        self.kernel = device.kernel("raster.cl", "raster_triangles")
        self.pool = BufferPool(device)

    def tile(self, x0: int = 0, r0: int = 0, tw: int | None = None, th: int | None = None):
        """(th, tw) int32 triangle id + 1 per texel, 0 = empty, row 0 = image row r0."""
        return self.tile_on_device(x0, r0, tw, th)[0]

    def tile_on_device(self, x0: int = 0, r0: int = 0, tw: int | None = None,
                       th: int | None = None):
        """tile()'s ids and the device buffer holding them (for the gutter
        kernel, so the ids need not go back to the device)."""
        cl = self.device.cl
        tw = self.width - x0 if tw is None else tw
        th = self.height - r0 if th is None else th
        out = np.zeros((th, tw), np.int32)
        mf = cl.mem_flags
        q = self.device.queue
        # zeroed on the device in a buffer kept from band to band: uploading
        # a host array of zeros and faulting in a fresh buffer each band cost
        # as much as the copy back (bench_gutter.py)
        id_buf = self.pool.get("ids", out.nbytes)
        cl.enqueue_fill_buffer(q, id_buf, np.int32(0), 0, out.nbytes)
        tris = tile_triangles(self.bounds, self.height, x0, r0, tw, th)
        if tris.size == 0:
            return out, id_buf
        list_buf = cl.Buffer(self.device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=tris)
        self.kernel(
            q, *grid_1d(tris.size),
            self.fx_buf, list_buf, np.int32(tris.size), np.int32(self.n_tris),
            np.int32(self.height), np.int32(x0), np.int32(r0), np.int32(tw), np.int32(th),
            id_buf,
        )
        cl.enqueue_copy(q, out, id_buf)
        return out, id_buf

def rasterize(device, uvs: np.ndarray, faces: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W) int32 triangle id + 1 per texel, 0 = empty texel, row 0 = top."""
    return Rasterizer(device, uvs, faces, width, height).tile()
