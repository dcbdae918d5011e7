"""Previews: a picture of the baked mesh wearing its texture, the book's view
(Figure 6.4 for this mesh), and the two side by side with their difference.

``preview_bake(result, path)`` draws a BakeResult; ``preview_files(mesh,
texture, path, params)`` draws a UV mesh and texture a bake wrote (``bake
preview``).  Rendering: baker/preview/screen.py (camera, clipping), kernels/preview.cl
via baker/preview/render.py.  Files are 8-bit sRGB PNGs with an unassociated
alpha (0 on the background, the covered fraction on the silhouette), written
atomically with OpenImageIO.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from ..colour import encode_display, linear_to_srgb
from ..errors import BakeInputError
from ..io.files import atomic_write, check_writable
from .screen import DEFAULT_SIZE, outside_share, screen_triangles

AGREE = 2.0 / 255.0  # --preview-compare reports the share of pixels within this
# a preview warns when more of the surface than this lies outside its view
# (a big object at the book's modelview, translate(0, 0, -5), is cut off)
CROPPED = 0.01
DIFF_GAIN = 8.0  # the difference panel shows |texture view - book view| x DIFF_GAIN
# what a comparison reports when the two views cannot agree by construction
TEXEL_DIFFERS = ("lighting: the texture is lit per texel (--lighting texel), the book's view "
                 "per vertex (Listing 6.1), so they differ wherever the light bends across "
                 "a triangle; bake with --lighting vertex to compare the pattern alone")


@dataclass
class PreviewRequest:
    """What to draw: path (.png), size (W, H), and which view: the texture
    (default), the book's (book), or both with their difference (compare)."""

    path: str
    size: tuple[int, int] = DEFAULT_SIZE
    book: bool = False
    compare: bool = False

    def check(self, flag: str = "--preview") -> None:
        """Refuse an unwritable or non-PNG path before any work (flag: the
        option that named it)."""
        if os.path.splitext(self.path)[1].lower() != ".png":
            raise BakeInputError(f"{flag} must name a .png file, got {self.path!r}")
        check_writable(self.path, flag)

    @property
    def modes(self) -> tuple[str, ...]:
        if self.compare:
            return ("texture", "book")
        return ("book",) if self.book else ("texture",)


def render_views(device, mesh, params, size: tuple[int, int], modes: tuple[str, ...],
                 texture: np.ndarray | None) -> dict[str, np.ndarray]:
    """mode -> (H, W, 4) float32 pixels (display RGB, unassociated; coverage A).

    mesh: anything with positions, normals (V, 3), uvs (V, 2), faces (F, 3);
    texture: (TH, TW, >=3) float display RGB, row 0 = largest v (mode texture)."""
    from ..pattern_coords import fit_params
    from .render import PreviewRenderer

    # a UV mesh and texture from files come with the bake's options as
    # given: --frame auto and --bricks-across are fitted to this mesh, as
    # the bake fitted them (a BakeResult's params are fitted already)
    params = fit_params(params, mesh.positions)
    tris = screen_triangles(mesh.positions, mesh.normals, mesh.uvs, mesh.faces, params, size)
    renderer = PreviewRenderer(device, tris, params)
    return {m: renderer.render(m, texture) for m in modes}


def agreement(a: np.ndarray, b: np.ndarray, tol: float = AGREE) -> tuple[float, int]:
    """(share, count) of the object pixels (alpha > 0 in either of the (H, W,
    4) images) whose RGB differ by at most tol in every channel."""
    obj = (a[..., 3] > 0) | (b[..., 3] > 0)
    err = np.abs(a[..., :3] - b[..., :3]).max(axis=-1)[obj]
    return (float((err <= tol + 1e-7).mean()) if err.size else 1.0), int(err.size)


