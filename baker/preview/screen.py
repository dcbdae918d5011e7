"""The preview's screen space: camera (docs/conventions.md "The preview
camera"), clipping, snapping to the sample grid.

The camera is the bake's modelview followed by gluPerspective(40, aspect,
0.1, 1000).  Triangles are clipped in clip space on the host (float64): at
the near and far planes and at a guard band GUARD times the viewport, so
the fixed-point screen coordinates stay small.  Then each survivor is
snapped to 1/SUBPIXEL of a *screen sample* with baker/texel.py's
``fixed_triangles``, at SS x SS samples per pixel, so the preview's
coverage uses the UV raster's exact edge functions and tie rule
(kernels/edge.h) in screen space.  Per sample the nearest triangle wins
(window depth, linear in screen space as in OpenGL); the pixel is the box
filter of its SS x SS samples: colour = mean over the covered samples
(unassociated), alpha = covered fraction (0 on the background).

Two ways to colour a sample (kernels/preview.cl, baker/preview/render.py):

- ``texture``: the baked colour texture at the perspective-correct UV,
  bilinear, clamp to edge (texel centres at ((i + 1/2)/W, (j + 1/2)/H)).
- ``book``: Listings 6.1/6.2 per sample, the book's on-screen look
  (Figure 6.4): the per-vertex LightIntensity and MCposition interpolated
  perspective-correctly (as a GPU interpolates a varying), the pattern at
  the interpolated MCposition, in the bake's pattern coordinates.

Kernel host: baker/preview/render.py; NumPy twin: baker/reference/preview.py;
the API and files: baker/preview/draw.py.  This module never imports pyopencl.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import BakeInputError
from ..pattern_coords import cell_origins, to_pattern_points
from ..reference.kernels import vertex_light_reference
from ..texel import SUBPIXEL, fixed_triangles, texel_coords

SS = 4  # samples per pixel axis (4 x 4 supersampling, box filtered)
FOVY, NEAR, FAR = 40.0, 0.1, 1000.0  # docs/conventions.md "The preview camera"
GUARD = 2.0  # side clip planes at |x|, |y| <= GUARD * w: screen coords stay < 2^24
MAX_SIDE = 4096
DEFAULT_SIZE = (512, 512)
MODES = ("texture", "book")


def parse_size(value: object) -> tuple[int, int]:
    """'N' or 'WxH' -> (W, H), each in [1, MAX_SIDE] (BakeInputError otherwise)."""
    text = str(value).strip().lower()
    try:
        w, h = (int(s) for s in text.split("x", 1)) if "x" in text else (int(text),) * 2
    except ValueError:
        raise BakeInputError(
            f"--preview-size must be N or WxH with whole numbers, e.g. 512 or 640x480; "
            f"got {value!r}") from None
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise BakeInputError(f"--preview-size must be 1 to {MAX_SIDE} pixels a side, "
                             f"got {w}x{h}")
    return w, h


def perspective(fovy: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) float64 gluPerspective(fovy degrees, aspect, near, far)."""
    f = 1.0 / math.tan(math.radians(fovy) / 2)
    return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0],
                     [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                     [0, 0, -1, 0]], np.float64)


def clip_planes() -> np.ndarray:
    """(6, 4) float64 clip-space half-spaces p . (x, y, z, w) >= 0: near, far
    and the guard band's four sides."""
    g = GUARD
    return np.array([[0, 0, 1, 1], [0, 0, -1, 1], [-1, 0, 0, g], [1, 0, 0, g],
                     [0, -1, 0, g], [0, 1, 0, g]], np.float64)


