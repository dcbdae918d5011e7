"""NumPy twin of planks.cl (float64; the hash in exact uint32 arithmetic).
Arrays: q, c, a, b (N, 2) pattern coordinates; v the parameter values."""

import numpy as np

M32 = np.uint64(0xFFFFFFFF)


def plank_hash(x, y):
    x, y = np.asarray(x, np.uint64), np.asarray(y, np.uint64)
    h = ((x * np.uint64(0x8DA6B343)) & M32) ^ ((y * np.uint64(0xD8163841)) & M32)
    h ^= h >> np.uint64(16)
    h = (h * np.uint64(0x7FEB352D)) & M32
    h ^= h >> np.uint64(15)
    h = (h * np.uint64(0x846CA68B)) & M32
    h ^= h >> np.uint64(16)
    return h


def plank_unit(h):
    return (h >> np.uint64(8)).astype(np.float64) / 16777216.0


def plank_start(k, r, v):
    shift = np.where(r & 1, 0.5, 0.0)
    u = plank_unit(plank_hash(k & 63, r & 63))
    return (k + shift + v["jitter"] * (u - 0.5)) * v["board"][0]


def plank_board(x, r, v):
    shift = np.where(r & 1, 0.5, 0.0)
    k = np.floor(x / v["board"][0] - shift).astype(np.int64)
    s, e = plank_start(k, r, v), plank_start(k + 1, r, v)
    before, after = x < s, x >= e
    k = np.where(before, k - 1, np.where(after, k + 1, k))
    s2, e2 = plank_start(k, r, v), plank_start(k + 1, r, v)
    return k, s2, e2


def colour(q, v):
    w = v["board"][1]
    r = np.floor(q[:, 1] / w).astype(np.int64)
    k, x0, _ = plank_board(q[:, 0], r, v)
    seam = (q[:, 0] - x0 < v["gap"]) | (q[:, 1] - r * w < v["gap"])
    t = plank_unit(plank_hash(k & 63, (r & 63) + 64))[:, None]
    a, b = np.asarray(v["wood_a"]), np.asarray(v["wood_b"])
    wood = a + (b - a) * t
    return np.where(seam[:, None], np.asarray(v["seam"])[None, :], wood)


def may_cross(c, a, b, v):
    w, g = v["board"][1], v["gap"]
    m = 1e-5 * (v["board"][0] + w)
    rx = 0.5 * (np.abs(a[:, 0]) + np.abs(b[:, 0])) * 1.001 + m
    ry = 0.5 * (np.abs(a[:, 1]) + np.abs(b[:, 1])) * 1.001 + m
    r = np.floor(c[:, 1] / w).astype(np.int64)
    fy = c[:, 1] - r * w
    row = (fy <= ry) | (np.abs(fy - g) <= ry) | (w - fy <= ry)
    _, x0, x1 = plank_board(c[:, 0], r, v)
    dx = c[:, 0] - x0
    return row | (dx <= rx) | (np.abs(dx - g) <= rx) | (x1 - c[:, 0] <= rx)