def compare_sheet(tex: np.ndarray, book: np.ndarray) -> np.ndarray:
    """(H, 3W, 4) float32: texture view | book view | difference x DIFF_GAIN,
    laid out with OpenImageIO (the difference is opaque on the object)."""
    import OpenImageIO as oiio
    from OpenImageIO import ImageBufAlgo as iba

    h, w = tex.shape[:2]
    a, b = oiio.ImageBuf(np.ascontiguousarray(tex)), oiio.ImageBuf(np.ascontiguousarray(book))
    diff = iba.mul(iba.absdiff(a, b), (DIFF_GAIN,) * 3 + (0.0,))
    alpha = np.maximum(tex[..., 3], book[..., 3])
    diff_px = diff.get_pixels(oiio.FLOAT)
    diff_px[..., 3] = alpha > 0
    sheet = oiio.ImageBuf(oiio.ImageSpec(3 * w, h, 4, oiio.FLOAT))
    for k, panel in enumerate((a, b, oiio.ImageBuf(np.ascontiguousarray(diff_px)))):
        iba.paste(sheet, k * w, 0, 0, 0, panel)
    return sheet.get_pixels(oiio.FLOAT)


def write_png(path: str, pixels: np.ndarray) -> str:
    """Write (H, W, 4) float display RGB + alpha as an 8-bit sRGB PNG with an
    unassociated alpha, atomically."""
    import OpenImageIO as oiio

    code = encode_display(pixels, 8)
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 4, oiio.UINT8)
    spec.attribute("oiio:ColorSpace", "srgb_rec709_scene")
    spec.attribute("oiio:UnassociatedAlpha", 1)  # colour is not premultiplied

    def write(tmp: str) -> None:
        buf = oiio.ImageBuf(spec)
        buf.set_pixels(oiio.ROI(), np.ascontiguousarray(code))
        if not buf.write(tmp):
            raise OSError(f"writing {path}: {buf.geterror() or oiio.geterror()}")

    return atomic_write(path, write)


def draw(device, mesh, params, request: PreviewRequest, texture: np.ndarray | None) -> dict:
    """Render and write `request`; a JSON-able report (path, size, seconds,
    for compare the share of object pixels within 2/255 and ``differs``, what
    the views do differently (the light, after --lighting texel), and a warning when
    the view cuts the object off: view_cropped = share of its surface
    outside, see screen.outside_share)."""
    from ..pattern_coords import fit_params

    t0 = time.perf_counter()
    fitted = fit_params(params, mesh.positions)
    views = render_views(device, mesh, fitted, request.size, request.modes, texture)
    report: dict = {"path": request.path, "size": list(request.size),
                    "view": "compare" if request.compare else request.modes[0]}
    cropped = outside_share(mesh.positions, mesh.faces, fitted, request.size)
    if cropped > CROPPED:
        report["view_cropped"] = round(cropped, 4)
        report["warning"] = crop_warning(cropped, params)
    if request.compare:
        share, n = agreement(views["texture"], views["book"])
        report.update(within_2_255=round(share, 6), object_pixels=n)
        if fitted.lighting == "texel":
            report["differs"] = TEXEL_DIFFERS
        image = compare_sheet(views["texture"], views["book"])
    else:
        image = views[request.modes[0]]
    write_png(request.path, image)
    report["seconds"] = round(time.perf_counter() - t0, 4)
    return report


def crop_warning(share: float, params) -> str:
    """The one line saying how much of the object a preview cuts off, and the fix."""
    what = ("the object lies outside the preview's view" if share >= 0.995
            else f"about {100 * share:.0f} % of the object's surface lies outside the "
            "preview's view")
    fix = ("--frame auto fits the object in the view (and lights it from there)"
           if params.frame != "auto" else "a wider --preview-size shows more of it")
    return f"{what}: {fix}"


# a UDIM preview reads its tiles into one texture of at most about this many
# texels, every tile box-filtered alike as it is read (read_texture) beyond it
UDIM_TEXELS = 1 << 24


@dataclass
class _DrawnMesh:
    """What render_views reads of a mesh: positions, normals (V, 3) float64,
    uvs (V, 2) float64, faces (F, 3) int64."""

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    faces: np.ndarray


