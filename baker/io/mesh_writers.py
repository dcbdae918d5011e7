"""The UV mesh files: what .obj, .glb and USD imply, and their writers.

An .obj comes with an .mtl beside it whose map_Kd names the texture; a .glb
embeds an opaque 8-bit sRGB PNG of the colour instead, so it needs the
colour in memory (the pipeline keeps an 8-bit copy when it streams bands).
A .usda or .usdc refers to the texture from a UsdPreviewSurface material
(baker/io/usd.py); a .usdz packages the texture file itself when the format
allows it (PNG, EXR), else an 8-bit sRGB PNG copy as the GLB does.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import BakeInternalError
from .files import Transaction, check_not_input, check_writable, format_for, temp_path
from .textures import TEXTURE_FORMATS
from .usd import GLTF_UNITS, USDZ_TEXTURES, SceneUnits, pxr_modules


@dataclass(frozen=True)
class MeshTexture:
    """The texture a UV mesh shows, as its writer needs it.

    path: the texture's final path; raw: the texture holds display values
    (--raw); units: the stage metadata a USD file declares.  For writers
    that embed the texture (written after it): staged, the temporary file
    now holding its bytes, and rgb, (H, W, 3) uint8 display code values with
    row 0 at the top (only when the format asks for it, see needs_rgb)."""

    path: str
    raw: bool = False
    units: SceneUnits = GLTF_UNITS
    staged: str | None = None
    rgb: np.ndarray | None = None


@dataclass(frozen=True)
class MeshFormat:
    """What writing a UV mesh with a given extension means.

    embeds_texture: the file holds the texture (GLB: an 8-bit copy of the
    colour; USDZ: the texture file), written after the bands; else it refers
    to the texture file (OBJ + MTL, USD) and can be written while the bands shade.
    companions: the other files written with it, from its path.
    write: stages the file(s) in a transaction; returns the final paths.
    rgb_for: whether it embeds an 8-bit copy of the colour for a given texture path."""

    ext: str
    description: str
    embeds_texture: bool
    companions: Callable[[str], list[str]]
    write: Callable[[Transaction, str, object, MeshTexture], list[str]]
    rgb_for: Callable[[str], bool] = lambda texture: False

    def needs_rgb(self, texture: str) -> bool:
        """Whether writing it with `texture` needs the colour as 8-bit display values."""
        return self.embeds_texture and self.rgb_for(texture)

    def check_available(self, path: str) -> None:
        """BakeInputError (exit 2) if writing `path` needs a missing optional package."""
        if self.ext in USD_MESH_EXTS:
            pxr_modules(f"writing {path}")

    def outputs(self, path: str) -> list[str]:
        """Every file written for the mesh `path`, the mesh first."""
        return [path, *self.companions(path)]


def mtl_path(obj_path: str) -> str:
    return os.path.splitext(obj_path)[0] + ".mtl"


def _obj(txn: Transaction, path: str, uvmesh, texture: MeshTexture) -> list[str]:
    return write_obj(txn, path, uvmesh, texture.path)


def _glb(txn: Transaction, path: str, uvmesh, texture: MeshTexture) -> list[str]:
    return write_glb(txn, path, uvmesh, texture.rgb)


def _usd(txn: Transaction, path: str, uvmesh, texture: MeshTexture) -> list[str]:
    return write_usd(txn, path, uvmesh, texture)


def _usdz(txn: Transaction, path: str, uvmesh, texture: MeshTexture) -> list[str]:
    return write_usdz(txn, path, uvmesh, texture)


USD_MESH_EXTS = (".usda", ".usdc", ".usdz")
MESH_FORMATS = {
    ".obj": MeshFormat(".obj", "Wavefront OBJ + MTL naming the texture", False,
                       lambda p: [mtl_path(p)], _obj),
    ".glb": MeshFormat(".glb", "binary glTF with the colour as an embedded 8-bit PNG", True,
                       lambda p: [], _glb, rgb_for=lambda texture: True),
    ".usda": MeshFormat(".usda", "USD text layer, UsdPreviewSurface reading the texture",
                        False, lambda p: [], _usd),
    ".usdc": MeshFormat(".usdc", "USD crate layer, UsdPreviewSurface reading the texture",
                        False, lambda p: [], _usd),
    ".usdz": MeshFormat(".usdz", "USD package holding the layer and the texture (PNG and "
                        "EXR as they are, others as an 8-bit PNG copy)", True, lambda p: [],
                        _usdz, rgb_for=lambda texture: not _usdz_packs(texture)),
}
MESH_EXTS = tuple(MESH_FORMATS)


def default_mesh_out(out: str) -> str:
    """The UV mesh written with texture `out` unless told otherwise."""
    return os.path.splitext(out)[0] + ".obj"


def mesh_format(path: str) -> MeshFormat:
    """The MeshFormat of `path`'s extension (BakeInputError if unknown)."""
    return format_for(path, MESH_FORMATS, "mesh")


