"""NumPy twin of stripes.cl (float64), and its ground truth.

The twin calls the pulse-train filters' twins (baker/patterns/_pulse.py)
as the source calls kernels/pulse2.h; ``exact`` integrates the stripes'
indicator over the footprint in closed form with the brick's ground-truth
antiderivatives (baker/patterns/brick.py), sharing no code with the twin.
Arrays: q, c, a, b (N, 2) pattern coordinates; v the parameter values.
"""

import numpy as np

from baker.patterns import _pulse, brick

SHIFT = 0.0


def _pct(v):
    return (v["fill"], 1.0)


def point(q, v):
    return _pulse.point2(q / v["period"], _pct(v), SHIFT)


def analytic(c, a, b, v):
    s = v["period"]
    return _pulse.analytic2(c / s, a / s, b / s, _pct(v), SHIFT)


def smooth(c, a, b, v):
    s = v["period"]
    return _pulse.smooth2(c / s, a / s, b / s, _pct(v), SHIFT)


def may_cross(c, a, b, v):
    s = v["period"]
    return _pulse.may_cross2(c / s, a / s, b / s, _pct(v), SHIFT)


def albedo(w, v):
    one, zero = np.asarray(v["colour_a"]), np.asarray(v["colour_b"])
    return zero + (one - zero) * w[:, None]


def exact(c, a, b, v):
    """The footprint's mean of the 1D pulse train in u = x / period: with
    A the longer of the edges' u components, (M(u + A/2) - M(u - A/2)) / A,
    M the mean over [x - B/2, x + B/2] of the pulse train's integral."""
    s, p = v["period"], v["fill"]
    u, A, B = c[:, 0] / s, a[:, 0] / s, b[:, 0] / s
    u = u - np.floor(u)
    swap = np.abs(B) > np.abs(A)
    A, B = np.where(swap, B, A), np.where(swap, A, B)
    hi = brick._mean_F(u + A / 2 - B / 2, u + A / 2 + B / 2, p)
    lo = brick._mean_F(u - A / 2 - B / 2, u - A / 2 + B / 2, p)
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = (hi - lo) / A
    at_point = (u - np.floor(u) < p).astype(np.float64)
    return np.clip(np.where(np.abs(A) > 1e-9, mean, at_point), 0.0, 1.0)
