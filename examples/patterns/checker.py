"""NumPy twin of checker.cl (float64), and its ground truth.

The twin calls the pulse-train filters' twins (baker/patterns/_pulse.py);
``exact`` is the brick's exact integral (baker/patterns/brick.py, no code
shared with _pulse) at the checker's fractions.  Arrays: q, c, a, b (N, 2)
pattern coordinates; v the parameter values.
"""

import numpy as np

from baker.patterns import _pulse, brick

PCT, SHIFT = (0.5, 1.0), 0.5


def _cell(v):
    return np.array([2.0 * v["square"][0], v["square"][1]])


def point(q, v):
    return _pulse.point2(q / _cell(v), PCT, SHIFT)


def analytic(c, a, b, v):
    s = _cell(v)
    return _pulse.analytic2(c / s, a / s, b / s, PCT, SHIFT)


def smooth(c, a, b, v):
    s = _cell(v)
    return _pulse.smooth2(c / s, a / s, b / s, PCT, SHIFT)


def may_cross(c, a, b, v):
    s = _cell(v)
    return _pulse.may_cross2(c / s, a / s, b / s, PCT, SHIFT)


def albedo(w, v):
    one, zero = np.asarray(v["colour_a"]), np.asarray(v["colour_b"])
    return zero + (one - zero) * w[:, None]


def exact(c, a, b, v):
    s = _cell(v)
    return brick.exact_coverage(c / s, a / s, b / s, PCT)
