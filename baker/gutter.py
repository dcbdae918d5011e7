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
        h2, w2 = (c.shape[0] + 1) // 2, (c.shape[1] + 1) // 2
        cp = np.zeros((h2 * 2, w2 * 2, c.shape[2]), np.float32)
        wp = np.zeros((h2 * 2, w2 * 2), np.float32)
        cp[: c.shape[0], : c.shape[1]] = c
        wp[: w.shape[0], : w.shape[1]] = w
        cs = cp.reshape(h2, 2, w2, 2, -1).sum(axis=(1, 3))
        ws = wp.reshape(h2, 2, w2, 2).sum(axis=(1, 3))
        levels.append((cs, ws))
    # pull: from coarse to fine, fill zero-weight texels with the coarser average
    c, w = levels[-1]
    avg = c / np.maximum(w, 1e-30)[..., None]
    for c, w in reversed(levels[:-1]):
        up = np.repeat(np.repeat(avg, 2, axis=0), 2, axis=1)[: c.shape[0], : c.shape[1]]
        here = c / np.maximum(w, 1e-30)[..., None]
        avg = np.where((w > 0)[..., None], here, up)
    out = np.where(known[..., None], color, avg.astype(np.float32))
    color[...] = out
    return color
