"""NumPy twin of hex.cl (float64): the same lattice, norm and edge test.
Arrays: q, c, a, b (N, 2) pattern coordinates; v the parameter values."""

import numpy as np

S3 = np.sqrt(3.0) / 2.0


def hex_norm(v):
    a = np.abs(v[:, 0])
    b = np.abs(0.5 * v[:, 0] + S3 * v[:, 1])
    c = np.abs(0.5 * v[:, 0] - S3 * v[:, 1])
    return np.maximum(a, np.maximum(b, c))


def hex_distance(p, d):
    jr = p[:, 1] / (d * S3)
    j = np.floor(jr)
    i = np.floor(p[:, 0] / d - 0.5 * jr)
    best = np.full(len(p), np.inf)
    for dj in (0, 1):
        for di in (0, 1):
            cj, ci = j + dj, i + di
            c = np.stack([(ci + 0.5 * cj) * d, cj * d * S3], axis=1)
            best = np.minimum(best, hex_norm(p - c))
    return best


def point(q, v):
    d = v["spacing"]
    return (hex_distance(q, d) <= 0.5 * (d - v["grout"])).astype(np.float64)


def may_cross(c, a, b, v):
    d = v["spacing"]
    r = 0.5 * (np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1))
    edge = 0.5 * (d - v["grout"])
    return np.abs(hex_distance(c, d) - edge) <= r * 1.001 + 1e-5 * d


def albedo(w, v):
    one, zero = np.asarray(v["tile"]), np.asarray(v["grout_colour"])
    return zero + (one - zero) * w[:, None]
