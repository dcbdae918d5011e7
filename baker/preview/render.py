"""The preview on the OpenCL device (kernels/preview.cl): depth, ids, resolve.

The sample grid is processed in bands of whole pixel rows (at most
BAND_SAMPLES samples each, ~8 bytes a sample on the device), so memory stays
bounded at any preview size.  Geometry comes from baker/preview/draw.py
(``screen_triangles``); the NumPy twin is baker/reference/preview.py.
"""

from __future__ import annotations

import numpy as np

from ..device import grid_1d
from ..raster import tile_triangles
from ..shade import shade_defines
from ..texel import triangle_texel_bounds
from .screen import SS, ScreenTriangles

BAND_SAMPLES = 1 << 22
EMPTY_DEPTH = np.uint32(0xFFFFFFFF)


def preview_defines(params, mode: str) -> dict[str, object]:
    """-D options of kernels/preview.cl: SS, and for the book's view the
    pattern and lighting layout that shade.cl gets (SUBPIXEL comes with
    every build, baker/abi.py)."""
    d: dict[str, object] = {"SS": SS}
    if mode == "book":
        d.update(shade_defines(params, ()), PREVIEW_BOOK=True)
    return d


class PreviewRenderer:
    """One mesh's screen triangles on the device; renders the preview's
    pixels in either mode (``texture`` or ``book``) from one depth pass."""

    def __init__(self, device, tris: ScreenTriangles, params):
        self.device, self.tris, self.params = device, tris, params
        self.real = np.float64 if params.precision == "fp64" else np.float32
        self.n = int(tris.fx.shape[0])
        self.bounds = triangle_texel_bounds(tris.fx)
        self.bufs = {
            "fx": self._buf(tris.fx, np.int64),
            "depth": self._buf(tris.depth, np.float32),
            "inv_w": self._buf(tris.inv_w, np.float32),
            "uv": self._buf(tris.uv, np.float32),
            "mc": self._buf(tris.mc, self.real),
            "light": self._buf(tris.light, self.real),
        }
        self._ids: list[tuple[int, int, object]] | None = None

    def _buf(self, arr: np.ndarray, dtype):
        cl = self.device.cl
        # OpenCL has no 0-byte buffer: an empty mesh gets one zero element
        a = np.ascontiguousarray(arr if arr.size else np.zeros(1), dtype)
        return cl.Buffer(self.device.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                         hostbuf=a)

    def bands(self):
        """(first sample row, sample rows) of each band, top to bottom."""
        gw, gh = self.tris.samples
        rows = max(1, BAND_SAMPLES // (gw * SS)) * SS
        return [(r0, min(rows, gh - r0)) for r0 in range(0, gh, rows)]

    def sample_ids(self, r0: int, band_h: int):
        """The band's (band_h, grid_w) int32 nearest triangle + 1 per sample,
        on the device (the buffer; the kernels' twin: preview_reference)."""
        cl, ctx, q = self.device.cl, self.device.context, self.device.queue
        gw, gh = self.tris.samples
        zbuf = cl.Buffer(ctx, cl.mem_flags.READ_WRITE, band_h * gw * 4)
        ids = cl.Buffer(ctx, cl.mem_flags.READ_WRITE, band_h * gw * 4)
        cl.enqueue_fill_buffer(q, zbuf, EMPTY_DEPTH, 0, band_h * gw * 4)
        cl.enqueue_fill_buffer(q, ids, np.int32(0), 0, band_h * gw * 4)
        tris = tile_triangles(self.bounds, gh, 0, r0, gw, band_h)
        if tris.size:
            lst = cl.Buffer(ctx, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=tris)
            args = (self.bufs["fx"], self.bufs["depth"], lst, np.int32(tris.size),
                    np.int32(self.n), np.int32(gw), np.int32(gh), np.int32(r0),
                    np.int32(band_h), zbuf, ids)
            defines = preview_defines(self.params, "texture")
            for name in ("preview_depth", "preview_ids"):
                self.device.kernel("preview.cl", name, defines)(q, *grid_1d(tris.size), *args)
        return ids

    def render(self, mode: str, texture: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 4) float32 preview pixels: display RGB (unassociated) and
        coverage alpha.  texture: (TH, TW, 3) float32 display RGB, row 0 =
        largest v (mode ``texture``)."""
        if self._ids is None:  # the depth pass is shared by both modes
            self._ids = [(r0, bh, self.sample_ids(r0, bh)) for r0, bh in self.bands()]
        extra = self._mode_args(mode, texture)
        kernel = self.device.kernel("preview.cl", "preview_resolve",
                                    preview_defines(self.params, mode))
        w, h = self.tris.width, self.tris.height
        gw, gh = self.tris.samples
        out = np.empty((h, w, 4), np.float32)
        cl, q = self.device.cl, self.device.queue
        for r0, bh, ids in self._ids:
            band = np.empty((bh // SS, w, 4), np.float32)
            buf = cl.Buffer(self.device.context, cl.mem_flags.WRITE_ONLY, band.nbytes)
            kernel(q, (w, bh // SS), None, self.bufs["fx"], self.bufs["inv_w"], ids,
                   np.int32(self.n), np.int32(gw), np.int32(gh), np.int32(r0), np.int32(bh),
                   *extra, buf)
            cl.enqueue_copy(q, band, buf)
            out[r0 // SS : r0 // SS + bh // SS] = band
        return out

    def _mode_args(self, mode: str, texture: np.ndarray | None) -> tuple:
        """The resolve kernel's SAMPLE_ARGS for `mode`."""
        cl, ctx = self.device.cl, self.device.context
        mf = cl.mem_flags
        if mode == "book":
            from ..patterns import kernel_vector, pattern_of

            pvec = kernel_vector(pattern_of(self.params), self.params)
            p_buf = cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR,
                              hostbuf=np.ascontiguousarray(pvec, self.real))
            return self.bufs["mc"], self.bufs["light"], p_buf
        tex = np.ascontiguousarray(texture[..., :3], np.float32)
        t_buf = cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=tex)
        return self.bufs["uv"], t_buf, np.int32(tex.shape[1]), np.int32(tex.shape[0])

