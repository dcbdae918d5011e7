"""Lighting + AA over a pattern on the OpenCL device (kernels/shade.cl, -D variants).

The pattern (baker/patterns/, e.g. the book's brick) is chosen by
``params.pattern``; this module knows nothing of it beyond its contract.
The host prepares one record per triangle in float64 (``triangle_setup``):
affine maps from a texel's integer offset to its barycentrics, modeling
position and eye position.  Positions are taken relative to a per-triangle
pattern-cell origin that is a whole number of pattern periods (the
pattern's ``period``), which leaves the kernel small numbers to work on
wherever the object sits.
"""

from __future__ import annotations

import os

import numpy as np

from .abi import AA_MODES, AA_SAMPLED, LIGHTING_MODES, TRI_FIELDS, TRI_OFFSETS, TRI_STRIDE
from .device import BufferPool, grid_1d
from .param_table import pack_vector, vector_layout
from .params import LIGHT_PARAMS
from .pattern_coords import cell_origins, is_identity, to_pattern_points, to_pattern_vectors
from .patterns import is_file_pattern, kernel_defines, kernel_vector, pattern_of
from .texel import texel_coords

LIGHT_PREFIX = "L_"
_TRI_WIDTH = dict(TRI_FIELDS)


def light_vector(params, dtype) -> np.ndarray:
    """(L_COUNT,) lighting constants (LIGHT_PARAMS, in their -DL_* layout)."""
    return pack_vector(params, LIGHT_PARAMS).astype(dtype)