def check_mesh_out(path: str, source: object) -> MeshFormat:
    """Fail early if the UV mesh `path` cannot be written or would overwrite
    `source`, the mesh being baked; returns its format."""
    fmt = mesh_format(path)
    fmt.check_available(path)
    check_writable(path, "--mesh-out")
    check_not_input(path, source)
    return fmt


def obj_text(uvmesh, mtl_name: str | None, material: str = "brick") -> str:
    """Wavefront OBJ of the UV mesh: positions (exact, %.17g), new UVs, the
    normals the lighting used, one material."""
    buf = io.StringIO()
    buf.write("# written by brick-baker\n")
    if mtl_name:
        buf.write(f"mtllib {mtl_name}\n")
    buf.write("o baked\n")
    _rows(buf, "v %.17g %.17g %.17g", uvmesh.positions)
    _rows(buf, "vt %.9f %.9f", uvmesh.uvs)
    _rows(buf, "vn %.9g %.9g %.9g", uvmesh.normals)
    if mtl_name:
        buf.write(f"usemtl {material}\n")
    f = uvmesh.faces + 1
    _rows(buf, "f %d/%d/%d %d/%d/%d %d/%d/%d", np.repeat(f, 3, axis=1))
    return buf.getvalue()


_ROWS_PER_CALL = 4096


def _rows(buf, fmt: str, arr: np.ndarray) -> None:
    """np.savetxt(buf, arr, fmt) byte for byte, one formatting call per 4096
    rows (savetxt formats row by row in Python: seconds for a 100k-triangle
    mesh).  arr: (N, K), any dtype fmt accepts.  The OBJ is formatted on a
    thread while the bake goes on; one call holds the GIL throughout, so a
    call per block of rows (a few ms each) lets the bake's own thread run."""
    arr = np.asarray(arr)
    line = fmt + "\n"
    for i in range(0, arr.shape[0], _ROWS_PER_CALL):
        block = arr[i : i + _ROWS_PER_CALL]
        buf.write((line * block.shape[0]) % tuple(block.ravel().tolist()))


def mtl_text(texture_name: str, material: str = "brick") -> str:
    return (
        "# written by brick-baker\n"
        f"newmtl {material}\n"
        "Ka 0 0 0\nKd 1 1 1\nKs 0 0 0\nNs 1\nd 1\nillum 1\n"
        f"map_Kd {texture_name}\n"
    )


def write_obj(txn: Transaction, path: str, uvmesh, texture_path: str) -> list[str]:
    """Stage the OBJ and its MTL (whose map_Kd is texture_path, relative)."""
    mtl = mtl_path(path)
    tex_rel = os.path.relpath(os.path.abspath(texture_path), os.path.dirname(os.path.abspath(path)))
    with open(txn.stage(path), "w", encoding="utf-8") as fh:
        fh.write(obj_text(uvmesh, os.path.basename(mtl)))
    with open(txn.stage(mtl), "w", encoding="utf-8") as fh:
        fh.write(mtl_text(tex_rel.replace(os.sep, "/")))
    return [path, mtl]


