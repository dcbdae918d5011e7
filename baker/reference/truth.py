"""Ground truth: the continuous lit pattern box-filtered over each texel's
footprint, in float64.  Never imports OpenCL; shares no AA code with the
kernels or their NumPy twins: the pattern's own exact integral
(``pattern.exact``, e.g. baker/patterns/brick.py) does the pattern's part.

Footprint.  Texel (i, j) is the square [i, i+1] x [j, j+1] in texel space;
the triangle that owns the texel (for gutter texels: the triangle whose plane
the gutter extends) maps it affinely onto the surface, so in pattern space
(the pattern's ``pattern_space``) it is the parallelogram c + s*a + t*b,
s, t in [-1/2, 1/2], with c the texel centre's position and a, b the exact
derivatives of q along a texel column and row.

Unlit truth (lighting none): albedo is affine in the pattern's weight, so
the box-filtered colour is the albedo of the weight's mean over the
parallelogram, integrated **exactly** by the pattern (the brick: cut at the
vertices' heights and at every brick band of every row crossed, each piece
integrated in closed form; collapsed footprints dense-supersampled).

Lit truth (lighting vertex or texel): the box filter of the *lit* colour,
albedo(p) * LightIntensity(p), where LightIntensity(p) is what the mode
computes at p (vertex: the vertices' Listing 6.1 values interpolated with the
owning triangle's barycentrics; texel: Listing 6.1 at p with the interpolated,
renormalized normal).  Points of the footprint off the triangle continue its
affine maps, light included (the barycentrics are clamped only for gutter
texels, whose centre is off the triangle, as the kernel clamps them).  The pattern
is integrated exactly on each of S x S sub-parallelograms and the (smooth)
light taken at each one's centre (midpoint product quadrature; S =
``light_samples``); texels whose footprint is all brick or all mortar need
only the light's S x S mean.
"""

from __future__ import annotations

import numpy as np

from ..pattern_coords import to_pattern_points, to_pattern_vectors
from ..patterns import pattern_of
from .kernels import (
    barycentrics,
    clamp_barycentrics,
    eye_space,
    light_intensity,
    texel_footprint,
    vertex_light_reference,
)

LIGHT_SAMPLES = 8


def texel_footprints(uvmesh, ext_ids: np.ndarray, params) -> dict[str, np.ndarray]:
    """Footprints of the texels to judge (ext_ids != 0), from first principles.

    Returns rows, cols (N,) int, tri (N,) int triangle per texel, bary (N, 3)
    barycentrics of the texel centre and dbx, dby (N, 3) their change per
    texel column / row, pos (N, 3) modeling centres, qi, qj (N, 3) modeling
    footprint edges, off (N,) bool gutter texel (centre off its triangle), and
    c, a, b (N, k) the pattern-space footprints."""
    height, width = ext_ids.shape
    rows, cols = np.nonzero(ext_ids)
    tri = np.abs(ext_ids[rows, cols]) - 1
    x = cols + 0.5
    y = (height - 1 - rows) + 0.5
    bary = barycentrics(uvmesh.uvs, uvmesh.faces, tri, x, y, width, height)
    dbx = barycentrics(uvmesh.uvs, uvmesh.faces, tri, x + 1, y, width, height) - bary
    dby = barycentrics(uvmesh.uvs, uvmesh.faces, tri, x, y + 1, width, height) - bary
    pos = np.einsum("nk,nki->ni", bary, uvmesh.positions[uvmesh.faces[tri]])
    qi, qj = texel_footprint(uvmesh.uvs, uvmesh.faces, uvmesh.positions, tri, width, height)
    pattern = pattern_of(params)
    return dict(rows=rows, cols=cols, tri=tri, bary=bary, dbx=dbx, dby=dby, pos=pos,
                qi=qi, qj=qj, off=ext_ids[rows, cols] < 0,
                c=pattern.pattern_space(to_pattern_points(pos, params), params),
                a=pattern.pattern_space(to_pattern_vectors(qi, params), params),
                b=pattern.pattern_space(to_pattern_vectors(qj, params), params))


