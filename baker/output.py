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
from .params import SCALAR_OUTPUTS

TEXTURE_EXTS = (".exr", ".png", ".tif", ".tiff", ".tx")
# rows per block handed to the EXR encoder thread (zip compresses 16 at a time)
EXR_BLOCK_ROWS = 128
MESH_EXTS = (".obj", ".glb")


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decode (values clamped to >= 0); float32 unless given float64.

    Evaluated in place, with the power only on the values that need it:
    this runs on every texel of every EXR band."""
    x = np.asarray(x)
    dtype = np.float64 if x.dtype == np.float64 else np.float32
    out = np.maximum(x, 0, dtype=dtype)
    high = out > 0.04045
    v = out[high]
    v += 0.055
    v /= 1.055
    np.power(v, 2.4, out=v)
    out /= 12.92
    out[high] = v
    return out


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


class _ImageFile:
    """One OpenImageIO output written band by band (scanlines, top first),
    or, for a tiled mip-mapped .tx, gathered and handed to make_texture."""

    def __init__(self, path: str, width: int, height: int, channels: list[str], fmt: str,
                 attrs: dict, tx: bool = False):
        import OpenImageIO as oiio

        self.oiio = oiio
        self.path, self.tx, self.fmt = path, tx, fmt
        typedesc = {"half": oiio.HALF, "float": oiio.FLOAT, "uint8": oiio.UINT8,
                    "uint16": oiio.UINT16}[fmt]
        spec = oiio.ImageSpec(width, height, len(channels), typedesc)
        spec.channelnames = tuple(channels)
        if "A" in channels:
            spec.alpha_channel = channels.index("A")
        for k, v in attrs.items():
            spec.attribute(k, v)
        self.spec = spec
        self.rows_written = 0
        self.pool = None
        self.pending: list = []
        if tx:
            self.full = np.zeros((height, width, len(channels)), np.float32)
            return
        self.out = oiio.ImageOutput.create(path)
        if self.out is None:
            raise BakeInputError(f"OpenImageIO cannot write {path}: {oiio.geterror()}")
        if not self.out.open(path, spec):
            msg = self.out.geterror()
            self.out = None
            raise BakeInternalError(f"opening {path} failed: {msg}")

    def write_rows(self, r0: int, pixels: np.ndarray, wait: bool = True) -> None:
        """pixels: (rows, W, C) in the file's type (float32, or float16 for a
        half scanline file; float32 for a .tx).

        wait=False hands the rows to this file's encoder thread and returns
        (OpenImageIO releases the GIL while it compresses, so the caller
        prepares the next rows meanwhile); the rows are written in order, the
        array must not change until close(), and a failure is raised by a
        later write_rows or by close()."""
        if r0 != self.rows_written:
            raise BakeInternalError("bands must be written top to bottom, in order")
        n = pixels.shape[0]
        if self.tx:
            self.full[r0 : r0 + n] = pixels
        elif wait and not self.pending:
            self._encode(r0, pixels)
        else:
            self._check_pending()
            if self.pool is None:
                from concurrent.futures import ThreadPoolExecutor

                self.pool = ThreadPoolExecutor(1, thread_name_prefix="baker-encode")
            self.pending.append(self.pool.submit(self._encode, r0, pixels))
            if wait:
                self._drain()
        self.rows_written += n

    def _encode(self, r0: int, pixels: np.ndarray) -> None:
        if not self.out.write_scanlines(r0, r0 + pixels.shape[0], 0,
                                        np.ascontiguousarray(pixels)):
            raise BakeInternalError(f"writing {self.path} failed: {self.out.geterror()}")

    def _check_pending(self) -> None:
        """Raise the error of a finished encode, if any; forget finished ones."""
        while self.pending and self.pending[0].done():
            self.pending.pop(0).result()

    def flush(self) -> None:
        """Wait until every row handed over so far is written (raises a failure)."""
        self._drain()

    def _drain(self) -> None:
        """Wait for every queued encode; raises the first failure."""
        try:
            while self.pending:
                self.pending.pop(0).result()
        finally:
            for f in self.pending:  # after a failure: drop or finish the rest
                if not f.cancel():
                    f.exception()
            self.pending = []

    def close(self) -> None:
        try:
            self._drain()
        finally:
            if self.pool is not None:
                self.pool.shutdown()
                self.pool = None
            self._close()

    def _close(self) -> None:
        if self.tx:
            oiio = self.oiio
            buf = oiio.ImageBuf(self.spec)
            buf.set_pixels(oiio.ROI(0, self.spec.width, 0, self.spec.height), self.full)
            config = oiio.ImageSpec(self.spec)
            config.attribute("maketx:filtername", "box")
            # TIFF (maketx' container) keeps no custom attributes: the bake
            # parameters go in its ImageDescription
            params = self.spec.getattribute("baker:params")
            if params:
                config.attribute("ImageDescription", f"brick-baker params {params}")
            if not oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, buf, self.path, config):
                raise BakeInternalError(f"writing {self.path} failed: {oiio.geterror()}")
            self.full = None
        elif self.out is not None:
            self.out.close()
            self.out = None


def encode_display(values: np.ndarray, bits: int) -> np.ndarray:
    """Display values in [0, 1] -> uint8/uint16 code values (round to nearest)."""
    top = (1 << bits) - 1
    q = np.rint(np.clip(values, 0.0, 1.0) * top)
    return q.astype(np.uint8 if bits == 8 else np.uint16)


class TextureSink:
    """Writes the texture (and, for PNG/TIFF, one sibling file per extra output)
    band by band into staged files of a Transaction, so memory does not grow
    with the image.  Bands arrive top to bottom.

    aov_names: extra outputs in order ("mask", "light", "position", "normal").
    """

    def __init__(self, txn: Transaction, path: str, width: int, height: int, params,
                 aov_names: tuple[str, ...], header: dict):
        self.path = path
        self.params = params
        self.aov_names = tuple(aov_names)
        self.ext = os.path.splitext(path)[1].lower()
        self.exr = self.ext in (".exr", ".tx")
        meta = {
            "Software": f"brick-baker {header.get('version', '')}",
            "baker:params": json.dumps(header.get("params", {}), sort_keys=True),
            "baker:version": str(header.get("version", "")),
        }
        self.files: list[tuple[str | None, _ImageFile]] = []
        self.paths = [path]
        if self.exr:
            channels = ["R", "G", "B", "A"]
            for name in self.aov_names:
                channels += [f"{name}.Y"] if name in SCALAR_OUTPUTS else [
                    f"{name}.{c}" for c in "XYZ"]
            attrs = dict(meta)
            attrs["oiio:ColorSpace"] = "srgb_rec709_scene" if params.raw else "lin_rec709_scene"
            if self.ext == ".exr":
                attrs["compression"] = "zip" if params.half else "zips"
            fmt = "half" if params.half else "float"
            self.files.append((None, _ImageFile(txn.stage(path), width, height, channels, fmt,
                                                attrs, tx=self.ext == ".tx")))
            return
        self.bits = 16 if params.png16 else 8
        fmt = "uint16" if self.bits == 16 else "uint8"
        attrs = dict(meta)
        attrs["oiio:ColorSpace"] = "srgb_rec709_scene"
        if self.ext in (".tif", ".tiff"):
            attrs["compression"] = "zip"
        channels = ["R", "G", "B", "A"] if params.alpha else ["R", "G", "B"]
        self.files.append((None, _ImageFile(txn.stage(path), width, height, channels, fmt,
                                            attrs)))
        for name in self.aov_names:
            if name == "position":  # unbounded floats do not belong in an integer image
                dst = sibling(path, name, ".exr")
                f = _ImageFile(txn.stage(dst), width, height, ["X", "Y", "Z"], "float",
                               {**meta, "compression": "zip", "oiio:ColorSpace": "Raw"})
            else:
                dst = sibling(path, name)
                chans = ["R", "G", "B"] if name == "normal" else ["Y"]
                f = _ImageFile(txn.stage(dst), width, height, chans, fmt,
                               {**meta, "oiio:ColorSpace": "Raw"})
            self.files.append((name, f))
            self.paths.append(dst)

    def write_band(self, r0: int, color: np.ndarray, aovs: dict) -> None:
        """color (rows, W, 4) float32 display RGB + coverage; aovs name ->
        (rows, W) or (rows, W, 3) float32.  Never writes a non-finite value."""
        _assert_finite("color", color)
        for k in self.aov_names:
            _assert_finite(k, aovs[k])
        if self.exr:
            f = self.files[0][1]
            # the previous band's blocks were compressed while this band was
            # shaded; wait for them, so at most one band is queued (bounded memory)
            f.flush()
            # blocks of rows: each is converted while the previous one is
            # compressed on the encoder thread (a whole number of EXR zip blocks)
            step = color.shape[0] if f.tx else EXR_BLOCK_ROWS
            for a in range(0, color.shape[0], step):
                b = min(color.shape[0], a + step)
                f.write_rows(r0 + a, self._exr_pixels(color[a:b], aovs, a, b, f), wait=False)
            return
        pix = color if self.params.alpha else color[..., :3]
        self.files[0][1].write_rows(r0, encode_display(pix, self.bits))
        for name, f in self.files[1:]:
            a = aovs[name]
            if name == "position":
                f.write_rows(r0, a.astype(np.float32))
                continue
            a = a * 0.5 + 0.5 if name == "normal" else a
            f.write_rows(r0, encode_display(a[..., None] if a.ndim == 2 else a, self.bits))

    def _exr_pixels(self, color: np.ndarray, aovs: dict, a: int, b: int,
                    f: _ImageFile) -> np.ndarray:
        """(b - a, W, C) EXR channels of rows a:b of a band: linear (or raw)
        RGB, coverage, the extra outputs.  color: (b - a, W, 4) float32.
        float16 for a half scanline file (NumPy rounds to nearest even, as
        OpenImageIO's own conversion does), else float32."""
        half = f.fmt == "half" and not f.tx
        pix = np.empty(color.shape[:2] + (f.spec.nchannels,), np.float16 if half else np.float32)
        rgb = color[..., :3] if self.params.raw else srgb_to_linear(color[..., :3])
        with np.errstate(over="ignore"):  # beyond 65504 is inf in a half file either way
            pix[..., :3] = rgb
            pix[..., 3] = color[..., 3]
            k = 4
            for name in self.aov_names:
                v = aovs[name][a:b]
                n = 1 if v.ndim == 2 else v.shape[2]
                pix[..., k : k + n] = v[..., None] if v.ndim == 2 else v
                k += n
        return pix

    def close(self) -> list[str]:
        for _, f in self.files:
            f.close()
        return list(self.paths)

    def discard(self) -> None:
        for _, f in self.files:
            try:
                f.close()
            except Exception:  # noqa: BLE001 - closing while unwinding another error
                pass


def write_texture(txn: Transaction, path: str, color: np.ndarray, aovs: dict, params,
                  header: dict) -> list[str]:
    """Stage a whole texture at once (see TextureSink). color (H, W, 4) float32."""
    h, w = color.shape[:2]
    sink = TextureSink(txn, path, w, h, params, tuple(aovs), header)
    try:
        sink.write_band(0, color, aovs)
    except BaseException:
        sink.discard()
        raise
    return sink.close()


# ---------------------------------------------------------------- mesh ---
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
    mesh).  The OBJ is formatted on a thread while the bake goes on; one call
    holds the GIL throughout, so a call per block of rows (a few ms each)
    lets the bake's own thread run in between."""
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
    mtl_path = os.path.splitext(path)[0] + ".mtl"
    tex_rel = os.path.relpath(os.path.abspath(texture_path), os.path.dirname(os.path.abspath(path)))
    with open(txn.stage(path), "w", encoding="utf-8") as fh:
        fh.write(obj_text(uvmesh, os.path.basename(mtl_path)))
    with open(txn.stage(mtl_path), "w", encoding="utf-8") as fh:
        fh.write(mtl_text(tex_rel.replace(os.sep, "/")))
    return [path, mtl_path]


def write_glb(txn: Transaction, path: str, uvmesh, rgb: np.ndarray) -> list[str]:
    """GLB with the colour texture embedded as an opaque 8-bit sRGB PNG.

    rgb: (H, W, 3) uint8 display code values.  trimesh stores UVs in OBJ
    convention and flips v for glTF on export."""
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
