"""Writing results: textures with OpenImageIO, the UV mesh, atomic writes.

Knows nothing of OpenCL.  Colour conventions (SPEC §3): the shader's values
are display values (the book's framebuffer, no colour management).  PNG and
TIFF store them as sRGB-encoded integers; EXR stores scene-linear values
(sRGB decoded) unless ``raw`` is set, with the colour space in its header.
"""

from __future__ import annotations

import io
import json
import os
import secrets
import tempfile
from dataclasses import dataclass, field

import numpy as np

from .errors import BakeInputError, BakeInternalError

TEXTURE_EXTS = (".exr", ".png", ".tif", ".tiff", ".tx")
MESH_EXTS = (".obj", ".glb")


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decode, float in -> float out (values clamped to >= 0)."""
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    return np.where(x <= 0.0031308, x * 12.92, 1.055 * np.power(x, 1 / 2.4) - 0.055)


# -------------------------------------------------------------- atomic ---
@dataclass
class Transaction:
    """Stage every output under a temporary name in its own folder; ``commit``
    renames them all into place, ``abort`` deletes them.  A failed or killed
    bake therefore leaves earlier files untouched and nothing half written."""

    staged: list[tuple[str, str]] = field(default_factory=list)

    def stage(self, final: str) -> str:
        folder, name = os.path.split(os.path.abspath(final))
        stem, ext = os.path.splitext(name)
        # keep the extension: OpenImageIO chooses the format by it
        tmp = os.path.join(folder, f".{stem}.tmp-{os.getpid()}-{secrets.token_hex(4)}{ext}")
        self.staged.append((tmp, final))
        return tmp

    def commit(self) -> list[str]:
        done = []
        for tmp, final in self.staged:
            os.replace(tmp, final)
            done.append(final)
        self.staged = []
        return done

    def abort(self) -> None:
        for tmp, _ in self.staged:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
        self.staged = []


def check_writable(path: str, kinds: tuple[str, ...], what: str) -> None:
    """Fail early (before any work) if `path` cannot be written."""
    ext = os.path.splitext(path)[1].lower()
    if ext not in kinds:
        raise BakeInputError(
            f"cannot write {what} {path!r}: unknown extension {ext or '(none)'!r}; "
            f"use {', '.join(kinds)}"
        )
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        if os.path.exists(folder):
            raise BakeInputError(f"output folder {folder} is a file, not a folder")
        raise BakeInputError(f"output folder does not exist: {folder} (create it first)")
    if os.path.isdir(path):
        raise BakeInputError(f"output path is a directory: {path}")
    # os.access() answers "yes" for root even on a read-only mount: try it
    try:
        fd, probe = tempfile.mkstemp(prefix=".baker-probe-", dir=folder)
    except OSError as exc:
        raise BakeInputError(
            f"output folder is not writable: {folder} ({exc.strerror or exc}); "
            "choose another --out folder"
        ) from None
    os.close(fd)
    os.unlink(probe)
    if os.path.exists(path) and not os.path.isfile(path):
        raise BakeInputError(f"output path exists and is not a regular file: {path}")
    if ext in (".exr", ".png", ".tif", ".tiff", ".tx") and not _oiio_can_write(ext):
        raise BakeInputError(
            f"this OpenImageIO build cannot write {ext} files ({path}); use .exr or .png"
        )


def check_not_input(path: str, source) -> None:
    """Refuse to write over the mesh being baked (e.g. ``bake wall.obj --out
    wall.png`` would write its UV mesh to wall.obj)."""
    if not isinstance(source, str | os.PathLike) or not os.path.exists(path):
        return
    if os.path.exists(source) and os.path.samefile(path, source):
        raise BakeInputError(
            f"the UV mesh would overwrite the input mesh {os.fspath(source)}: "
            "pass --mesh-out OTHER.obj or --no-mesh-out"
        )


def _oiio_can_write(ext: str) -> bool:
    """Whether OpenImageIO has a writer for this extension (.tx is written as TIFF)."""
    import OpenImageIO as oiio

    out = oiio.ImageOutput.create("probe" + (".tif" if ext == ".tx" else ext))
    if out is None:
        oiio.geterror()  # clear the pending error message
        return False
    return True


def sibling(path: str, suffix: str, ext: str | None = None) -> str:
    stem, e = os.path.splitext(path)
    return f"{stem}_{suffix}{ext or e}"


# -------------------------------------------------------------- images ---
def _assert_finite(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        raise BakeInternalError(f"refusing to write non-finite values in {name}")


def _write_oiio(path: str, pixels: np.ndarray, channels: list[str], fmt: str,
                attrs: dict, tx: bool = False) -> None:
    import OpenImageIO as oiio

    h, w, n = pixels.shape
    typedesc = {"half": oiio.HALF, "float": oiio.FLOAT, "uint8": oiio.UINT8,
                "uint16": oiio.UINT16}[fmt]
    spec = oiio.ImageSpec(w, h, n, typedesc)
    spec.channelnames = tuple(channels)
    if "A" in channels:
        spec.alpha_channel = channels.index("A")
    for k, v in attrs.items():
        spec.attribute(k, v)
    src = pixels.astype(np.float32) if fmt in ("half", "float") else pixels
    if tx:
        buf = oiio.ImageBuf(spec)
        buf.set_pixels(oiio.ROI(0, w, 0, h), src)
        config = oiio.ImageSpec(spec)
        config.attribute("maketx:filtername", "box")
        if not oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, buf, path, config):
            raise BakeInternalError(f"writing {path} failed: {oiio.geterror()}")
        return
    out = oiio.ImageOutput.create(path)
    if out is None:
        raise BakeInputError(f"OpenImageIO cannot write {path}: {oiio.geterror()}")
    try:
        if not out.open(path, spec):
            raise BakeInternalError(f"opening {path} failed: {out.geterror()}")
        if not out.write_image(np.ascontiguousarray(src)):
            raise BakeInternalError(f"writing {path} failed: {out.geterror()}")
    finally:
        out.close()


def encode_display(values: np.ndarray, bits: int) -> np.ndarray:
    """Display values in [0, 1] -> uint8/uint16 code values (round to nearest)."""
    top = (1 << bits) - 1
    q = np.rint(np.clip(values, 0.0, 1.0) * top)
    return q.astype(np.uint8 if bits == 8 else np.uint16)


def write_texture(txn: Transaction, path: str, color: np.ndarray, aovs: dict, params,
                  header: dict) -> list[str]:
    """Stage the texture (and for PNG/TIFF, one sibling file per extra output).

    color: (H, W, 4) float32 display RGB + coverage; aovs: name -> (H, W) or
    (H, W, 3) float32 ("mask" is the coverage).  Returns the final paths."""
    ext = os.path.splitext(path)[1].lower()
    _assert_finite("color", color)
    for k, v in aovs.items():
        _assert_finite(k, v)
    meta = {
        "Software": f"brick-baker {header.get('version', '')}",
        "baker:params": json.dumps(header.get("params", {}), sort_keys=True),
        "baker:version": str(header.get("version", "")),
    }
    written = []
    if ext == ".exr" or ext == ".tx":
        fmt = "half" if params.half else "float"
        rgb = color[..., :3] if params.raw else srgb_to_linear(color[..., :3])
        planes = [rgb.astype(np.float32), color[..., 3:4]]
        channels = ["R", "G", "B", "A"]
        for name, arr in aovs.items():
            arr = arr[..., None] if arr.ndim == 2 else arr
            planes.append(arr.astype(np.float32))
            if arr.shape[2] == 1:
                channels.append(f"{name}.Y")
            else:
                channels += [f"{name}.{c}" for c in "XYZ"]
        pixels = np.concatenate(planes, axis=2)
        attrs = dict(meta)
        attrs["oiio:ColorSpace"] = "srgb_rec709_scene" if params.raw else "lin_rec709_scene"
        if ext == ".exr":
            attrs["compression"] = "zip" if params.half else "zips"
        tmp = txn.stage(path)
        _write_oiio(tmp, pixels, channels, fmt, attrs, tx=(ext == ".tx"))
        written.append(path)
        return written
    # PNG / TIFF: display values, sRGB, opaque RGB unless --alpha
    bits = 16 if params.png16 else 8
    fmt = "uint16" if bits == 16 else "uint8"
    attrs = dict(meta)
    attrs["oiio:ColorSpace"] = "srgb_rec709_scene"
    if ext in (".tif", ".tiff"):
        attrs["compression"] = "zip"
    if params.alpha:
        pix, channels = encode_display(color, bits), ["R", "G", "B", "A"]
    else:
        pix, channels = encode_display(color[..., :3], bits), ["R", "G", "B"]
    _write_oiio(txn.stage(path), pix, channels, fmt, attrs)
    written.append(path)
    for name, arr in aovs.items():
        if name == "position":  # unbounded floats do not belong in an integer image
            dst = sibling(path, name, ".exr")
            _write_oiio(txn.stage(dst), arr.astype(np.float32), ["X", "Y", "Z"], "float",
                        {**meta, "compression": "zip", "oiio:ColorSpace": "Raw"})
        else:
            dst = sibling(path, name)
            data = arr * 0.5 + 0.5 if name == "normal" else arr
            data = data[..., None] if data.ndim == 2 else data
            chans = ["Y"] if data.shape[2] == 1 else ["R", "G", "B"]
            _write_oiio(txn.stage(dst), encode_display(data, bits), chans, fmt,
                        {**meta, "oiio:ColorSpace": "Raw"})
        written.append(dst)
    return written


# ---------------------------------------------------------------- mesh ---
def obj_text(uvmesh, mtl_name: str | None, material: str = "brick") -> str:
    """Wavefront OBJ of the UV mesh: positions (exact, %.17g), new UVs, the
    normals the lighting used, one material."""
    buf = io.StringIO()
    buf.write("# written by brick-baker\n")
    if mtl_name:
        buf.write(f"mtllib {mtl_name}\n")
    buf.write("o baked\n")
    np.savetxt(buf, uvmesh.positions, fmt="v %.17g %.17g %.17g")
    np.savetxt(buf, uvmesh.uvs, fmt="vt %.9f %.9f")
    np.savetxt(buf, uvmesh.normals, fmt="vn %.9g %.9g %.9g")
    if mtl_name:
        buf.write(f"usemtl {material}\n")
    f = uvmesh.faces + 1
    np.savetxt(buf, np.repeat(f, 3, axis=1), fmt="f %d/%d/%d %d/%d/%d %d/%d/%d")
    return buf.getvalue()


def mtl_text(texture_name: str, material: str = "brick") -> str:
    return (
        "# written by brick-baker\n"
        f"newmtl {material}\n"
        "Ka 0 0 0\nKd 1 1 1\nKs 0 0 0\nNs 1\nd 1\nillum 1\n"
        f"map_Kd {texture_name}\n"
    )


def write_obj(txn: Transaction, path: str, uvmesh, texture_path: str) -> list[str]:
    mtl_path = os.path.splitext(path)[0] + ".mtl"
    tex_rel = os.path.relpath(os.path.abspath(texture_path), os.path.dirname(os.path.abspath(path)))
    with open(txn.stage(path), "w", encoding="utf-8") as fh:
        fh.write(obj_text(uvmesh, os.path.basename(mtl_path)))
    with open(txn.stage(mtl_path), "w", encoding="utf-8") as fh:
        fh.write(mtl_text(tex_rel.replace(os.sep, "/")))
    return [path, mtl_path]


def write_glb(txn: Transaction, path: str, uvmesh, color: np.ndarray) -> list[str]:
    """GLB with the colour texture embedded as an opaque 8-bit sRGB PNG.

    color: (H, W, 4) float32 display values.  trimesh stores UVs in OBJ
    convention and flips v for glTF on export."""
    import trimesh
    from PIL import Image

    img = Image.fromarray(encode_display(color[..., :3], 8), mode="RGB")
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