def clip_against(verts: np.ndarray, src: np.ndarray, plane: np.ndarray):
    """Clip triangles to one half-space, vectorized (Sutherland-Hodgman for
    triangles: one vertex out gives two triangles, two out give one).

    verts: (F, 3, K) float64 corners, clip position in [..., :4], any
    attributes after it (interpolated linearly in clip space, which is
    linear in eye space too); src: (F,) int64 source triangle of each.
    Returns (verts', src') with the cyclic order (so the winding) kept."""
    d = verts[..., :4] @ plane  # (F, 3)
    inside = d >= 0
    n_in = inside.sum(axis=1)
    parts, srcs = [verts[n_in == 3]], [src[n_in == 3]]
    for n, lone_is_inside in ((2, False), (1, True)):
        rows = np.nonzero(n_in == n)[0]
        if rows.size == 0:
            continue
        # rotate each triangle so its lone vertex (the odd one out) comes first
        lone = np.argmax(inside[rows] == lone_is_inside, axis=1)
        order = (lone[:, None] + np.arange(3)) % 3
        v = verts[rows[:, None], order]
        dd = d[rows[:, None], order]
        a, b, c = v[:, 0], v[:, 1], v[:, 2]
        ab = a + (dd[:, 0] / (dd[:, 0] - dd[:, 1]))[:, None] * (b - a)
        ac = a + (dd[:, 0] / (dd[:, 0] - dd[:, 2]))[:, None] * (c - a)
        if lone_is_inside:
            parts.append(np.stack([a, ab, ac], axis=1))
            srcs.append(src[rows])
        else:  # the quad ab, b, c, ac
            parts += [np.stack([ab, b, c], axis=1), np.stack([ab, c, ac], axis=1)]
            srcs += [src[rows], src[rows]]
    return np.concatenate(parts), np.concatenate(srcs)


@dataclass
class ScreenTriangles:
    """The clipped triangles of a preview, in its sample grid.

    The sample grid is (SS*W) x (SS*H); sample (x, y), y counted up from the
    bottom, lives in sample row SS*H - 1 - y (row 0 at the top) and its
    centre is at ((x + 1/2)/(SS*W), (y + 1/2)/(SS*H)) of the viewport, the
    texel convention of baker/texel.py.  Every per-corner array is in fx's
    (counter-clockwise) vertex order.

    fx:     (F, 6) int64 fixed-point sample coordinates x0 y0 x1 y1 x2 y2
    depth:  (F, 3) float64 window depth in [0, 1] at the corners
    inv_w:  (F, 3) float64 1 / clip w (for perspective-correct varyings)
    uv:     (F, 3, 2) float64 texture coordinates
    mc:     (F, 3, 3) float64 pattern coordinates (what the pattern reads: the
            bake's pattern transform applied) relative to ``origin``
    origin: (F, 3) float64 a whole number of pattern periods near the triangle,
            in pattern coordinates (the pattern reads ``mc`` alone: the same
            value, mc + origin would round in float32)
    light:  (F, 3) float64 Listing 6.1's LightIntensity at the corners
    source: (F,) int64 the mesh triangle each came from
    """

    width: int
    height: int
    fx: np.ndarray
    depth: np.ndarray
    inv_w: np.ndarray
    uv: np.ndarray
    mc: np.ndarray
    origin: np.ndarray
    light: np.ndarray
    source: np.ndarray

    @property
    def samples(self) -> tuple[int, int]:
        """(width, height) of the sample grid."""
        return self.width * SS, self.height * SS


def corner_light(positions: np.ndarray, normals: np.ndarray, params) -> np.ndarray:
    """(V,) float64 the book's per-vertex LightIntensity (1 for lighting none)."""
    if params.lighting == "none":
        return np.ones(positions.shape[0])
    return vertex_light_reference(positions, normals, params)


def screen_triangles(positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray,
                     faces: np.ndarray, params, size: tuple[int, int]) -> ScreenTriangles:
    """Project, clip and snap a mesh for a preview of size (W, H).

    positions, normals (V, 3) float64 modeling coordinates; uvs (V, 2)
    float64 (OBJ convention); faces (F, 3) int64; params: BakeParams
    (modelview, light, pattern)."""
    from ..patterns import pattern_of

    w, h = size
    positions = np.asarray(positions, np.float64)
    faces = np.asarray(faces, np.int64).reshape(-1, 3)
    mvp = perspective(FOVY, w / h, NEAR, FAR) @ params.modelview_matrix
    clip = np.c_[positions, np.ones(len(positions))] @ mvp.T  # (V, 4)
    # the pattern reads pattern coordinates (the bake's transform: --pattern-scale,
    # --pattern-matrix, --bricks-across folded in), relative to a whole number of
    # periods near each triangle, as the bake's kernel does: float32 keeps the
    # bricks of an object far from the origin sharp
    pc = to_pattern_points(positions, params)
    origin = cell_origins(pc[faces].mean(axis=1), pattern_of(params).period(params))
    light = corner_light(positions, np.asarray(normals, np.float64), params)
    # corners: clip (4) | uv (2) | pattern coords relative to the origin (3) | light (1)
    verts = np.concatenate([clip[faces], np.asarray(uvs, np.float64)[faces],
                            pc[faces] - origin[:, None], light[faces][..., None]], axis=2)
    src = np.arange(faces.shape[0], dtype=np.int64)
    for plane in clip_planes():
        verts, src = clip_against(verts, src, plane)
    return snap(verts, src, origin[src], w, h)


