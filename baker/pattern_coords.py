"""Pattern coordinates and the object's frame: the transforms a bake derives
from its parameters and, for the fits, from the mesh.  No OpenCL here: the
kernels' host code (baker/shade.py), the reference and the ground truth all
use it.

Pattern coordinates (docs/conventions.md "Pattern coordinates"; the book's
section 6.4 "uniform variable ... to scale the modeling coordinates") are
what the pattern reads:
    P = pattern_scale * (pattern_matrix . x),   x the modeling position,
an affine map (4 x 4, row-major, last row 0 0 0 1).  Lighting stays in
modeling / eye coordinates.  ``--bricks-across N`` folds one more uniform
scale into pattern_scale at bake time (:func:`fit_params`): the object's
largest extent in pattern coordinates then spans N periods of the pattern
in x (N bricks: BrickSize scaled by extent / (N BrickSize.x), its
proportions kept).

``--frame auto`` replaces the modelview, at bake time, by the one that
puts the object's bounding sphere at the origin scaled to radius 1, then
translate(0, 0, -5): where the book's objects sit before its light at eye
(0, 0, 4).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .errors import BakeInputError
from .patterns import pattern_of

IDENTITY16 = tuple(float(v) for v in np.eye(4).reshape(-1))
BOOK_DISTANCE = 5.0  # the book's modelview: translate(0, 0, -5)


def pattern_transform(params: Any) -> np.ndarray:
    """(4, 4) float64 modeling -> pattern coordinates (scale after matrix)."""
    m = np.asarray(params.pattern_matrix, np.float64).reshape(4, 4).copy()
    m[:3] *= float(params.pattern_scale)
    return m


def is_identity(params: Any) -> bool:
    """True when pattern coordinates are the modeling coordinates (the book's)."""
    return float(params.pattern_scale) == 1.0 and tuple(params.pattern_matrix) == IDENTITY16


def to_pattern_points(x: np.ndarray, params: Any) -> np.ndarray:
    """(N, 3) float64 modeling positions -> (N, 3) float64 pattern coordinates
    (the same array when the transform is the identity: no rounding added)."""
    x = np.asarray(x, np.float64)
    if is_identity(params):
        return x
    m = pattern_transform(params)
    return np.einsum("ij,nj->ni", m[:3, :3], x) + m[:3, 3]


def to_pattern_vectors(v: np.ndarray, params: Any) -> np.ndarray:
    """(N, 3) float64 modeling displacements (footprint edges) -> (N, 3)
    pattern-coordinate displacements (the linear part only)."""
    v = np.asarray(v, np.float64)
    if is_identity(params):
        return v
    return np.einsum("ij,nj->ni", pattern_transform(params)[:3, :3], v)


def cell_origins(points: np.ndarray, period: np.ndarray) -> np.ndarray:
    """(N, 3) float64 whole-period pattern origins near (N, 3) points;
    period (3,) float64, 0 where the pattern has none (origin 0 there)."""
    o = np.zeros_like(points)
    for axis in range(3):
        if period[axis] > 0:
            o[:, axis] = np.round(points[:, axis] / period[axis]) * period[axis]
    return o


def bounding_sphere(positions: np.ndarray) -> tuple[np.ndarray, float]:
    """The smallest sphere around (V, 3) float64 positions: centre (3,), radius."""
    from trimesh import nsphere

    pts = np.unique(np.asarray(positions, np.float64), axis=0)
    if len(pts) == 1:
        return pts[0], 0.0
    centre, radius = nsphere.minimum_nsphere(pts)
    return np.asarray(centre, np.float64), float(radius)


def auto_modelview(positions: np.ndarray) -> tuple[float, ...]:
    """translate(0, 0, -5) . scale(1 / r) . translate(-centre) of the bounding
    sphere of (V, 3) positions, row-major 16 numbers."""
    centre, radius = bounding_sphere(positions)
    if not (radius > 0) or not np.isfinite(radius):
        raise BakeInputError("--frame auto: the mesh has no extent (all its vertices coincide)")
    m = np.eye(4)
    m[:3, :3] /= radius
    m[:3, 3] = -centre / radius + np.array([0.0, 0.0, -BOOK_DISTANCE])
    return tuple(float(v) for v in m.reshape(-1))


def fit_scale(params: Any, positions: np.ndarray) -> float:
    """The pattern_scale that makes the object's largest extent in pattern
    coordinates span params.bricks_across periods of the pattern in x."""
    pc = to_pattern_points(positions, params)
    extent = float(np.ptp(pc, axis=0).max()) if len(pc) else 0.0
    if not (extent > 0) or not np.isfinite(extent):
        raise BakeInputError("--bricks-across: the mesh has no extent in pattern coordinates")
    pattern = pattern_of(params)
    # what one "brick" is: the pattern's across() (a file's @feature), else its x period
    across = getattr(pattern, "across", None)
    brick = float(across(params) if across else pattern.period(params)[0])
    return float(params.pattern_scale) * params.bricks_across * brick / extent


def fit_params(params: Any, positions: np.ndarray) -> Any:
    """params with the mesh-dependent fits applied (idempotent): frame auto
    -> its modelview (frame back to "modelview"), bricks_across -> folded
    into pattern_scale (bricks_across cleared).  positions: (V, 3) float64."""
    changes: dict[str, Any] = {}
    if params.frame == "auto":
        changes.update(frame="modelview", modelview=auto_modelview(positions))
    if params.bricks_across is not None:
        changes.update(pattern_scale=fit_scale(params, positions), bricks_across=None)
    return dataclasses.replace(params, **changes) if changes else params


def fit_report(requested: Any, used: Any) -> dict[str, list[float]]:
    """What the fits chose, for headers: {"modelview": 16 numbers} when the
    frame was fitted, {"pattern_transform": 16 numbers} when the bricks were."""
    out: dict[str, list[float]] = {}
    if requested.frame == "auto":
        out["modelview"] = [float(v) for v in used.modelview]
    if requested.bricks_across is not None:
        out["pattern_transform"] = [float(v) for v in pattern_transform(used).reshape(-1)]
    return out
