"""The UV mesh files: what .obj, .glb and USD imply, and their writers.

An .obj comes with an .mtl beside it whose map_Kd names the texture; a .glb
embeds an opaque 8-bit sRGB PNG of the colour instead, so it needs the
colour in memory (the pipeline keeps an 8-bit copy when it streams bands).
A .usda or .usdc refers to the texture from a UsdPreviewSurface material
(baker/io/usd.py); a .usdz packages the texture file itself when the format
allows it (PNG, EXR), else an 8-bit sRGB PNG copy as the GLB does.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import BakeInternalError
from .files import Transaction, check_not_input, check_writable, format_for, temp_path
from .frames import gltf_frame, object_arrays, object_names, placement, to_gltf
from .obj_lines import DEVICE_ROWS, face_lines, number_lines, text_device
from .textures import TEXTURE_FORMATS
from .usd import GLTF_UNITS, USDZ_TEXTURES, MeshScene, SceneUnits, pxr_modules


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
    return write_glb(txn, path, uvmesh, texture.rgb, texture.units)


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


def _scene_of(uvmesh) -> MeshScene | None:
    """The source scene a UV mesh is written object by object from, or None
    (a mesh without one; a loaded MeshData's `scene` is its raw nodes)."""
    scene = getattr(uvmesh, "scene", None)
    return scene if isinstance(scene, MeshScene) else None


def obj_text(uvmesh, mtl_name: str | None, material: str = "brick") -> str:
    """Wavefront OBJ of the UV mesh (obj_bytes) as text."""
    return obj_bytes(uvmesh, mtl_name, material).decode("utf-8")


class _Pieces:
    """A file's bytes in pieces: str written as UTF-8 (names), bytes as they are."""

    def __init__(self):
        self.parts: list[bytes] = []

    def write(self, piece: str | bytes) -> None:
        self.parts.append(piece.encode("utf-8") if isinstance(piece, str) else piece)

    def getvalue(self) -> bytes:
        return b"".join(self.parts)


def obj_bytes(uvmesh, mtl_name: str | None, material: str = "brick") -> bytes:
    """Wavefront OBJ of the UV mesh: positions (exact, %.17g), new UVs, the
    normals the lighting used, one material.  One object ``baked``, or with
    a source scene (uvmesh.scene) one ``o`` per source mesh, named after it,
    its faces after it (the vertices, world space, listed once before).
    UTF-8 (the names; the numbers are ASCII).  The lines are made on the
    process' OpenCL device where it has one (obj_lines.py), else by Python:
    the same bytes, so a device that fails (out of memory) hands them to
    Python."""
    device = text_device()
    if device is not None:
        try:
            return _obj_bytes(uvmesh, mtl_name, material, device)
        except device.cl.Error:
            pass
    return _obj_bytes(uvmesh, mtl_name, material, None)


def _obj_bytes(uvmesh, mtl_name: str | None, material: str, device) -> bytes:
    buf = _Pieces()
    buf.write("# written by brick-baker\n")
    if mtl_name:
        buf.write(f"mtllib {mtl_name}\n")
    scene = _scene_of(uvmesh)
    if scene is None:
        buf.write("o baked\n")
    _numbers(buf, device, "v", uvmesh.positions, "g", 17)
    _numbers(buf, device, "vt", uvmesh.uvs, "f", 9)
    _numbers(buf, device, "vn", uvmesh.normals, "g", 9)
    f = uvmesh.faces + 1
    groups = [("", np.arange(f.shape[0]))]
    if scene is not None:
        meshes = [n for n in scene.objects() if n.part is not None]
        names = object_names([n.path for n in meshes])
        groups = [(names[n.path], np.flatnonzero(scene.face_part == n.part)) for n in meshes]
    for name, rows in groups:
        if name:
            buf.write(f"o {name}\n")
        if mtl_name:
            buf.write(f"usemtl {material}\n")
        if device is not None and rows.size >= DEVICE_ROWS:
            buf.write(face_lines(device, f[rows]))
        else:
            _face_rows(buf, f[rows])
    return buf.getvalue()


def _numbers(buf, device, head: str, arr: np.ndarray, kind: str, precision: int) -> None:
    """The lines ``head %.P<kind> ...`` of arr (N, K): by the device's kernel
    (obj_lines.py) where there is one, else by Python; the same text."""
    if device is not None and np.shape(arr)[0] >= DEVICE_ROWS:
        buf.write(number_lines(device, head, arr, kind, precision))
    else:
        _rows(buf, head + f" %.{precision}{kind}" * np.shape(arr)[1], arr)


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


_FACE_BLOCK = 1 << 16
_POW10 = 10 ** np.arange(19, dtype=np.int64)


def _face_rows(buf, faces: np.ndarray) -> None:
    """The OBJ's face lines, ``f a/a/a b/b/b c/c/c`` (position, UV and normal
    share an index), byte for byte what ``_rows`` with ``%d`` writes, made
    by NumPy a block of rows at a time: Python's formatting took a second of
    CPU for a 1.3M-face mesh, most of the OBJ's time beside the bake.  Each
    block is laid out as fixed-width lines (every number given the block's
    widest digit count), and the padding is then dropped in one pass.
    faces: (F, 3) int, 1-based (positive)."""
    for i in range(0, faces.shape[0], _FACE_BLOCK):
        block = np.asarray(faces[i:i + _FACE_BLOCK], np.int64)
        n = np.maximum(np.searchsorted(_POW10, block, side="right"), 1)  # (B, 3) digits
        width = int(n.max())
        place = np.arange(width - 1, -1, -1)  # the power of ten of each digit column
        # (uint32 division is several times faster than int64's)
        kind = np.uint32 if width <= 9 else np.int64
        values, powers = block.astype(kind), _POW10[place].astype(kind)
        # (B, 3 corners, 3 copies, width digits + a separator), after "f "
        chars = np.empty((block.shape[0], 3, 3, width + 1), np.uint8)
        keep = np.empty(chars.shape, bool)
        digits = (values[:, :, None] // powers % kind(10)).astype(np.uint8) + ord("0")
        chars[..., :width] = digits[:, :, None, :]
        keep[..., :width] = (place[None, None, :] < n[:, :, None])[:, :, None, :]
        chars[..., width] = ord("/")
        chars[:, :2, 2, width] = ord(" ")
        chars[:, 2, 2, width] = ord("\n")
        keep[..., width] = True
        head = np.empty((block.shape[0], 2), np.uint8)
        head[:] = (ord("f"), ord(" "))
        line = np.concatenate([head, chars.reshape(block.shape[0], -1)], axis=1)
        mask = np.concatenate([np.ones_like(head, bool), keep.reshape(block.shape[0], -1)],
                              axis=1)
        buf.write(line[mask].tobytes().decode("ascii"))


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
    with open(txn.stage(path), "wb") as fh:
        fh.write(obj_bytes(uvmesh, os.path.basename(mtl)))
    with open(txn.stage(mtl), "w", encoding="utf-8") as fh:
        fh.write(mtl_text(tex_rel.replace(os.sep, "/")))
    return [path, mtl]


def write_glb(txn: Transaction, path: str, uvmesh, rgb: np.ndarray,
              units: SceneUnits = GLTF_UNITS) -> list[str]:
    """Stage a GLB with the colour texture embedded as an opaque 8-bit sRGB PNG.

    rgb: (H, W, 3) uint8 display code values, row 0 at the top.  trimesh
    stores UVs in OBJ convention and flips v for glTF on export.  `units`:
    the source's coordinates (a USD stage's upAxis and metersPerUnit),
    converted to glTF's Y up in metres.  Far from the origin (placement)
    the vertices are stored relative to their centre and the node holds it.
    With a source scene (uvmesh.scene) a node and mesh per object (_gltf_scene)."""
    import trimesh
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(rgb), mode="RGB")
    material = trimesh.visual.material.PBRMaterial(
        name="brick", baseColorTexture=img, metallicFactor=0.0, roughnessFactor=1.0,
        baseColorFactor=[255, 255, 255, 255], alphaMode="OPAQUE",
    )
    if _scene_of(uvmesh) is not None:
        scene = _gltf_scene(uvmesh, material, units)
    else:
        positions, normals = to_gltf(uvmesh.positions, uvmesh.normals, units)
        offset = placement(positions)
        mesh = trimesh.Trimesh(
            vertices=positions if offset is None else positions - offset, faces=uvmesh.faces,
            vertex_normals=normals,
            visual=trimesh.visual.TextureVisuals(uv=uvmesh.uvs, material=material),
            process=False,
        )
        if offset is None:
            scene = trimesh.Scene(mesh)
        else:
            scene = trimesh.Scene()
            node = np.eye(4)
            node[:3, 3] = offset
            scene.add_geometry(mesh, geom_name="baked", node_name="baked", transform=node)
    data = trimesh.exchange.gltf.export_glb(scene, include_normals=True)
    with open(txn.stage(path), "wb") as fh:
        fh.write(data)
    return [path]


def _gltf_scene(uvmesh, material, units: SceneUnits):
    """A trimesh Scene keeping the UV mesh's source scene (uvmesh.scene): a
    node per prim (named as object_names says), its local transform, the
    stage's frame taken to glTF's (Y up, metres) at the top nodes; a mesh per
    source mesh in its own space (relative to its centre far from the
    origin: frames.placement), all sharing `material`."""
    import trimesh

    scene_in = uvmesh.scene
    nodes = scene_in.objects()
    names = object_names([n.path for n in nodes])
    rotation, scale = gltf_frame(units)
    frame = np.eye(4)
    frame[:3, :3] = rotation * scale
    written = set()
    scene = trimesh.Scene()
    for node in nodes:
        parent = names[node.parent] if node.parent in written else "world"
        local = node.local if parent != "world" else frame @ node.local
        written.add(node.path)
        if node.part is None:
            scene.graph.update(frame_from=parent, frame_to=names[node.path], matrix=local)
            continue
        faces = uvmesh.faces[scene_in.face_part == node.part]
        p, n, uv, f = object_arrays(uvmesh.positions, uvmesh.normals, uvmesh.uvs, faces,
                                    node.world)
        offset = placement(p)
        if offset is not None:
            shift = np.eye(4)
            shift[:3, 3] = offset
            local, p = local @ shift, p - offset
        mesh = trimesh.Trimesh(vertices=p, faces=f, vertex_normals=n, process=False,
                               visual=trimesh.visual.TextureVisuals(uv=uv, material=material))
        scene.add_geometry(mesh, geom_name=names[node.path], node_name=names[node.path],
                           parent_node_name=parent, transform=local)
    return scene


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


def _stage(uvmesh, texture_asset: str, color_space: str, units: SceneUnits):
    """The UV mesh's USD stage: its source scene kept (uvmesh.scene), else
    the one mesh /baked/mesh."""
    from .usd import uv_mesh_stage, uv_scene_stage

    scene = _scene_of(uvmesh)
    if scene is not None:
        return uv_scene_stage(uvmesh, scene, texture_asset, color_space, units)
    return uv_mesh_stage(uvmesh, texture_asset, color_space, units)


def write_usd(txn: Transaction, path: str, uvmesh, texture: MeshTexture) -> list[str]:
    """Stage a .usda or .usdc (by `path`'s extension, which the temporary
    name keeps) whose material reads the texture file beside it."""
    from .usd import export_layer

    stage = _stage(uvmesh, _asset_path(texture.path, path),
                   texture_color_space(texture.path, texture.raw), texture.units)
    export_layer(stage, txn.stage(path))
    return [path]


def write_usdz(txn: Transaction, path: str, uvmesh, texture: MeshTexture) -> list[str]:
    """Stage a .usdz: a crate layer and the texture, the staged texture file
    itself when a package may hold its format, else an 8-bit sRGB PNG of
    `texture.rgb` (as the GLB embeds)."""
    from PIL import Image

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
        stage = _stage(uvmesh, f"./{name}", space, texture.units)
        package(txn.stage(path), stage, layer_tmp, f"{stem}.usdc", source, name)
    finally:
        if png_tmp is not None and os.path.exists(png_tmp):
            os.unlink(png_tmp)
    return [path]