def outside_share(positions: np.ndarray, faces: np.ndarray, params,
                  size: tuple[int, int]) -> float:
    """About how much of the surface (by 3D area) lies outside the view of a
    (W, H) preview: beyond the frame's edges, behind the near plane or past
    the far one.  Each triangle counts by its corners, edge midpoints and
    centroid (a seventh of its area each).  positions (V, 3) float64, faces
    (F, 3) int64; params: BakeParams (its modelview, fits applied).  0 for a
    mesh with no area."""
    w, h = size
    positions = np.asarray(positions, np.float64)
    faces = np.asarray(faces, np.int64).reshape(-1, 3)
    mvp = perspective(FOVY, w / h, NEAR, FAR) @ params.modelview_matrix
    total = cut = 0.0
    for f0 in range(0, faces.shape[0], 1 << 16):  # ~30 MB of points at a time
        t = positions[faces[f0 : f0 + (1 << 16)]]
        area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
        points = np.concatenate([t, 0.5 * (t + t[:, [1, 2, 0]]),
                                 t.mean(axis=1, keepdims=True)], axis=1)  # (f, 7, 3)
        clip = points @ mvp[:, :3].T + mvp[:, 3]  # (f, 7, 4)
        cw = clip[..., 3:]
        outside = ~((np.abs(clip[..., :3]) <= cw).all(axis=-1) & (cw[..., 0] > 0))
        total += float(area.sum())
        cut += float((area * outside.mean(axis=1)).sum())
    return cut / total if total > 0 else 0.0


def snap(verts: np.ndarray, src: np.ndarray, origin: np.ndarray, w: int, h: int):
    """Clipped corners (F, 3, 10) -> ScreenTriangles, counter-clockwise."""
    cw_, ch_ = w * SS, h * SS
    wc = verts[..., 3]
    ndc = verts[..., :3] / wc[..., None]
    screen = (ndc[..., :2] * 0.5 + 0.5).reshape(-1, 2)
    # the winding fixed_triangles would fix, applied to every corner array
    xy = np.rint(texel_coords(screen, cw_, ch_) * SUBPIXEL).astype(np.int64).reshape(-1, 3, 2)
    e1, e2 = xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]
    cw = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    verts[cw] = verts[cw][:, [0, 2, 1]]
    ndc[cw] = ndc[cw][:, [0, 2, 1]]
    wc = verts[..., 3]
    screen = (ndc[..., :2] * 0.5 + 0.5).reshape(-1, 2)
    faces = np.arange(screen.shape[0], dtype=np.int64).reshape(-1, 3)
    return ScreenTriangles(
        width=w, height=h, fx=fixed_triangles(screen, faces, cw_, ch_),
        depth=ndc[..., 2] * 0.5 + 0.5, inv_w=1.0 / wc, uv=verts[..., 4:6],
        mc=verts[..., 6:9], origin=origin, light=verts[..., 9], source=src)


def resolve_samples(color: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Per-pixel sums -> (H, W, 4) float32 pixels: colour (H, W, 3) summed
    over the covered samples and count (H, W) of them; RGB = mean
    (unassociated, 0 on the background), A = count / SS^2."""
    out = np.zeros(count.shape + (4,), np.float32)
    hit = count > 0
    out[hit, :3] = color[hit] / count[hit, None]
    out[..., 3] = count / (SS * SS)
    return out