def udim_view(mesh, pattern: str, texels: int = UDIM_TEXELS):
    """(mesh with its UDIM UVs mapped onto one texture, that texture (TH, TW,
    3) float32 display RGB): the tiles of `pattern` (a path holding
    udim.PATTERN) that the mesh's faces lie in, side by side as UDIM lays
    them out (tile 1001 + u + 10 v at column u, row v from the bottom).  A
    tile the faces use but no file holds is refused (BakeInputError)."""
    from ..unwrap.udim import FIRST_TILE, PATTERN, TILES_PER_ROW, face_tiles

    uvs = np.asarray(mesh.uvs, np.float64)
    faces = np.asarray(mesh.faces, np.int64).reshape(-1, 3)
    used = np.unique(face_tiles(uvs, faces)) if len(faces) else np.zeros(1, np.int64)
    if used.min() < 0 or used.max() >= 100:
        raise BakeInputError("the UV mesh's UVs lie outside UDIM tiles 1001-1100")
    cols = int((used % TILES_PER_ROW).max()) + 1
    rows = int((used // TILES_PER_ROW).max()) + 1
    # each tile read at most `side` a side (box-filtered by read_texture), so
    # the rows x cols of them stay within `texels`
    side = max(1, min(TEXTURE_SIDE, int(np.sqrt(texels / (rows * cols)))))
    tiles = {k: read_texture(pattern.replace(PATTERN, str(FIRST_TILE + k)), side)
             for k in used.tolist()}
    th, tw = next(iter(tiles.values())).shape[:2]
    if any(t.shape[:2] != (th, tw) for t in tiles.values()):
        raise BakeInputError(f"the UDIM tiles of {pattern} differ in size")
    texture = np.zeros((rows * th, cols * tw, 3), np.float32)
    for k, tile in tiles.items():
        c, r = k % TILES_PER_ROW, k // TILES_PER_ROW  # row 0 of an image is its top
        texture[(rows - 1 - r) * th:(rows - r) * th, c * tw:(c + 1) * tw] = tile
    drawn = _DrawnMesh(np.asarray(mesh.positions, np.float64),
                       np.asarray(mesh.normals, np.float64), uvs / (cols, rows), faces)
    return drawn, texture


def preview_bake(result, request: PreviewRequest, device=None) -> dict:
    """Draw a BakeResult (its UV mesh, texture and parameters); see draw().
    A UDIM bake's tiles are read back (udim_view)."""
    from ..device import get_device
    from ..unwrap.udim import tile_pattern

    mesh, texture = result.uvmesh, result.color
    if result.params.udim and "texture" in request.modes:
        pattern = tile_pattern(result.outputs[0]) if result.outputs else None
        if pattern is None:
            raise BakeInputError("a UDIM bake's preview reads its tiles: bake to a file")
        mesh, texture = udim_view(mesh, pattern)
    elif texture is None and "texture" in request.modes:  # a streamed bake: read it back
        texture = read_texture(result.outputs[0])
    device = device or get_device(result.params.device)
    return draw(device, mesh, result.params, request, texture)


def mesh_texture(mesh_path: str):
    """The colour texture a UV mesh file names: for an OBJ its MTL's
    ``map_Kd`` and for a USD layer (.usda, .usdc) its UsdUVTexture's file,
    either a path (a UDIM pattern too) relative to that file; for a GLB its
    embedded base colour (an 8-bit PNG: code values / 255) and for a .usdz
    the texture it packages, as a (TH, TW, 3) float32 display RGB array.
    BakeInputError when it names none."""
    import re

    ext = os.path.splitext(mesh_path)[1].lower()
    folder = os.path.dirname(os.path.abspath(mesh_path))
    found = None
    if ext == ".obj":
        with open(mesh_path, encoding="utf-8", errors="replace") as fh:
            libs = [line.split(None, 1)[1].strip() for line in fh
                    if line.startswith("mtllib ") and len(line.split(None, 1)) == 2]
        for lib in libs:
            lib_path = os.path.join(folder, lib)
            if os.path.isfile(lib_path):
                with open(lib_path, encoding="utf-8", errors="replace") as fh:
                    maps = [m.group(1).strip() for m in
                            (re.match(r"\s*map_Kd\s+(.+)", line) for line in fh) if m]
                if maps:
                    found = os.path.join(os.path.dirname(lib_path), maps[-1])
                    break
    elif ext in (".usda", ".usdc", ".usd", ".usdz"):
        from pxr import Usd, UsdShade  # usd-core: it read the mesh already

        stage = Usd.Stage.Open(mesh_path)  # kept: its prims expire with it
        for prim in stage.Traverse():
            shader = UsdShade.Shader(prim)
            file_input = shader.GetInput("file") if shader else None
            asset = file_input.Get() if file_input else None
            if asset is not None and asset.path:
                found = asset.path
                break
        if found is not None and ext == ".usdz":  # packaged: read from the zip
            return _packaged_texture(mesh_path, found)
        if found is not None:
            found = os.path.join(folder, found)
    elif ext == ".glb":
        import trimesh

        image = getattr(getattr(getattr(trimesh.load(mesh_path, force="mesh"), "visual", None),
                                "material", None), "baseColorTexture", None)
        if image is not None:
            return np.asarray(image.convert("RGB"), np.float32) / 255.0
    if found is None:
        raise BakeInputError(f"{mesh_path} names no colour texture: give TEXTURE "
                             "(bake preview UVMESH TEXTURE --out PATH.png)")
    return os.path.normpath(found)


def _packaged_texture(package: str, member: str) -> np.ndarray:
    """A texture inside a .usdz package (a zip) read as read_texture reads
    files: (TH, TW, 3) float32 display RGB."""
    import tempfile
    import zipfile

    name = os.path.normpath(member).replace(os.sep, "/")  # "./t.png" -> "t.png"
    with zipfile.ZipFile(package) as z, tempfile.TemporaryDirectory(prefix="baker-") as tmp:
        if name not in z.namelist():
            raise BakeInputError(f"{package} names texture {member!r}, which it does not hold")
        path = os.path.join(tmp, os.path.basename(name))
        with open(path, "wb") as fh:
            fh.write(z.read(name))
        return read_texture(path)


def preview_files(mesh_path: str, texture_path: str | None, request: PreviewRequest,
                  params) -> dict:
    """Draw a UV mesh and its colour texture from files (``bake preview``);
    with no `texture_path`, the texture the mesh file names (mesh_texture)."""
    from ..device import get_device
    from ..io.mesh import check_mesh_path, load_mesh
    from ..unwrap.udim import PATTERN

    check_mesh_path(mesh_path)
    request.check()
    textured = "texture" in request.modes
    source = None  # a path, a UDIM pattern (read with the mesh, below) or pixels
    if textured:
        source = texture_path if texture_path is not None else mesh_texture(mesh_path)
    udim = isinstance(source, str) and PATTERN in source
    texture = source if isinstance(source, np.ndarray) else None
    if isinstance(source, str) and not udim:
        texture = read_texture(source)
    mesh = load_mesh(mesh_path)
    if mesh.uvs is None and textured:
        raise BakeInputError(f"{mesh_path} has no UVs: pass the UV mesh a bake wrote "
                             "(its --mesh-out, by default <out stem>.obj)")
    if mesh.uvs is None:  # the book's view: any mesh, it reads no UVs
        mesh = _DrawnMesh(mesh.positions, mesh.normals, np.zeros((len(mesh.positions), 2)),
                          mesh.faces)
    if udim:
        mesh, texture = udim_view(mesh, source)
    return draw(get_device(params.device), mesh, params, request, texture)


# A preview reads a texture of at most this many texels a side: a larger one
# is box-filtered down as it is read, band by band (a 512^2 preview resolves
# far less, and a 16384^2 EXR read whole as float took 24 GB with its copies)
TEXTURE_SIDE = 4096


def read_texture(path: str, side: int = TEXTURE_SIDE) -> np.ndarray:
    """(TH, TW, 3) float32 display RGB of a colour texture, row 0 = top:
    float files (EXR, .tx) hold scene-linear values unless tagged sRGB and
    are encoded back; integer files hold display code values.  A texture
    more than `side` texels a side is read in bands and box-filtered by the
    smallest whole factor that fits (in linear light; edge texels repeated
    to fill the last block), so memory stays ~its output's."""
    import OpenImageIO as oiio

    if not os.path.isfile(path):
        raise BakeInputError(f"texture not found: {path}")
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # keep gutter colour under alpha 0
    inp = oiio.ImageInput.open(path, config)
    if inp is None:
        raise BakeInputError(f"cannot read texture {path}: {oiio.geterror().splitlines()[0]}")
    try:
        spec = inp.spec()
        factor = -(-max(spec.width, spec.height) // max(1, side))
        if spec.nchannels < 1:
            raise BakeInputError(f"cannot read texture {path}: it has no channels")
        linear = (spec.format.basetype in (oiio.FLOAT, oiio.HALF)
                  and not str(spec.getattribute("oiio:ColorSpace") or "").lower()
                  .startswith("srgb"))
        level = _mip_level(inp, side) if factor > 1 else 0
        if level:  # a MIP-mapped file (.tx): its first level that fits, box-filtered already
            spec = inp.spec(0, level)
            factor = 1
        if factor <= 1:
            px = inp.read_image(0, level, 0, min(3, spec.nchannels), oiio.FLOAT)
            rgb = _rgb(px, spec.height, spec.width)
            rgb = linear_to_srgb(rgb) if linear else rgb
        else:
            rgb = _box_read(inp, spec, factor, linear)
    finally:
        inp.close()
    if rgb is None or not np.all(np.isfinite(rgb)):
        raise BakeInputError(f"texture {path} holds non-finite values")
    return np.ascontiguousarray(rgb, np.float32)


def _rgb(px, height: int, width: int) -> np.ndarray:
    """(rows, W, 3) float32 from what ImageInput read (1 to 3 channels)."""
    if px is None:
        raise BakeInputError("cannot read the texture's pixels")
    px = np.asarray(px, np.float32).reshape(height, width, -1)
    return px[..., :3] if px.shape[2] >= 3 else np.repeat(px[..., :1], 3, axis=-1)


def _mip_level(inp, side: int) -> int:
    """The first MIP level of subimage 0 at most `side` texels a side, or 0."""
    level = 1
    while inp.seek_subimage(0, level):
        spec = inp.spec(0, level)
        if max(spec.width, spec.height) <= side:
            return level
        level += 1
    inp.seek_subimage(0, 0)
    return 0


def _box_read(inp, spec, factor: int, linear: bool) -> np.ndarray:
    """(ceil(H / f), ceil(W / f), 3) float32 display RGB: the texture's f x f
    block means in linear light, read some rows of blocks at a time (whole
    tiles' rows for a tiled file)."""
    import math

    from ..colour import srgb_to_linear

    h, w, f = spec.height, spec.width, factor
    oh, ow = -(-h // f), -(-w // f)
    out = np.empty((oh, ow, 3), np.float32)
    # output rows per band: ~16M texels read at once; a tiled file's bands
    # start on tile rows (tile_height divides step * f)
    step = max(1, (1 << 22) // (w * f))
    th = spec.tile_height
    if spec.tile_width > 0 and th > 0:
        unit = th // math.gcd(th, f)
        step = max(unit, step // unit * unit)
    nch = min(3, spec.nchannels)
    for r0 in range(0, oh, step):
        r1 = min(oh, r0 + step)
        y0, y1 = r0 * f, min(h, r1 * f)
        if spec.tile_width > 0:
            px = inp.read_tiles(0, 0, 0, w, y0, y1, 0, 1, 0, nch, "float")
        else:
            px = inp.read_scanlines(0, 0, y0, y1, 0, 0, nch, "float")
        band = _rgb(px, y1 - y0, w)
        band = band if linear else srgb_to_linear(band)
        if (y1 - y0, w) != ((r1 - r0) * f, ow * f):  # the last blocks: edge texels repeated
            band = np.pad(band, ((0, (r1 - r0) * f - (y1 - y0)), (0, ow * f - w), (0, 0)),
                          mode="edge")
        # f strided adds down, then across (far faster than a 5-D mean)
        rows = band[0::f].copy()
        for k in range(1, f):
            rows += band[k::f]
        block = rows[:, 0::f].copy()
        for k in range(1, f):
            block += rows[:, k::f]
        out[r0:r1] = linear_to_srgb(block * (1.0 / (f * f)))  # per band: no float64 image
    return out
