"""The book's shaders transcribed literally (Listings 6.1 and 6.2), float64.

An oracle for end-to-end checks, deliberately sharing no code with the baker
(reference.py, shade.py, texel.py, the kernels): GLSL's built-ins are written
out here again, one texel (or vertex) per row, and UV-space coverage is a
plain float64 point-in-triangle test rather than the baker's fixed-point
edge functions. It is what the book's GLSL produces when rasterized in UV
space; a texel centre exactly on an edge goes to the triangle that holds
the centre nudged by (eps^2, eps), the tie rule README states.
"""

from __future__ import annotations

import numpy as np

NUDGE = 1e-5  # texels: the tie rule's epsilon (its square must stay above float64's ulp)


def _normalize(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def _fract(x: np.ndarray) -> np.ndarray:
    return x - np.floor(x)


def light_intensity(mc_vertex: np.ndarray, mc_normal: np.ndarray, params) -> np.ndarray:
    """Listing 6.1's LightIntensity. mc_vertex, mc_normal: (N, 3) float64
    modeling coordinates; returns (N,) float64."""
    mv = np.asarray(params.modelview, np.float64).reshape(4, 4)
    normal_matrix = np.linalg.inv(mv[:3, :3]).T
    ec_position = mc_vertex @ mv[:3, :3].T + mv[:3, 3]
    tnorm = _normalize(mc_normal @ normal_matrix.T)
    light_vec = _normalize(np.asarray(params.light_position, np.float64) - ec_position)
    incident = -light_vec  # reflect(I, N) = I - 2 dot(N, I) N
    reflect_vec = incident - 2.0 * _dot(tnorm, incident)[:, None] * tnorm
    view_vec = _normalize(-ec_position)
    diffuse = np.maximum(_dot(light_vec, tnorm), 0.0)
    spec = np.where(diffuse > 0.0,
                    np.maximum(_dot(reflect_vec, view_vec), 0.0) ** params.shininess, 0.0)
    return (1.0 - params.specular) * diffuse + params.specular * spec


def brick_color(mc_position: np.ndarray, intensity: np.ndarray, params) -> np.ndarray:
    """Listing 6.2. mc_position: (N, 2) float64 modeling x, y; intensity: (N,);
    returns (N, 3) float64 display RGB."""
    position = mc_position / np.asarray(params.brick_size, np.float64)
    position[:, 0] += np.where(_fract(position[:, 1] * 0.5) > 0.5, 0.5, 0.0)
    position = _fract(position)
    # step(edge, x) is x < edge ? 0 : 1, and the book calls step(position, BrickPct)
    use_brick = np.where(np.asarray(params.brick_pct) < position, 0.0, 1.0)
    t = (use_brick[:, 0] * use_brick[:, 1])[:, None]
    mortar, brick = np.asarray(params.mortar_color), np.asarray(params.brick_color)
    return (mortar * (1.0 - t) + brick * t) * intensity[:, None]


def render_uv(positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray, faces: np.ndarray,
              width: int, height: int, params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lit brick at every texel centre covered by a UV triangle.

    positions, normals: (V, 3) float64; uvs: (V, 2) float64 (snapped to
    1/256 texel, as the raster does); faces: (F, 3) int. Returns colour
    (H, W, 3) float64 display RGB (0 where uncovered), covered (H, W) bool,
    and the modeling position (H, W, 3) float64; row 0 is the top of the
    image (largest v). A later triangle wins an overlap."""
    tri = np.full((height, width), -1, np.int64)
    bary = np.zeros((height, width, 3))
    # UV vertices snapped to 1/256 texel, the raster's documented precision:
    # without it a vertex within 1/512 texel of a centre puts that centre on
    # a different side than the baker does, a real but meaningless difference
    px = np.rint(uvs * (width, height) * 256.0) / 256.0
    for f, (i, j, k) in enumerate(np.asarray(faces)):
        a, b, c = px[i], px[j], px[k]
        lo = np.floor(np.minimum(np.minimum(a, b), c) - 0.5).astype(int)
        hi = np.ceil(np.maximum(np.maximum(a, b), c) - 0.5).astype(int)
        xs = np.arange(max(lo[0], 0), min(hi[0], width - 1) + 1)
        ys = np.arange(max(lo[1], 0), min(hi[1], height - 1) + 1)
        if xs.size == 0 or ys.size == 0:
            continue
        # the centre nudged by (eps^2, eps): a centre on an edge belongs to the
        # one triangle the nudged point falls in (the convention README states)
        gx, gy = np.meshgrid(xs + 0.5 + NUDGE * NUDGE, ys + 0.5 + NUDGE)
        den = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1])
        if den == 0.0:
            continue
        wa = ((b[1] - c[1]) * (gx - c[0]) + (c[0] - b[0]) * (gy - c[1])) / den
        wb = ((c[1] - a[1]) * (gx - c[0]) + (a[0] - c[0]) * (gy - c[1])) / den
        w = np.stack([wa, wb, 1.0 - wa - wb], -1)
        inside = (w >= 0.0).all(-1)
        rows = height - 1 - np.floor(gy[inside]).astype(int)
        cols = np.floor(gx[inside]).astype(int)
        tri[rows, cols] = f
        bary[rows, cols] = w[inside]
    covered = tri >= 0
    corners = np.asarray(faces)[tri[covered]]
    b = bary[covered]
    mc = np.einsum("nk,nki->ni", b, positions[corners])
    if params.lighting == "vertex":
        li = light_intensity(positions, normals, params)
        intensity = np.einsum("nk,nk->n", b, li[corners])
    elif params.lighting == "texel":
        intensity = light_intensity(mc, np.einsum("nk,nki->ni", b, normals[corners]), params)
    else:
        intensity = np.ones(len(mc))
    color = np.zeros((height, width, 3))
    color[covered] = brick_color(mc[:, :2].copy(), intensity, params)
    mc_image = np.zeros((height, width, 3))
    mc_image[covered] = mc
    return color, covered, mc_image


def edge_distance(mc_xy: np.ndarray, params) -> np.ndarray:
    """(N,) distance, in brick-cell units, from each modeling (x, y) in (N, 2)
    float64 to the nearest brick/mortar edge or row-offset boundary: where
    float32 and float64 may put a texel centre on different sides."""
    px = mc_xy[:, 0] / params.brick_size[0]
    py = mc_xy[:, 1] / params.brick_size[1]
    px = np.where(_fract(py * 0.5) > 0.5, px + 0.5, px)
    fx, fy = _fract(px), _fract(py)
    dx = np.minimum.reduce([fx, np.abs(fx - params.brick_pct[0]), 1 - fx])
    dy = np.minimum.reduce([fy, np.abs(fy - params.brick_pct[1]), 1 - fy])
    # the row parity flips at fract(py / 2) = 0.5 too
    dr = np.abs(_fract(py * 0.5) - 0.5) * 2
    return np.minimum.reduce([dx, dy, dr])


def render_obj(path: str, res: int, params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An exported UV mesh (re-read with trimesh, not the baker's loader)
    rendered by :func:`render_uv` at res x res: colour (H, W, 3) float64,
    covered (H, W) bool, and (H, W) bool "centre farther than 1e-4 cell units
    from a brick edge" (where float32 and float64 may disagree)."""
    import trimesh

    m = trimesh.load(path, process=False)
    color, covered, mc = render_uv(
        np.asarray(m.vertices, np.float64), np.asarray(m.vertex_normals, np.float64),
        np.asarray(m.visual.uv, np.float64), np.asarray(m.faces), res, res, params)
    far = np.zeros(covered.shape, bool)
    far[covered] = edge_distance(mc[covered][:, :2], params) > 1e-4
    return color, covered, far
