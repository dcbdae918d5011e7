"""Gutter fill: texels outside the charts get colour so filtering shows no seams.

Within ``margin`` texels of a chart, a texel is shaded with the nearest
covered texel's triangle, its plane extended (``gutter_ids``): the brick
pattern then continues across the seam instead of smearing.  Whatever is
left beyond the margin is filled by push-pull (``push_pull``), which gives
smooth, finite colour everywhere at every mip level.
"""

from __future__ import annotations

import numpy as np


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
    # imported here: scipy.ndimage costs ~0.2 s of start-up, and a warm bake
    # (gutter ids from the cache) never gets here
    from scipy import ndimage

    dist, (ri, ci) = ndimage.distance_transform_cdt(
        empty, metric="chessboard", return_distances=True, return_indices=True
    )
    near = empty & (dist <= margin)
    ext[near] = -ids[ri[near], ci[near]]
    return ext


def push_pull(color: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Fill unknown texels from a pyramid of known ones (in place and returned).

    color: (H, W, C) float32 (a strided view, e.g. the RGB of an RGBA image,
    is fine); known: (H, W) bool.  Known texels are unchanged; each unknown
    texel takes the average of the known texels in the smallest enclosing
    2^k x 2^k block that has any (the "pull" of push-pull).

    The full-resolution passes are the first 2x2 reduction and the final
    fill; both avoid full-size temporaries (row chunks, and a broadcast copy
    into a (H/2, 2, W/2, 2, C) view), which makes them several times faster
    than a masked product and a gather/scatter, with the same float32 sums."""
    if known.all() or not known.any():
        return color
    h, w, nc = color.shape
    wk = known.astype(np.float32)
    c, wsum = _reduce_first(color, wk)
    sums = [(c, wsum)]
    while sums[-1][1].shape != (1, 1):
        c, wl = sums[-1]
        h2, w2 = (c.shape[0] + 1) // 2, (c.shape[1] + 1) // 2
        if c.shape[0] % 2 or c.shape[1] % 2:  # pad to even with zero weight
            c = np.pad(c, ((0, h2 * 2 - c.shape[0]), (0, w2 * 2 - c.shape[1]), (0, 0)))
            wl = np.pad(wl, ((0, h2 * 2 - wl.shape[0]), (0, w2 * 2 - wl.shape[1])))
        # strided adds: much faster than reshape(...).sum(axis=(1, 3))
        c = c[0::2, 0::2] + c[1::2, 0::2] + c[0::2, 1::2] + c[1::2, 1::2]
        wl = wl[0::2, 0::2] + wl[1::2, 0::2] + wl[0::2, 1::2] + wl[1::2, 1::2]
        sums.append((c, wl))
    # pull, coarse to fine, on the (small) levels only
    avg = sums[-1][0] / np.maximum(sums[-1][1], 1e-30)[..., None]
    for c, wl in reversed(sums[:-1]):
        up = np.repeat(np.repeat(avg, 2, axis=0), 2, axis=1)[: c.shape[0], : c.shape[1]]
        avg = np.where((wl > 0)[..., None], c / np.maximum(wl, 1e-30)[..., None], up)
    # avg: (ceil(H/2), ceil(W/2), C), the fill of each 2x2 block of texels
    unknown = ~known
    if h % 2 == 0 and w % 2 == 0:
        s0, s1, s2 = color.strides  # a view of color whatever its strides
        blocks = np.lib.stride_tricks.as_strided(
            color, (h // 2, 2, w // 2, 2, nc), (2 * s0, s0, 2 * s1, s1, s2))
        np.copyto(blocks, avg[:, None, :, None, :],
                  where=unknown.reshape(h // 2, 2, w // 2, 2)[..., None])
    else:
        rows, cols = np.nonzero(unknown)
        color[rows, cols] = avg[rows >> 1, cols >> 1]
    return color


_CHUNK_ROWS = 64  # output rows of the first reduction per step (cache-sized temporaries)


def _reduce_first(color: np.ndarray, wk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first 2x2 reduction of push-pull: (ceil(H/2), ceil(W/2), C) float32
    sums of color * wk and (ceil(H/2), ceil(W/2)) float32 sums of wk over each
    block (odd sizes padded with zero weight), added in the order
    (0,0) + (1,0) + (0,1) + (1,1).  color: (H, W, C) float32, wk: (H, W) float32."""
    h, w, nc = color.shape
    h2, w2 = (h + 1) // 2, (w + 1) // 2
    if h % 2 or w % 2:
        cp = np.zeros((h2 * 2, w2 * 2, nc), np.float32)
        cp[:h, :w] = color
        wp = np.zeros((h2 * 2, w2 * 2), np.float32)
        wp[:h, :w] = wk
        color, wk = cp, wp
    c = np.empty((h2, w2, nc), np.float32)
    wsum = np.empty((h2, w2), np.float32)
    tmp = np.empty((min(_CHUNK_ROWS, h2), w2, nc), np.float32)
    for a in range(0, h2, _CHUNK_ROWS):
        b = min(h2, a + _CHUNK_ROWS)
        cc, ww = color[2 * a : 2 * b], wk[2 * a : 2 * b]
        acc, t = c[a:b], tmp[: b - a]
        np.multiply(cc[0::2, 0::2], ww[0::2, 0::2, None], out=acc)
        for di, dj in ((1, 0), (0, 1), (1, 1)):
            np.multiply(cc[di::2, dj::2], ww[di::2, dj::2, None], out=t)
            acc += t
        ws = wsum[a:b]
        np.add(ww[0::2, 0::2], ww[1::2, 0::2], out=ws)
        ws += ww[0::2, 1::2]
        ws += ww[1::2, 1::2]
    return c, wsum
