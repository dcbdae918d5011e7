"""GLSL / OpenCL built-ins the shader relies on, in float64 NumPy: the
twins of kernels/baker.h's fract1 and step1, shared by the reference and
every pattern's twin."""

from __future__ import annotations

import numpy as np

FRACT_MAX64 = np.nextafter(1.0, 0.0)


def fract(x: np.ndarray) -> np.ndarray:
    """OpenCL fract(): x - floor(x) clamped below 1 (NumPy's alone can round to 1.0).
    x: any shape, float64 -> the same shape."""
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        # fmin, like OpenCL's fmin: a NaN (from an infinite x) gives FRACT_MAX
        return np.fmin(x - np.floor(x), FRACT_MAX64)


def step(edge, x) -> np.ndarray:
    """GLSL step(edge, x) = x < edge ? 0 : 1, broadcast, float64."""
    return np.where(np.asarray(x) < np.asarray(edge), 0.0, 1.0)
