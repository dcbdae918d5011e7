"""Gutter fill: texels outside the charts get colour so filtering shows no seams.

Within ``margin`` texels of a chart, a texel is shaded with the nearest
covered texel's triangle, its plane extended (``gutter_ids``): the brick
pattern then continues across the seam instead of smearing.  Whatever is
left beyond the margin is filled by push-pull (``push_pull``), which gives
smooth, finite colour everywhere at every mip level.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def gutter_ids(ids: np.ndarray, margin: int) -> np.ndarray:
    """(H, W) int32 ext ids: ids where covered (> 0); -(nearest triangle + 1)
    for empty texels within `margin` texels (Euclidean) of a covered one; 0 beyond.

    ids: (H, W) int32 triangle id + 1, 0 = empty texel."""
    ext = ids.astype(np.int32, copy=True)
    empty = ids == 0
    if margin <= 0 or not empty.any() or empty.all():
        return ext
    dist, (ri, ci) = ndimage.distance_transform_edt(
        empty, return_distances=True, return_indices=True
    )
    near = empty & (dist <= margin)
    ext[near] = -ids[ri[near], ci[near]]
    return ext


def _sum2x2(a: np.ndarray) -> np.ndarray:
    """Sums of 2 x 2 blocks over the first two axes (zero-padded to even sizes)."""
    h, w = a.shape[:2]
    if h % 2 or w % 2:
        p = np.zeros((h + h % 2, w + w % 2) + a.shape[2:], a.dtype)
        p[:h, :w] = a
        a = p
    out = a[0::2, 0::2] + a[1::2, 0::2]
    out += a[0::2, 1::2]
    out += a[1::2, 1::2]
    return out


def push_pull(color: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Fill unknown texels from a pyramid of known ones (in place and returned).

    color: (H, W, C) float32; known: (H, W) bool.  Known texels are unchanged;
    each unknown texel takes the coverage-weighted average of the coarsest
    level needed to reach known data, upsampled by pixel replication."""
    if known.all() or not known.any():
        return color
    levels = [(color * known[..., None], known.astype(np.float32))]
    while max(levels[-1][1].shape) > 1:
        c, w = levels[-1]
        levels.append((_sum2x2(c), _sum2x2(w)))
    # pull: from coarse to fine, fill zero-weight texels with the coarser average
    c, w = levels[-1]
    avg = c / np.maximum(w, 1e-30)[..., None]
    for c, w in reversed(levels[1:-1]):
        up = np.repeat(np.repeat(avg, 2, axis=0), 2, axis=1)[: c.shape[0], : c.shape[1]]
        here = c / np.maximum(w, 1e-30)[..., None]
        avg = np.where((w > 0)[..., None], here, up)
    # full resolution: known texels keep their colour, so only the unknown
    # ones are gathered from level 1 (no full-size division or select)
    rows, cols = np.nonzero(~known)
    color[rows, cols] = avg[rows // 2, cols // 2].astype(np.float32)
    return color
