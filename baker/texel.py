"""Texel-space conventions shared by the kernels' host code and the reference.

Texel (i, j) covers u in [i/W, (i+1)/W], v in [j/H, (j+1)/H]; its sample
point is the centre ((i + 1/2)/W, (j + 1/2)/H).  j counts up from v = 0, and
image row 0 is the top, so texel (i, j) lives in image row ``H - 1 - j``.
Coverage decisions use vertices snapped to 1/SUBPIXEL of a texel, so they
are exact integer arithmetic in the kernel and in NumPy alike.
"""

from __future__ import annotations

import numpy as np

SUBPIXEL = 256


def texel_coords(uvs: np.ndarray, width: int, height: int) -> np.ndarray:
    """(V, 2) float64 uv -> (V, 2) float64 continuous texel coordinates (u*W, v*H)."""
    return np.asarray(uvs, dtype=np.float64) * np.array([width, height], dtype=np.float64)


def fixed_triangles(uvs: np.ndarray, faces: np.ndarray, width: int, height: int) -> np.ndarray:
    """(F, 6) int64 snapped texel coordinates x0 y0 x1 y1 x2 y2 of each UV triangle,
    reordered counter-clockwise (clockwise UV triangles, e.g. mirrored charts,
    get vertices 1 and 2 swapped; coverage does not depend on the order)."""
    xy = np.rint(texel_coords(uvs, width, height) * SUBPIXEL).astype(np.int64)
    t = xy[faces]  # (F, 3, 2)
    area = (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (
        t[:, 2, 0] - t[:, 0, 0]
    )
    cw = area < 0
    t[cw] = t[cw][:, [0, 2, 1]]
    return np.ascontiguousarray(t.reshape(-1, 6))


def triangle_texel_bounds(fx: np.ndarray) -> np.ndarray:
    """(F, 4) int64 inclusive texel bounds i_lo, i_hi, j_lo, j_hi of the texel
    centres inside each fixed-point triangle's bounding box (may be empty)."""
    s, half = SUBPIXEL, SUBPIXEL // 2
    x = fx[:, 0::2]
    y = fx[:, 1::2]
    i_lo = -((-(x.min(1) - half)) // s)  # ceil
    i_hi = (x.max(1) - half) // s
    j_lo = -((-(y.min(1) - half)) // s)
    j_hi = (y.max(1) - half) // s
    return np.stack([i_lo, i_hi, j_lo, j_hi], axis=1)