def write_glb(txn: Transaction, path: str, uvmesh, rgb: np.ndarray) -> list[str]:
    """Stage a GLB with the colour texture embedded as an opaque 8-bit sRGB PNG.

    rgb: (H, W, 3) uint8 display code values, row 0 at the top.  trimesh
    stores UVs in OBJ convention and flips v for glTF on export."""
    import trimesh
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(rgb), mode="RGB")
    material = trimesh.visual.material.PBRMaterial(
        name="brick", baseColorTexture=img, metallicFactor=0.0, roughnessFactor=1.0,
        baseColorFactor=[255, 255, 255, 255], alphaMode="OPAQUE",
    )
    mesh = trimesh.Trimesh(
        vertices=uvmesh.positions, faces=uvmesh.faces, vertex_normals=uvmesh.normals,
        visual=trimesh.visual.TextureVisuals(uv=uvmesh.uvs, material=material), process=False,
    )
    data = trimesh.exchange.gltf.export_glb(trimesh.Scene(mesh), include_normals=True)
    with open(txn.stage(path), "wb") as fh:
        fh.write(data)
    return [path]


def texture_color_space(texture: str, raw: bool) -> str:
    """UsdUVTexture's sourceColorSpace for a texture file: "raw" for the
    scene-linear float files (EXR, .tx), "sRGB" for display code values
    (PNG, TIFF, and a float file written with --raw)."""
    fmt = TEXTURE_FORMATS.get(os.path.splitext(texture)[1].lower())
    return "raw" if fmt is not None and fmt.layered and not raw else "sRGB"


def _usdz_packs(texture: str) -> bool:
    """Whether a .usdz may hold this texture file as it is."""
    return os.path.splitext(texture)[1].lower() in USDZ_TEXTURES


def _asset_path(target: str, layer: str) -> str:
    """`target` relative to the folder of `layer`, as a USD asset path
    ("./" anchors it to the layer rather than the resolver's search path)."""
    rel = os.path.relpath(os.path.abspath(target), os.path.dirname(os.path.abspath(layer)))
    rel = rel.replace(os.sep, "/")
    return rel if rel.startswith("../") else f"./{rel}"


def write_usd(txn: Transaction, path: str, uvmesh, texture: MeshTexture) -> list[str]:
    """Stage a .usda or .usdc (by `path`'s extension, which the temporary
    name keeps) whose material reads the texture file beside it."""
    from .usd import export_layer, uv_mesh_stage

    stage = uv_mesh_stage(uvmesh, _asset_path(texture.path, path),
                          texture_color_space(texture.path, texture.raw), texture.units)
    export_layer(stage, txn.stage(path))
    return [path]


def write_usdz(txn: Transaction, path: str, uvmesh, texture: MeshTexture) -> list[str]:
    """Stage a .usdz: a crate layer and the texture, the staged texture file
    itself when a package may hold its format, else an 8-bit sRGB PNG of
    `texture.rgb` (as the GLB embeds)."""
    from PIL import Image

    from .usd import uv_mesh_stage
    from .usd import write_usdz as package

    stem = os.path.splitext(os.path.basename(path))[0]
    layer_tmp = temp_path(os.path.splitext(path)[0] + ".usdc")
    png_tmp = None
    if _usdz_packs(texture.path):
        source, name = texture.staged, os.path.basename(texture.path)
        space = texture_color_space(texture.path, texture.raw)
    else:
        png_tmp = source = temp_path(os.path.splitext(path)[0] + ".png")
        name, space = os.path.splitext(os.path.basename(texture.path))[0] + ".png", "sRGB"
        Image.fromarray(np.ascontiguousarray(texture.rgb), mode="RGB").save(png_tmp)
    if source is None or not os.path.isfile(source):
        raise BakeInternalError(f"cannot package the texture in {path}: it was not staged")
    try:
        stage = uv_mesh_stage(uvmesh, f"./{name}", space, texture.units)
        package(txn.stage(path), stage, layer_tmp, f"{stem}.usdc", source, name)
    finally:
        if png_tmp is not None and os.path.exists(png_tmp):
            os.unlink(png_tmp)
    return [path]
