"""A checkerboard, the pattern that lives only in the tests: one module and
its OpenCL source beside it (checker.cl), registered by tests/conftest.py,
so the conformance suite (tests/test_pattern_conformance.py) runs on it as
on the package's patterns.

It is the 2D pulse train (baker/patterns/_pulse.py, kernels/pulse2.h) with
fractions (1/2, 1) and a row shift of 1/2: pattern space is q = xy /
BrickSize, squares BrickSize.x / 2 by BrickSize.y, weight 1 in BrickColor,
0 in MortarColor.  It shares the brick's Params (registered after the table
is built, it may use only parameters the table has).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baker.patterns import _pulse, brick

NAME = "checker"
SOURCE = "checker.cl"
PARAMS = (brick.BRICK_COLOR, brick.MORTAR_COLOR, brick.BRICK_SIZE)
PCT = (0.5, 1.0)  # a pulse half a cell wide, rows without a gap
SHIFT = 0.5  # odd rows shifted by half a cell: the squares alternate
FEATURE = "a square"
SIZE_FLAGS = ("--brick-size",)
albedo = brick.albedo  # the brick's two colours: Listing 6.2's mix
albedo_range = brick.albedo_range


def defines(params: Any) -> dict[str, object]:
    return _pulse.defines2()


def period(params: Any) -> np.ndarray:
    """(3,) whole periods in x, y, z: a cell, two rows (their parity)."""
    return np.array([float(params.brick_size[0]), 2.0 * float(params.brick_size[1]), 0.0])


def pattern_space(x: np.ndarray, params: Any) -> np.ndarray:
    """(N, 3) pattern coordinates or edges -> (N, 2) over BrickSize."""
    return np.asarray(x, np.float64)[:, :2] / np.asarray(params.brick_size[:2], np.float64)


def feature_size(params: Any) -> float:
    """A square's shorter side, in pattern coordinates."""
    return float(min(0.5 * params.brick_size[0], params.brick_size[1]))


def point(q: np.ndarray, params: Any) -> np.ndarray:
    return _pulse.point2(q, PCT, SHIFT)


def smooth(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    return _pulse.smooth2(c, a, b, PCT, SHIFT)


def analytic(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    return _pulse.analytic2(c, a, b, PCT, SHIFT)


def may_cross(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    return _pulse.may_cross2(c, a, b, PCT, SHIFT)


def exact(c: np.ndarray, a: np.ndarray, b: np.ndarray, params: Any) -> np.ndarray:
    """Ground truth: the brick's exact integral (baker/patterns/brick.py,
    no code shared with _pulse) at the checker's fractions."""
    return brick.exact_coverage(c, a, b, PCT)