def apply3(matrix: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """(3, 3) matrix times (..., 3) row vectors -> (..., 3) float64.

    einsum rather than ``vectors @ matrix.T``: for tall (N, 3) operands the
    BLAS call costs ~20x more here (35 ms against 1.7 ms for 100k rows)."""
    return np.einsum("ij,...j->...i", matrix, vectors)


def _put(tri: np.ndarray, name: str, values: np.ndarray) -> None:
    """Store (F, n) values in record field `name` of tri (F, TRI_STRIDE)."""
    o, n = TRI_OFFSETS[name], _TRI_WIDTH[name]
    tri[:, o:o + n] = np.asarray(values).reshape(tri.shape[0], n)


# A UV triangle whose height is below this fraction of its longest edge is
# a sliver: inverting its 2x2 map amplifies rounding by about eps / ratio
# (in float32, 1e-4 leaves barycentrics good to ~1e-3), so it is shaded by
# projection onto its longest edge instead (docs/numerical.md).
SLIVER_RATIO = 1e-4


def sliver_uv_triangles(xy: np.ndarray) -> np.ndarray:
    """(F,) bool: UV triangles (F, 3, 2) texel coords that are slivers or zero-area."""
    e1 = xy[:, 1] - xy[:, 0]
    e2 = xy[:, 2] - xy[:, 0]
    det = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    longest2 = np.max(np.stack([(e1 * e1).sum(1), (e2 * e2).sum(1),
                                ((e2 - e1) ** 2).sum(1)], 1), axis=1)
    return ~(det > SLIVER_RATIO * longest2)


def edge_projection(xy: np.ndarray):
    """For sliver UV triangles (F, 3, 2): the affine map from a texel-space
    offset (x - xy0) to (b1, b2) that projects the point onto the longest
    edge, as (grad (F, 2, 2), const (F, 2)).  A triangle collapsed to a point
    gets its centroid."""
    n = xy.shape[0]
    pairs = np.array([[0, 1], [1, 2], [2, 0]])
    lengths = np.stack([((xy[:, b] - xy[:, a]) ** 2).sum(1) for a, b in pairs], 1)
    which = np.argmax(lengths, axis=1)
    a, b = pairs[which, 0], pairs[which, 1]
    rows = np.arange(n)
    xa, xb = xy[rows, a], xy[rows, b]
    length2 = lengths[rows, which]
    point = length2 > 0
    g = np.zeros((n, 2))
    g[point] = (xb - xa)[point] / length2[point, None]
    s0 = np.einsum("fi,fi->f", xy[:, 0] - xa, g)  # edge parameter at vertex 0
    grad = np.zeros((n, 2, 2))
    const = np.zeros((n, 2))
    for k, col in ((1, 0), (2, 1)):  # weights of vertices 1 and 2
        sign = (b == k).astype(float) - (a == k).astype(float)
        grad[:, col] = sign[:, None] * g
        const[:, col] = (a == k) * (1.0 - s0) + (b == k) * s0
    const[~point] = 1.0 / 3.0
    grad[~point] = 0.0
    return grad, const


# Triangles set up per block, the blocks on threads (NumPy lets go of the
# GIL in its array loops): every record depends on its own triangle only, so
# the blocks give the same bytes as one pass, in less time and with
# temporaries of a block's size, not the mesh's (a 1.3M-face mesh's were
# GBs).
SETUP_BLOCK = 1 << 18


def triangle_setup(uvmesh, width: int, height: int, params, vertex_intensity=None,
                   dtype=np.float64):
    """Per-triangle records for the shade kernel, computed in float64.

    Returns tri (F, TRI_STRIDE) of `dtype` (layout in kernels/baker.h; each
    float64 value rounded once as it is stored, as a cast of the float64
    record would round it) and anchor (F, 2) int32: the texel (i, j) each
    triangle's maps start from.  vertex_intensity: (V,) LightIntensity per
    vertex, for vertex lighting.
    """
    faces = uvmesh.faces
    n = faces.shape[0]
    texel = texel_coords(uvmesh.uvs, width, height)  # (V, 2)
    vi = None if vertex_intensity is None else np.asarray(vertex_intensity, np.float64)
    tri = np.empty((n, TRI_STRIDE), dtype)  # (every field is stored by _setup_rows)
    anchor = np.empty((n, 2), np.int32)
    blocks = [slice(lo, min(lo + SETUP_BLOCK, n)) for lo in range(0, n, SETUP_BLOCK)]

    def run(b: slice) -> None:
        _setup_rows(uvmesh, texel, faces[b], vi, params, tri[b], anchor[b])

    if len(blocks) > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(min(4, os.cpu_count() or 1)) as pool:
            list(pool.map(run, blocks))
    elif blocks:
        run(blocks[0])
    return tri, anchor


def _setup_rows(uvmesh, texel: np.ndarray, faces: np.ndarray, vertex_intensity, params,
                tri: np.ndarray, anchor_out: np.ndarray) -> None:
    """triangle_setup for the (K, 3) int64 `faces`, into tri (K, TRI_STRIDE)
    and anchor_out (K, 2) int32; texel (V, 2) float64 the vertices' texel
    coordinates, vertex_intensity (V,) float64 or None."""
    n = faces.shape[0]
    xy = texel[faces]  # (F, 3, 2)
    p = uvmesh.positions[faces]  # (F, 3, 3)
    anchor = np.floor(xy[:, 0]).astype(np.int64)
    centre = anchor + 0.5
    e1 = xy[:, 1] - xy[:, 0]
    e2 = xy[:, 2] - xy[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    ok = ~sliver_uv_triangles(xy)
    inv = np.zeros((n, 2, 2))
    safe = np.where(ok, det, 1.0)
    inv[:, 0, 0] = e2[:, 1] / safe
    inv[:, 0, 1] = -e2[:, 0] / safe
    inv[:, 1, 0] = -e1[:, 1] / safe
    inv[:, 1, 1] = e1[:, 0] / safe
    inv[~ok] = 0.0
    c0 = np.einsum("fab,fb->fa", inv, centre - xy[:, 0])  # (F, 2) b1, b2 at the anchor
    if not ok.all():
        # slivers: (b1, b2) by projection onto the longest edge, also affine in
        # the texel offset, so the kernel needs no special case
        grad, const = edge_projection(xy[~ok])
        inv[~ok] = grad
        c0[~ok] = const + np.einsum("fab,fb->fa", grad, centre[~ok] - xy[~ok, 0])
    d = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # (F, 3, 2)
    d_c0 = np.einsum("fia,fa->fi", d, c0)
    at_anchor = p[:, 0] + d_c0
    qi = np.einsum("fia,fa->fi", d, inv[:, :, 0])
    qj = np.einsum("fia,fa->fi", d, inv[:, :, 1])
    period = pattern_of(params).period(params)
    origin = cell_origins(p[:, 0], period)
    m = params.modelview_matrix
    nm = params.normal_matrix
    normals = uvmesh.normals[faces]  # (F, 3, 3)
    _put(tri, "Q0", (p[:, 0] - origin) + d_c0)
    _put(tri, "QI", qi)
    _put(tri, "QJ", qj)
    _put(tri, "E0", apply3(m[:3, :3], at_anchor) + m[:3, 3])
    _put(tri, "EI", apply3(m[:3, :3], qi))
    _put(tri, "EJ", apply3(m[:3, :3], qj))
    _put(tri, "B1", np.stack([c0[:, 0], inv[:, 0, 0], inv[:, 0, 1]], 1))
    _put(tri, "B2", np.stack([c0[:, 1], inv[:, 1, 0], inv[:, 1, 1]], 1))
    _put(tri, "EN", apply3(nm, normals))
    if vertex_intensity is not None:
        _put(tri, "VI", vertex_intensity[faces])
    else:
        _put(tri, "VI", np.zeros((n, 3)))
    _put(tri, "ORIGIN", origin)
    _put(tri, "MN", normals)
    if is_identity(params):  # the same arithmetic on the same numbers as Q0, QI, QJ
        for to, src in (("P0", "Q0"), ("PI", "QI"), ("PJ", "QJ")):
            _put(tri, to, tri[:, TRI_OFFSETS[src]:TRI_OFFSETS[src] + 3])
    else:
        _put_pattern(tri, p[:, 0], d, c0, inv, period, params)
    anchor_out[:] = anchor



def _put_pattern(tri: np.ndarray, p0: np.ndarray, d: np.ndarray, c0: np.ndarray,
                 inv: np.ndarray, period: np.ndarray, params) -> None:
    """The pattern-coordinate fields P0, PI, PJ of tri (F, TRI_STRIDE): the
    modeling maps (p0 (F, 3) vertex 0, d (F, 3, 2) edges, c0 (F, 2) and inv
    (F, 2, 2) the barycentric maps) through the pattern transform, relative
    to a whole-period origin in pattern coordinates (float64 here, so the
    kernel sees small numbers wherever the object or the transform puts it).
    The same arithmetic as Q0, QI, QJ: equal to them for the identity."""
    pp0 = to_pattern_points(p0, params)
    pd = d if is_identity(params) else np.stack(
        [to_pattern_vectors(d[:, :, k], params) for k in range(2)], axis=2)
    origin = cell_origins(pp0, period)
    _put(tri, "P0", (pp0 - origin) + np.einsum("fia,fa->fi", pd, c0))
    _put(tri, "PI", np.einsum("fia,fa->fi", pd, inv[:, :, 0]))
    _put(tri, "PJ", np.einsum("fia,fa->fi", pd, inv[:, :, 1]))


def shade_defines(params, outputs) -> dict:
    """-D options that specialize kernels/shade.cl for these parameters:
    the pattern, the lighting vector's layout and the variant."""
    pattern = pattern_of(params)
    d: dict[str, object] = kernel_defines(pattern, params)
    d.update(vector_layout(LIGHT_PARAMS, LIGHT_PREFIX))
    d["LIGHTING"] = LIGHTING_MODES[params.lighting]
    d["AA_MODE"] = AA_MODES[params.aa]
    if params.aa in AA_SAMPLED:
        d["AA_N"] = int(params.aa_samples)
    if params.specular == 0:
        d["NO_SPECULAR"] = True
    elif spec_pow_n(params.shininess):
        d["SPEC_POW_N"] = spec_pow_n(params.shininess)
    if params.precision == "fp64":
        d["BAKER_FP64"] = True
    for name in ("light", "position", "normal"):
        if name in outputs:
            d[f"OUT_{name.upper()}"] = True
    d["SHADE_W"] = shade_width(params, outputs)
    return d


def aov_defines(params, outputs) -> dict | None:
    """-D options of the AOV_ONLY variant of kernels/shade.cl: the extra
    outputs of `outputs` ("light", "position", "normal") without the colour,
    or None when there are none."""
    shaded = tuple(o for o in outputs if o in ("light", "position", "normal"))
    if not shaded:
        return None
    return {**shade_defines(params, shaded), "AOV_ONLY": True}


# Whole specular exponents up to this are x^n by squarings in the kernel
# (kernels/baker.h spec_pow): relative error <= (n - 1) 2^-24, under 1e-6
# for 16 (the default); a larger n would round more, and stays pow.
SPEC_POW_MAX = 16


def spec_pow_n(shininess: float) -> int:
    """The whole exponent n in [1, SPEC_POW_MAX] that shininess is, else 0
    (kernels/shade.cl -DSPEC_POW_N; 0: the kernel keeps pow)."""
    s = float(shininess)
    return int(s) if s.is_integer() and 1 <= s <= SPEC_POW_MAX else 0


# Texels per work-item of kernels/shade.cl's vector path: 8 floats, a
# 256-bit register (measured against 16 at 4096^2: README Throughput)
SHADE_VECTOR_WIDTH = 8


def shade_width(params, outputs) -> int:
    """Texels a shade work-item takes: SHADE_VECTOR_WIDTH where the kernel
    has a vector path for the variant (kernels/shade.cl), else 1."""
    vector = (getattr(pattern_of(params), "VECTOR_POINT", False)
              and params.precision != "fp64" and params.aa in ("none", "analytic", "adaptive")
              and not set(outputs) & {"light", "position", "normal"})
    return SHADE_VECTOR_WIDTH if vector else 1


def encode_tile(device, encoding, color_buf, id_buf, th: int, tw: int, pool=None) -> dict:
    """The texture file's pixels of a shaded tile, made on the device
    (kernels/encode.cl; NumPy twin: textures.TextureSink's host path).

    color_buf: (th, tw, 4) float32 display RGB + coverage on the device;
    id_buf: (th, tw) int32 ext ids (> 0 covered); encoding: a
    textures.DeviceEncoding.  Returns {"encoded": (th, tw, C) of
    encoding.dtype, "stats": (covered texels, covered texels whose RGB is
    all <= 0, non-finite texels)}; waits for the device.  pool: a
    device.BufferPool for the device-side outputs (kept for the next band)."""
    cl = device.cl
    q, ctx = device.queue, device.context
    chunks = -(-tw // encoding.defines()["ENC_CHUNK"])
    pixels = np.empty((th, tw, encoding.channels), encoding.dtype)
    stats = np.empty((th, chunks, 4), np.int32)  # per work-item, summed here: no atomics
    if pool is None:
        pix_buf = cl.Buffer(ctx, cl.mem_flags.WRITE_ONLY, pixels.nbytes)
        stat_buf = cl.Buffer(ctx, cl.mem_flags.WRITE_ONLY, stats.nbytes)
    else:
        pix_buf, stat_buf = pool.get("encoded", pixels.nbytes), pool.get("stats", stats.nbytes)
    k = device.kernel("encode.cl", "encode", encoding.defines())
    table = ()
    if encoding.uses_table:
        from .encode_table import encode_table

        table = encode_table(device).args()
    k(q, (chunks, th), None, color_buf, id_buf, np.int32(tw), pix_buf, stat_buf, *table)
    cl.enqueue_copy(q, pixels, pix_buf)
    cl.enqueue_copy(q, stats, stat_buf)
    covered, dark, bad = (int(v) for v in stats.reshape(-1, 4)[:, :3].sum(0, np.int64))
    return {"encoded": pixels, "stats": (covered, dark, bad)}


class Shader:
    """Per-atlas shading state on the device; shades tiles of an ext-id
    buffer on the device's queue (tile() waits for its results,
    enqueue_band() and finish_band() let a band's encode overlap the write)."""

    def __init__(self, device, uvmesh, width: int, height: int, params, outputs=("color",)):
        cl = device.cl
        self.device = device
        self.params = params
        self.width, self.height = width, height
        self.outputs = tuple(outputs)
        self.real = np.float64 if params.precision == "fp64" else np.float32
        if params.precision == "fp64" and not device.has_fp64:
            from .errors import BakeInputError

            raise BakeInputError(f"--precision fp64: device {device.name} has no double support")
        self.defines = shade_defines(params, self.outputs)
        self.user_file = is_file_pattern(params)
        if self.user_file:
            from .device import resume_waits

            resume_waits()
        mf = cl.mem_flags
        ctx = device.context
        self.l_buf = cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR,
                               hostbuf=light_vector(params, self.real))
        pvec = kernel_vector(pattern_of(params), params).astype(self.real)
        self.p_buf = cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=pvec)
        vi = None
        if params.lighting == "vertex":
            vi = self.vertex_light(uvmesh.positions, uvmesh.normals)
        tri, anchor = triangle_setup(uvmesh, width, height, params, vi, self.real)
        self.n_tris = tri.shape[0]
        # (an empty mesh still needs non-empty buffers: OpenCL has no 0-byte buffer)
        tri = tri if self.n_tris else np.zeros((1, TRI_STRIDE), self.real)
        anchor = anchor if self.n_tris else np.zeros((1, 2), np.int32)
        self.tri_buf = cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=tri)
        self.anchor_buf = cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=anchor)
        self.kernel = device.kernel("shade.cl", "shade", self.defines)
        self.shade_w = self.defines["SHADE_W"]
        self._aov_kernel = None  # the AOV_ONLY variant, built when first used (aov_block)
        # a band's device buffers, reused by the next band (tile())
        self.pool = BufferPool(device)

    def vertex_light(self, positions: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """(V,) LightIntensity at each vertex, by the vertex_light kernel.
        Eye-space inputs are computed here in float64 (large coordinates)."""
        cl = self.device.cl
        m = self.params.modelview_matrix
        ec = np.ascontiguousarray(apply3(m[:3, :3], positions) + m[:3, 3], self.real)
        en = np.ascontiguousarray(apply3(self.params.normal_matrix, normals), self.real)
        nv = ec.shape[0]
        out = np.zeros(nv, self.real)
        mf = cl.mem_flags
        ctx = self.device.context
        k = self.device.kernel("shade.cl", "vertex_light", self.defines)
        ec_buf = cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=ec)
        en_buf = cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=en)
        out_buf = cl.Buffer(ctx, mf.WRITE_ONLY, out.nbytes)
        k(self.device.queue, *grid_1d(nv), ec_buf, en_buf, np.int32(nv), self.l_buf, out_buf)
        cl.enqueue_copy(self.device.queue, out, out_buf)
        return out

    def tile(self, ext_ids: np.ndarray, x0: int = 0, r0: int = 0, out: dict | None = None,
             fill: bool = False, encode=None, color_back: bool = True,
             aov_rows: int = 0) -> dict:
        """Shade a tile. ext_ids (th, tw) int32 (see kernels/shade.cl).

        Returns {"color": (th, tw, 4) float32 display RGB + coverage, and
        "light" (th, tw), "position"/"normal" (th, tw, 3) float32 if asked},
        zero where ext_ids == 0.  out: optional name -> C-contiguous float32
        array of that shape (e.g. rows of a whole-image array) to shade into
        instead of new arrays; the returned dict then holds those arrays.
        fill: also fill the colour of texels whose ext id is 0 by push-pull
        over this tile, on the device (baker/fill.py; the same values as
        gutter.push_pull on the returned RGB), before it is copied back.
        encode: a textures.DeviceEncoding: also return "encoded", the
        texture file's pixels (th, tw, C) of its dtype made from the (filled)
        colour on the device, and "stats" (covered texels, covered texels
        with no light, non-finite texels) of the colour; color_back=False
        then leaves the float colour (and the other outputs) on the device.
        aov_rows > 0: the colour alone is returned, shaded aov_rows rows at a
        time, so the buffers of the extra outputs (computed with it and
        dropped) are of that many rows, not the tile's: the caller shades
        them a block of rows at a time with aov_block, after the fill."""
        cl = self.device.cl
        th, tw = ext_ids.shape
        q = self.device.queue
        ids = np.ascontiguousarray(ext_ids, np.int32)
        id_buf = self.pool.get("ext", ids.nbytes)
        cl.enqueue_copy(q, id_buf, ids)
        shapes = {"color": (th, tw, 4), "light": (th, tw), "position": (th, tw, 3),
                  "normal": (th, tw, 3)}
        host = {}
        for k, s in shapes.items():
            if k != "color" and (k not in self.outputs or aov_rows > 0):
                continue
            dst = (out or {}).get(k)
            if dst is None:
                dst = np.empty(s, np.float32)  # the kernel writes every texel
            elif dst.shape != s or dst.dtype != np.float32 or not dst.flags.c_contiguous:
                from .errors import BakeInternalError

                raise BakeInternalError(f"tile output {k}: need a C-contiguous float32 {s}")
            host[k] = dst
        # read-write: the fill and the encode kernel read the colour back
        bufs = {k: self.pool.get(k, host[k].nbytes) for k in host}
        if aov_rows > 0 and self.outputs:
            self.launch_blocks(id_buf, x0, r0, tw, th, bufs["color"], aov_rows)
        else:
            self.launch(id_buf, x0, r0, tw, th, bufs)
        if self.user_file:  # a user's pattern may never return: Ctrl-C must land
            from .device import wait_interruptibly

            wait_interruptibly(self.device)
        if fill:
            from .fill import enqueue_push_pull

            enqueue_push_pull(self.device, bufs["color"], id_buf, th, tw, self.pool)
        result = dict(host) if color_back else {}
        if encode is not None:
            result.update(encode_tile(self.device, encode, bufs["color"], id_buf, th, tw,
                                      self.pool))
        for k in result:
            if k in bufs:
                cl.enqueue_copy(q, host[k], bufs[k])
        return result

    def launch_blocks(self, id_buf, x0: int, r0: int, tw: int, th: int, color_buf,
                      rows: int) -> None:
        """Enqueue the shade kernel on a (th, tw) tile already on the device
        `rows` rows at a time, each block's colour copied into color_buf
        (th, tw, 4) float32 and its extra outputs into scratch buffers of
        `rows` rows: every texel is the kernel's alone (its ext id and its
        image coordinates), so the colour has the bits of one launch over
        the tile, in buffers of a block's size for the outputs."""
        cl, q = self.device.cl, self.device.queue
        widths = {"light": 4, "position": 12, "normal": 12}
        # whole-block buffers, reused by every block and band; the last block
        # uses their first rows
        blk_ids = self.pool.get("block ext", rows * tw * 4)
        blk_color = self.pool.get("block color", rows * tw * 16)
        scratch = {k: self.pool.get(f"block {k}", rows * tw * widths[k]) for k in self.outputs}
        for a in range(0, th, rows):
            n = min(rows, th - a)
            cl.enqueue_copy(q, blk_ids, id_buf, byte_count=n * tw * 4, src_offset=a * tw * 4)
            self.launch(blk_ids, x0, r0 + a, tw, n, {"color": blk_color, **scratch})
            cl.enqueue_copy(q, color_buf, blk_color, byte_count=n * tw * 16,
                            dst_offset=a * tw * 16)

    def aov_block(self, ext_ids: np.ndarray, r0: int, out: dict | None = None) -> dict:
        """The extra outputs (self.outputs) of a block of rows from r0 down,
        by the AOV_ONLY variant of the shade kernel: the values tile() gives,
        without the colour (baker/bands.py: after the band's colour is
        filled).  ext_ids (rows, tw) int32 of a whole-width block; out:
        optional name -> C-contiguous float32 destination of its shape.
        Returns name -> (rows, tw) or (rows, tw, 3) float32; waits for them."""
        cl, q = self.device.cl, self.device.queue
        th, tw = ext_ids.shape
        if self._aov_kernel is None:
            self._aov_kernel = self.device.kernel("shade.cl", "shade",
                                                  aov_defines(self.params, self.outputs))
        ids = np.ascontiguousarray(ext_ids, np.int32)
        id_buf = self.pool.get("aov ext", ids.nbytes)
        cl.enqueue_copy(q, id_buf, ids)
        shapes = {"light": (th, tw), "position": (th, tw, 3), "normal": (th, tw, 3)}
        host = {}
        for k in self.outputs:
            dst = (out or {}).get(k)
            host[k] = np.empty(shapes[k], np.float32) if dst is None else dst
        bufs = {k: self.pool.get(f"aov {k}", host[k].nbytes) for k in host}
        self.launch(id_buf, 0, r0, tw, th, bufs, self._aov_kernel)
        if self.user_file:  # a user's pattern may never return: Ctrl-C must land
            from .device import wait_interruptibly

            wait_interruptibly(self.device)
        for k in host:
            cl.enqueue_copy(q, host[k], bufs[k])
        return host

    def enqueue_band(self, ext: np.ndarray, r0: int, encoder) -> list:
        """Enqueue a band's shading, fill and encode, waiting for none of it:
        the same kernels, buffers and order as tile(fill=True, encode=...),
        so the same pixels.  ext (rows, W) int32 ext ids (kept alive by the
        queue until copied); encoder: an encode.BandEncoder.  Returns its
        blocks still being made (encode.EncodedBlock); the filled colour
        stays on the device (finish_band)."""
        from .fill import enqueue_push_pull

        cl, q = self.device.cl, self.device.queue
        rows, w = ext.shape
        ext = np.ascontiguousarray(ext, np.int32)
        id_buf = self.pool.get("ext", ext.nbytes)
        cl.enqueue_copy(q, id_buf, ext, is_blocking=False)
        color_buf = self.pool.get("color", rows * w * 16)
        self.launch(id_buf, 0, r0, w, rows, {"color": color_buf})
        enqueue_push_pull(self.device, color_buf, id_buf, rows, w, self.pool)
        return encoder.enqueue(color_buf, id_buf, r0, rows, self.pool)

    def finish_band(self, dest: np.ndarray | None) -> None:
        """Wait for the band enqueue_band enqueued, once its blocks are the
        writer's: the next band's raster (a cold bake) would wait for it
        anyway in the in-order queue, and the stage clocks then say which
        stage the device's time was.  dest: rows (rows, W, 4) float32 of
        the whole image's colour to copy the band's filled colour into (PoCL
        makes even a non-blocking read of it wait), or None."""
        q = self.device.queue
        if self.user_file:  # a user's pattern may never return: Ctrl-C must land
            from .device import wait_interruptibly

            wait_interruptibly(self.device)
        if dest is None:
            q.finish()
        else:
            self.device.cl.enqueue_copy(q, dest, self.pool.get("color", dest.nbytes))

    def launch(self, id_buf, x0: int, r0: int, tw: int, th: int, bufs: dict,
               kernel=None) -> None:
        """Enqueue the shade kernel (or `kernel`, a variant of it) on a (th,
        tw) tile already on the device.

        id_buf: (th, tw) int32 ext ids; bufs: name -> device buffer of the
        tile's outputs ("color" (th, tw, 4) float32 and those of
        self.outputs).  The throughput benchmark times this call alone."""
        cl = self.device.cl
        spare = None
        args = []
        for k in ("color", "light", "position", "normal"):
            buf = bufs.get(k)
            if buf is None:  # unused by this variant; OpenCL wants a buffer anyway
                spare = spare or cl.Buffer(self.device.context, cl.mem_flags.READ_WRITE, 16)
                buf = spare
            args.append(buf)
        (kernel or self.kernel)(
            self.device.queue, (-(-tw // self.shade_w), th), None,
            id_buf, np.int32(self.height), np.int32(x0), np.int32(r0), np.int32(tw),
            np.int32(th), self.tri_buf, self.anchor_buf, np.int32(self.n_tris),
            self.l_buf, self.p_buf, *args,
        )

