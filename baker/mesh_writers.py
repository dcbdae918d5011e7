"""The UV mesh files: what .obj and .glb imply, and their writers.

An .obj comes with an .mtl beside it whose map_Kd names the texture; a .glb
embeds an opaque 8-bit sRGB PNG of the colour instead, so it needs the
colour in memory (the pipeline keeps an 8-bit copy when it streams bands).
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .files import Transaction, check_not_input, check_writable, format_for


@dataclass(frozen=True)
class MeshFormat:
    """What writing a UV mesh with a given extension means.

    embeds_texture: the file holds an 8-bit copy of the colour texture (GLB),
    written after the bands; else it refers to the texture file (OBJ + MTL)
    and can be formatted while the bands shade.
    companions: the other files written with it, from its path."""

    ext: str
    description: str
    embeds_texture: bool
    companions: Callable[[str], list[str]]

    def outputs(self, path: str) -> list[str]:
        """Every file written for the mesh `path`, the mesh first."""
        return [path, *self.companions(path)]


def mtl_path(obj_path: str) -> str:
    return os.path.splitext(obj_path)[0] + ".mtl"


MESH_FORMATS = {
    ".obj": MeshFormat(".obj", "Wavefront OBJ + MTL naming the texture", False,
                       lambda p: [mtl_path(p)]),
    ".glb": MeshFormat(".glb", "binary glTF with the colour as an embedded 8-bit PNG", True,
                       lambda p: []),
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
    check_writable(path)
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
