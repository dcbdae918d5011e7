"""NumPy twin of brickwork.cl (float64): the built-in brick's twin
(baker/patterns/brick.py) at the file's parameter values, and its exact
integral.  Arrays: q, c, a, b (N, 2) pattern coordinates; v the values."""

import numpy as np

from baker.patterns import _pulse, brick


def _s(v):
    return np.asarray(v["brick_size"], np.float64)


def point(q, v):
    return _pulse.point2(q / _s(v), v["brick_pct"], brick.SHIFT)


def analytic(c, a, b, v):
    s = _s(v)
    return _pulse.analytic2(c / s, a / s, b / s, v["brick_pct"], brick.SHIFT)


def smooth(c, a, b, v):
    s = _s(v)
    return _pulse.smooth2(c / s, a / s, b / s, v["brick_pct"], brick.SHIFT)


def moment(c, a, b, v):
    s = _s(v)
    return _pulse.moment2(c / s, a / s, b / s, v["brick_pct"], brick.SHIFT)


def analytic_moment(c, a, b, v):
    s = _s(v)
    return _pulse.analytic_moment2(c / s, a / s, b / s, v["brick_pct"], brick.SHIFT)


def may_cross(c, a, b, v):
    s = _s(v)
    return _pulse.may_cross2(c / s, a / s, b / s, v["brick_pct"], brick.SHIFT)


def albedo(w, v):
    one, zero = np.asarray(v["brick_color"]), np.asarray(v["mortar_color"])
    return zero + (one - zero) * w[:, None]


def exact(c, a, b, v):
    s = _s(v)
    return brick.exact_coverage(c / s, a / s, b / s, v["brick_pct"])
