"""NumPy twin of kernels/preview.cl (float64 colour, float32 depth keys).

Coverage is the UV raster's reference (baker/reference/kernels.py ``_candidates``:
the same exact edge functions and tie rule) on the preview's sample grid;
the depth key is computed in float32 in the kernel's order (preview.cl is
built without contraction), so both pick the same triangle per sample.
Colours: bilinear texture lookup or the pattern's NumPy twin and the
interpolated vertex light, in float64.  Never imports OpenCL.
"""

from __future__ import annotations

import numpy as np

from ..preview.screen import SS, ScreenTriangles, resolve_samples
from ..texel import SUBPIXEL
from .kernels import _candidates


def _edges(fx: np.ndarray, t: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """(N, 3) int64 exact edge functions l_k (opposite corner k) of samples
    (px, py) fixed point in triangles t."""
    x, y = fx[t, 0::2], fx[t, 1::2]
    out = np.empty((t.size, 3), np.int64)
    for k, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):
        out[:, k] = (x[:, b] - x[:, a]) * (py - y[:, a]) - (y[:, b] - y[:, a]) * (px - x[:, a])
    return out


def sample_ids(tris: ScreenTriangles) -> np.ndarray:
    """(SS*H, SS*W) int32 nearest triangle + 1 per sample, 0 = background,
    row 0 at the top; ties in depth go to the highest index."""
    gw, gh = tris.samples
    key = np.full((gh, gw), np.inf, np.float32)
    ids = np.zeros((gh, gw), np.int32)
    depth = tris.depth.astype(np.float32)
    hits = []
    for t, i, j in _candidates(tris.fx, gw, gh):
        lf = _edges(tris.fx, t, i * SUBPIXEL + SUBPIXEL // 2,
                    j * SUBPIXEL + SUBPIXEL // 2).astype(np.float32)
        s = lf[:, 0] + lf[:, 1] + lf[:, 2]
        z = depth[t]
        d = np.maximum((lf[:, 0] * z[:, 0] + lf[:, 1] * z[:, 1] + lf[:, 2] * z[:, 2]) / s,
                       np.float32(0))
        rows = gh - 1 - j
        np.minimum.at(key, (rows, i), d)
        hits.append((t, rows, i, d))
    for t, rows, i, d in hits:
        win = d == key[rows, i]
        np.maximum.at(ids, (rows[win], i[win]), (t[win] + 1).astype(np.int32))
    return ids


def sample_weights(tris: ScreenTriangles, ids: np.ndarray):
    """Perspective-correct barycentrics of every covered sample.

    Returns (rows, cols, t, b): (N,) int64 sample row/column and triangle,
    b (N, 3) float64 weights of its corners."""
    gh = ids.shape[0]
    rows, cols = np.nonzero(ids)
    t = ids[rows, cols].astype(np.int64) - 1
    j = gh - 1 - rows
    lam = _edges(tris.fx, t, cols * SUBPIXEL + SUBPIXEL // 2,
                 j * SUBPIXEL + SUBPIXEL // 2).astype(np.float64)
    q = lam * tris.inv_w[t]
    return rows, cols, t, q / q.sum(axis=1, keepdims=True)


def bilinear(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """GL_LINEAR, clamp to edge: texture (TH, TW, >=3) display RGB, row 0 =
    largest v; uv (N, 2) float64 -> (N, 3) float64."""
    th, tw = texture.shape[:2]
    tex = np.asarray(texture[..., :3], np.float64)
    x, y = uv[:, 0] * tw - 0.5, uv[:, 1] * th - 0.5
    i, j = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    ax, ay = (x - i)[:, None], (y - j)[:, None]

    def at(ii, jj):
        return tex[th - 1 - np.clip(jj, 0, th - 1), np.clip(ii, 0, tw - 1)]

    lo = at(i, j) * (1 - ax) + at(i + 1, j) * ax
    hi = at(i, j + 1) * (1 - ax) + at(i + 1, j + 1) * ax
    return lo * (1 - ay) + hi * ay


def book_colors(tris: ScreenTriangles, t: np.ndarray, b: np.ndarray, params) -> np.ndarray:
    """(N, 3) float64 Listings 6.1/6.2 at samples with weights b (N, 3) in triangles t."""
    from ..patterns import pattern_of

    pattern = pattern_of(params)
    # pattern coordinates relative to whole periods, as the kernel reads them
    mc = np.einsum("nk,nki->ni", b, tris.mc[t])
    li = np.einsum("nk,nk->n", b, tris.light[t])
    w = pattern.point(pattern.pattern_space(mc, params), params)
    return pattern.albedo(np.asarray(w, np.float64), params) * li[:, None]


def render_reference(tris: ScreenTriangles, mode: str, params,
                     texture: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 4) float32 preview pixels, as PreviewRenderer.render."""
    ids = sample_ids(tris)
    rows, cols, t, b = sample_weights(tris, ids)
    if mode == "book":
        colors = book_colors(tris, t, b, params)
    else:
        uv = np.einsum("nk,nki->ni", b, tris.uv[t])
        colors = bilinear(texture, uv)
    h, w = tris.height, tris.width
    pix = (rows // SS) * w + cols // SS
    total = np.zeros((h * w, 3))
    np.add.at(total, pix, colors)
    count = np.bincount(pix, minlength=h * w).astype(np.float64)
    return resolve_samples(total.reshape(h, w, 3), count.reshape(h, w))