def _light_at(params, bary, off, corner, pos):
    """The mode's LightIntensity at footprint points with barycentrics bary
    (N, 3) and modeling positions pos (N, 3); corner: (N, 3) vertex
    intensities (vertex lighting) or (N, 3, 3) vertex normals (texel).

    A footprint's points off its triangle continue the triangle's affine maps,
    as the position does (for vertex lighting the light is then exactly linear
    over the footprint); only gutter texels (off), whose centre is off the
    triangle, use clamped barycentrics, as the kernel does (a covered texel's
    centre can lie a rounding off its float64 triangle: the raster decides
    coverage on fixed-point vertices, so that is not a test here)."""
    bc = np.where(off[:, None], clamp_barycentrics(bary), bary)
    if params.lighting == "vertex":
        return np.einsum("nk,nk->n", bc, corner)
    n = np.einsum("nk,nki->ni", bc, corner)
    ec, en = eye_space(pos, n, params)
    return light_intensity(ec, en, params)


def _colour_truth(pattern, params, fp, sl, corners, uvmesh, s_off) -> np.ndarray:
    """A colour-form pattern file's truth (no weight to integrate): per
    light sub-square, the light at its centre times the twin's mean colour
    over it (pattern.mean_colour, dense samples)."""
    c, a, b = fp["c"][sl], fp["a"][sl], fp["b"][sl]
    k = len(s_off)
    if params.lighting == "none":
        return pattern.mean_colour(c, a, b, params)
    corner = corners[uvmesh.faces[fp["tri"][sl]]]
    col = np.zeros((len(c), 3))
    for t in s_off:
        for s in s_off:
            bary = fp["bary"][sl] + s * fp["dbx"][sl] + t * fp["dby"][sl]
            pos = fp["pos"][sl] + s * fp["qi"][sl] + t * fp["qj"][sl]
            li = _light_at(params, bary, fp["off"][sl], corner, pos)
            col += li[:, None] * pattern.mean_colour(c + s * a + t * b, a / k, b / k, params)
    return col / (k * k)


def truth_color(uvmesh, ext_ids: np.ndarray, params, light_samples: int = LIGHT_SAMPLES,
                chunk: int = 1 << 16) -> np.ndarray:
    """(H, W, 3) float64 ground-truth display colour of every texel with
    ext_ids != 0 (zero elsewhere): the box filter of the continuous lit
    colour over the texel's footprint (see the module docstring).

    uvmesh: positions (V, 3), normals (V, 3), uvs (V, 2), faces (F, 3);
    ext_ids: (H, W) int32 (> 0 covered, < 0 gutter, 0 skipped)."""
    height, width = ext_ids.shape
    fp = texel_footprints(uvmesh, ext_ids, params)
    pattern = pattern_of(params)
    n = fp["rows"].size
    out = np.zeros((height, width, 3))
    if params.lighting == "vertex":
        corners = vertex_light_reference(uvmesh.positions, uvmesh.normals, params)
    else:
        corners = uvmesh.normals
    s_off = (np.arange(light_samples) + 0.5) / light_samples - 0.5
    for lo in range(0, n, chunk):
        sl = slice(lo, min(n, lo + chunk))
        c, a, b = fp["c"][sl], fp["a"][sl], fp["b"][sl]
        if getattr(pattern, "colour_form", False):
            out[fp["rows"][sl], fp["cols"][sl]] = _colour_truth(
                pattern, params, fp, sl, corners, uvmesh, s_off)
            continue
        cov = pattern.exact(c, a, b, params)
        if params.lighting == "none":
            col = pattern.albedo(cov, params)
        else:
            m = len(cov)
            corner = corners[uvmesh.faces[fp["tri"][sl]]]
            mixed = (cov > 1e-12) & (cov < 1 - 1e-12)
            light = np.zeros(m)
            lit_albedo = np.zeros((m, 3))
            for t in s_off:
                for s in s_off:
                    bary = fp["bary"][sl] + s * fp["dbx"][sl] + t * fp["dby"][sl]
                    pos = fp["pos"][sl] + s * fp["qi"][sl] + t * fp["qj"][sl]
                    li = _light_at(params, bary, fp["off"][sl], corner, pos)
                    light += li
                    if mixed.any():
                        sub = pattern.exact(c[mixed] + s * a[mixed] + t * b[mixed],
                                            a[mixed] / light_samples,
                                            b[mixed] / light_samples, params)
                        lit_albedo[mixed] += li[mixed, None] * pattern.albedo(sub, params)
            k = light_samples * light_samples
            col = pattern.albedo(cov, params) * (light / k)[:, None]
            col[mixed] = lit_albedo[mixed] / k
        out[fp["rows"][sl], fp["cols"][sl]] = col
    return out
