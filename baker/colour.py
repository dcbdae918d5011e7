"""Colour conventions (docs/conventions.md "Colour"): sRGB encode/decode and display quantization.

The shader's values are display values (the book's framebuffer, no colour
management).  Integer files store them as sRGB-encoded code values; EXR
stores scene-linear values (sRGB decoded) unless ``raw`` is set.
"""

from __future__ import annotations

import numpy as np


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decode (values clamped to >= 0), any shape; float32
    unless given float64, a new C-contiguous array of x's shape.

    Evaluated in place, with the power only on the values that need it:
    this runs on every texel of every EXR band."""
    x = np.asarray(x)
    dtype = np.float64 if x.dtype == np.float64 else np.float32
    out = np.maximum(x, 0, dtype=dtype)
    high = out > 0.04045
    v = out[high]
    v += 0.055
    v /= 1.055
    np.power(v, 2.4, out=v)
    out /= 12.92
    out[high] = v
    return out


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encode (values clamped to >= 0), any shape; float64."""
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    return np.where(x <= 0.0031308, x * 12.92, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def encode_display(values: np.ndarray, bits: int) -> np.ndarray:
    """Display values in [0, 1] (any shape, float) -> code values of the same
    shape, uint8 for bits=8 else uint16 (round to nearest, clipped)."""
    top = (1 << bits) - 1
    q = np.rint(np.clip(values, 0.0, 1.0) * top)
    return q.astype(np.uint8 if bits == 8 else np.uint16)
