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
    for empty texels within `margin` texels of a covered one; 0 beyond.

    ids: (H, W) int32 triangle id + 1, 0 = empty texel.  Distance is the
    chessboard distance (max(|di|, |dj|)): the gutter is a square dilation,
    which is what box-filtered mip levels and bilinear taps reach."""
    ext = ids.astype(np.int32, copy=True)
    empty = ids == 0
    if margin <= 0 or not empty.any() or empty.all():
        return ext
    dist, (ri, ci) = ndimage.distance_transform_cdt(
        empty, metric="chessboard", return_distances=True, return_indices=True
    )
    near = empty & (dist <= margin)
    ext[near] = -ids[ri[near], ci[near]]
    return ext


def push_pull(color: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Fill unknown texels from a pyramid of known ones (in place and returned).

    color: (H, W, C) float32; known: (H, W) bool.  Known texels are unchanged;
    each unknown texel takes the average of the known texels in the smallest
    enclosing 2^k x 2^k block that has any (the "pull" of push-pull)."""
    if known.all() or not known.any():
        return color
    w = known.astype(np.float32)
    c = color * w[..., None]  # a float mask multiplies 2x faster than a bool one
    sums = []
    while True:
        h2, w2 = (c.shape[0] + 1) // 2, (c.shape[1] + 1) // 2
        if c.shape[0] % 2 or c.shape[1] % 2:  # pad to even with zero weight
            c = np.pad(c, ((0, h2 * 2 - c.shape[0]), (0, w2 * 2 - c.shape[1]), (0, 0)))
            w = np.pad(w, ((0, h2 * 2 - w.shape[0]), (0, w2 * 2 - w.shape[1])))
        # strided adds: much faster than reshape(...).sum(axis=(1, 3))
        c = c[0::2, 0::2] + c[1::2, 0::2] + c[0::2, 1::2] + c[1::2, 1::2]
        w = w[0::2, 0::2] + w[1::2, 0::2] + w[0::2, 1::2] + w[1::2, 1::2]
        sums.append((c, w))
        if h2 == 1 and w2 == 1:
            break
    # pull, coarse to fine, on the (small) levels only
    avg = sums[-1][0] / np.maximum(sums[-1][1], 1e-30)[..., None]
    for c, w in reversed(sums[:-1]):
        up = np.repeat(np.repeat(avg, 2, axis=0), 2, axis=1)[: c.shape[0], : c.shape[1]]
        avg = np.where((w > 0)[..., None], c / np.maximum(w, 1e-30)[..., None], up)
    rows, cols = np.nonzero(~known)
    color[rows, cols] = avg[rows >> 1, cols >> 1]
    return color
