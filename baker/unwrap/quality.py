"""Quality of a UV atlas, as the unwrap benchmark and tests measure it.

Every function takes uvs (V, 2) float64 in [0, 1] (OBJ convention), faces
(F, 3) int64, and where needed positions (V, 3) float64 of the same vertices.
"""

from __future__ import annotations

import numpy as np


def _areas(uvs: np.ndarray, faces: np.ndarray, positions: np.ndarray,
           width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """(F,) float64 UV areas in texels, (F,) float64 3D areas."""
    t = uvs[faces] * (width, height)
    a2 = 0.5 * np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                      - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    p = positions[faces]
    a3 = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    return a2, a3


def _weighted_percentile(x: np.ndarray, w: np.ndarray, q: float) -> float:
    order = np.argsort(x, kind="stable")
    c = np.cumsum(w[order])
    k = min(int(np.searchsorted(c, q / 100.0 * c[-1])), x.size - 1)
    return float(x[order][k])


def covered_fraction(uvs: np.ndarray, faces: np.ndarray, width: int, height: int) -> float:
    """Fraction of the W x H texel centres inside some UV triangle (exact
    raster up to 4096^2; beyond, the UV area, which it matches when no two
    triangles overlap, to within the charts' boundary texels)."""
    if width * height <= 4096 * 4096:
        from ..reference.kernels import raster_reference

        return float((raster_reference(uvs, faces, width, height) > 0).mean())
    t = uvs[faces]
    return float(0.5 * np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                              - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])).sum())


def texel_density(uvs: np.ndarray, faces: np.ndarray, positions: np.ndarray,
                  width: int, height: int) -> float:
    """Area-weighted mean texels per modeling unit (square root of texel
    area per unit area)."""
    a2, a3 = _areas(uvs, faces, positions, width, height)
    ok = a3 > 0
    return float((np.sqrt(a2[ok] / a3[ok]) * a3[ok]).sum() / max(a3[ok].sum(), 1e-300))


def density_spread(uvs: np.ndarray, faces: np.ndarray, positions: np.ndarray,
                   width: int, height: int) -> float:
    """90th / 10th area-weighted percentile of per-triangle texels per unit area."""
    a2, a3 = _areas(uvs, faces, positions, width, height)
    ok = a3 > 0
    d = a2[ok] / a3[ok]
    lo = _weighted_percentile(d, a3[ok], 10.0)
    return _weighted_percentile(d, a3[ok], 90.0) / lo if lo > 0 else float("inf")


def anisotropy(uvs: np.ndarray, faces: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(F,) float64 ratio of the singular values (>= 1) of each triangle's
    UV -> 3D Jacobian; inf for a triangle collapsed in UV."""
    t, p = uvs[faces], positions[faces]
    duv = np.stack([t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]], axis=2)  # (F, 2, 2) columns
    dp = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # (F, 3, 2)
    det = duv[:, 0, 0] * duv[:, 1, 1] - duv[:, 0, 1] * duv[:, 1, 0]
    inv = np.stack([np.stack([duv[:, 1, 1], -duv[:, 0, 1]], -1),
                    np.stack([-duv[:, 1, 0], duv[:, 0, 0]], -1)], 1)
    inv = inv / np.where(det == 0, np.inf, det)[:, None, None]
    s = np.linalg.svd(dp @ inv, compute_uv=False)  # (F, 2)
    return np.where(s[:, 1] > 0, s[:, 0] / np.where(s[:, 1] > 0, s[:, 1], 1.0), np.inf)


def mean_anisotropy(uvs: np.ndarray, faces: np.ndarray, positions: np.ndarray) -> float:
    """Area-weighted mean of ``anisotropy`` over triangles with a finite value."""
    a = anisotropy(uvs, faces, positions)
    _, a3 = _areas(uvs, faces, positions, 1, 1)
    ok = np.isfinite(a) & (a3 > 0)
    return float((a[ok] * a3[ok]).sum() / max(a3[ok].sum(), 1e-300))
