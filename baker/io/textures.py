"""Texture files with OpenImageIO: what each extension implies, and the
band-by-band writer with its encoder thread.

Colour conventions (docs/conventions.md "Colour", baker/colour.py): PNG and TIFF store display
values as sRGB-encoded integers; EXR (and .tx) store scene-linear values
(sRGB decoded) unless ``raw`` is set, with the colour space in the header.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..colour import encode_display, srgb_to_linear
from ..errors import BakeInputError, BakeInternalError
from ..params import PNG_COMPRESSION, SCALAR_OUTPUTS
from .files import (
    WRITE_REFUSALS,
    Transaction,
    check_writable,
    format_for,
    write_error,
    write_refusal,
)

# rows per block handed to the EXR encoder thread (zip compresses 16 at a time)
EXR_BLOCK_ROWS = 128
# a .tx is gathered whole in memory (float32 RGBA + outputs) for make_texture,
# which makes a float copy of it and the MIP levels besides
TX_MAX_TEXELS = 8192 * 8192


@dataclass(frozen=True)
class TextureFormat:
    """What writing a texture with a given extension means.

    layered: one float file holding RGBA and every extra output as channels
    (``light.Y``, ``normal.X`` ...), scene-linear unless raw; else an integer
    file of display code values, one sibling file per extra output.
    mipmapped: a tiled MIP-mapped texture that OpenImageIO's make_texture
    builds from the whole image in memory (so at most TX_MAX_TEXELS).
    compressions: the "compression" attribute for (float, half) pixels.
    writer_ext: the extension whose OpenImageIO writer is needed."""

    ext: str
    description: str
    layered: bool
    mipmapped: bool = False
    compressions: tuple[str | None, str | None] = (None, None)
    writer_ext: str = ""

    def compression(self, half: bool) -> str | None:
        return self.compressions[1 if half else 0]


TEXTURE_FORMATS = {
    ".exr": TextureFormat(".exr", "OpenEXR scanlines, half or float, zip-compressed",
                          layered=True, compressions=("zips", "zip"), writer_ext=".exr"),
    ".png": TextureFormat(".png", "PNG, 8 or 16-bit sRGB code values", layered=False,
                          writer_ext=".png"),
    ".tif": TextureFormat(".tif", "TIFF, 8 or 16-bit sRGB code values, zip-compressed",
                          layered=False, compressions=("zip", "zip"), writer_ext=".tif"),
    ".tiff": TextureFormat(".tiff", "TIFF, 8 or 16-bit sRGB code values, zip-compressed",
                           layered=False, compressions=("zip", "zip"), writer_ext=".tiff"),
    ".tx": TextureFormat(".tx", "tiled MIP-mapped float TIFF (maketx), built in memory",
                         layered=True, mipmapped=True, writer_ext=".tif"),
}
TEXTURE_EXTS = tuple(TEXTURE_FORMATS)


# libpng's filter flags (png.h): PNG_FILTER_NONE, and the zlib levels that
# take it: at levels 1-3 the per-row filter search is most of the encoder's
# time (measured, docs/performance.md)
PNG_FILTER_NONE = 0x08
PNG_UNFILTERED_LEVELS = 3


def png_attributes(level: int) -> dict:
    """OpenImageIO's PNG writer attributes for zlib `level` (0-9): rows left
    unfiltered up to PNG_UNFILTERED_LEVELS, libpng's choice per row above."""
    attrs: dict = {"png:compressionLevel": int(level)}
    if level <= PNG_UNFILTERED_LEVELS:
        attrs["png:filter"] = PNG_FILTER_NONE
    return attrs


def ignored_options(fmt: TextureFormat, params) -> list[str]:
    """A note for each output option given that this format does not use
    (e.g. --16bit with an EXR), rather than ignoring it silently."""
    if fmt.layered:
        unused = [("png16", "--16bit", "it stores half floats (--float for 32-bit)"),
                  ("alpha", "--alpha", "its A channel always holds the coverage")]
    else:
        unused = [("half", "--float", "it stores 8 or 16-bit code values (--16bit)"),
                  ("raw", "--raw", "it always stores display values")]
    notes = []
    for field, flag, why in unused:
        value = getattr(params, field)
        if (not value) if field == "half" else value:
            notes.append(f"{flag} does not apply to a {fmt.ext} texture and is ignored: {why}")
    if fmt.ext != ".png" and params.png_compression != PNG_COMPRESSION:
        notes.append(f"--png-compression does not apply to a {fmt.ext} texture and is "
                     "ignored: it sets PNG's zlib level")
    return notes


@dataclass(frozen=True)
class DeviceEncoding:
    """What the device's encode kernel (kernels/encode.cl) makes of a band's
    shaded colour: the texture file's pixels, ready for OpenImageIO.

    half: EXR half RGBA, sRGB-decoded unless raw; else integer code values
    of `bits` (8 or 16) bits, RGB, or RGBA when alpha.  table: the decode's
    halves read from baker/encode_table.py's table (the same bits; False
    evaluates the decode, for the tests that check the table against it)."""

    half: bool
    raw: bool = False
    bits: int = 8
    alpha: bool = False
    table: bool = True

    @property
    def uses_table(self) -> bool:
        return self.half and not self.raw and self.table

    @property
    def channels(self) -> int:
        return 4 if self.half or self.alpha else 3

    @property
    def dtype(self) -> type:
        return np.float16 if self.half else (np.uint8 if self.bits == 8 else np.uint16)

    def defines(self) -> dict[str, object]:
        """-D options of kernels/encode.cl for this encoding."""
        d: dict[str, object] = {"ENC_CHUNK": ENCODE_CHUNK}
        if self.half:
            d["ENC_HALF"] = True
            if self.raw:
                d["ENC_RAW"] = True
            elif self.table:
                from ..encode_table import ENC_SHIFT

                d.update(ENC_TABLE=True, ENC_SHIFT=ENC_SHIFT)
        else:
            d["ENC_BITS"] = self.bits
            if self.alpha:
                d["ENC_ALPHA"] = True
        return d


# texels one encode work-item converts along a row (its counts are summed
# on the host: (W / ENCODE_CHUNK) small records a row)
ENCODE_CHUNK = 64


def texture_format(path: str) -> TextureFormat:
    """The TextureFormat of `path`'s extension (BakeInputError if unknown)."""
    return format_for(path, TEXTURE_FORMATS, "texture")


def check_texture_out(path: str, width: int, height: int) -> TextureFormat:
    """Fail early (before any work) if the texture `path` cannot be written
    at width x height; returns its format."""
    fmt = texture_format(path)
    check_writable(path)
    if not _oiio_can_write(fmt.writer_ext):
        raise BakeInputError(
            f"this OpenImageIO build cannot write {fmt.ext} files ({path}); use .exr or .png"
        )
    if fmt.mipmapped and width * height > TX_MAX_TEXELS:
        raise BakeInputError(
            f"{fmt.ext} output is built in memory: at most {TX_MAX_TEXELS} texels; "
            "bake an .exr and convert it with maketx"
        )
    return fmt


def _oiio_can_write(ext: str) -> bool:
    """Whether OpenImageIO has a writer for files named ``*<ext>``."""
    import OpenImageIO as oiio

    out = oiio.ImageOutput.create("probe" + ext)
    if out is None:
        oiio.geterror()  # clear the pending error message
        return False
    return True


def sibling(path: str, suffix: str, ext: str | None = None) -> str:
    """``<stem>_<suffix><ext>`` beside `path` (ext: path's own by default)."""
    stem, e = os.path.splitext(path)
    return f"{stem}_{suffix}{ext or e}"


def texture_outputs(path: str, aov_names: tuple[str, ...] | list[str],
                    siblings: Callable[..., str] = sibling) -> list[str]:
    """Every file a bake writes for texture `path` with these extra outputs
    (what TextureSink stages), the texture first: a layered format holds them
    all as channels, else one sibling each (``position`` as float EXR);
    `siblings` names them (udim.tile_sibling for a UDIM tile)."""
    if texture_format(path).layered:
        return [path]
    return [path] + [siblings(path, n, ".exr" if n == "position" else None) for n in aov_names]


def _assert_finite(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        raise BakeInternalError(f"refusing to write non-finite values in {name}")


HALF_MAX = 65504.0  # the largest finite half float


def _assert_fits_half(pix: np.ndarray, channels: list[str], path: str) -> None:
    """The finiteness check on the values as stored: pix (rows, W, C) float16.
    A finite float32 beyond 65504 becomes inf in half (e.g. positions of a
    large object): refuse rather than write it."""
    finite = np.isfinite(pix).all(axis=(0, 1))
    if not finite.all():
        bad = [c for c, ok in zip(channels, finite, strict=True) if not ok]
        raise BakeInputError(
            f"{', '.join(bad)} exceed half float's range (65504) in {path}: "
            "bake with --float for 32-bit channels"
        )


class _ImageFile:
    """One OpenImageIO output written band by band (scanlines, top first),
    or, for a tiled mip-mapped .tx, gathered and handed to make_texture."""

    def __init__(self, path: str, width: int, height: int, channels: list[str], fmt: str,
                 attrs: dict, mipmapped: bool = False, name: str | None = None):
        import OpenImageIO as oiio

        self.oiio = oiio
        self.path, self.tx, self.fmt = path, mipmapped, fmt
        # the final file's name, for messages (path is its staged temporary)
        self.name = name or path
        # the first failed write: OpenEXR never returns from a write after a
        # failed one, so no row is handed to OpenImageIO after it
        self.failure: BaseException | None = None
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
        if mipmapped:
            # the top level, filled band by band: make_texture works in float
            # (maketx' forcefloat), so a float buffer holding the values the
            # file's type rounds to is what a buffer of that type would give
            # it, without the float copy it would make of one
            top = oiio.ImageSpec(spec)
            top.set_format(oiio.FLOAT)
            self.full = oiio.ImageBuf(top)
            return
        self.out = oiio.ImageOutput.create(path)
        if self.out is None:
            raise BakeInputError(f"OpenImageIO cannot write {path}: {oiio.geterror()}")
        if not self.out.open(path, spec):
            msg = self.out.geterror()
            self.out = None
            raise self._write_failed(msg)

    def write_rows(self, r0: int, pixels: np.ndarray, wait: bool = True,
                   ready: Callable[[], None] | None = None,
                   release: Callable[[], None] | None = None) -> None:
        """pixels: (rows, W, C) in the file's type (float32, or float16 for a
        half scanline file; float32 for a .tx), C-contiguous or not.

        wait=False hands the rows to this file's encoder thread and returns
        (OpenImageIO releases the GIL while it compresses, so the caller
        prepares the next rows meanwhile); the rows are written in order, the
        array must not change until close(), and a failure is raised by a
        later write_rows or by close().  ready: called on the encoder
        thread before the rows are read (an encode_device.EncodedBlock's:
        it waits until the device has made them, and may refuse them);
        release: called there once they are written, or refused."""
        if r0 != self.rows_written:
            raise BakeInternalError("bands must be written top to bottom, in order")
        n = pixels.shape[0]
        if self.tx:
            self._put_top(r0, pixels)
        elif wait and not self.pending:
            self._encode(r0, pixels, ready, release)
        else:
            self._check_pending()
            if self.pool is None:
                from concurrent.futures import ThreadPoolExecutor

                self.pool = ThreadPoolExecutor(1, thread_name_prefix="baker-encode")
            self.pending.append(self.pool.submit(self._encode, r0, pixels, ready, release))
            if wait:
                self._drain()
        self.rows_written += n

    def _put_top(self, r0: int, pixels: np.ndarray) -> None:
        """Rows r0.. of a .tx's top level: float32 pixels (rows, W, C),
        rounded to the file's type by OpenImageIO's own conversion (a buffer
        of that type's) when it is not float."""
        oiio = self.oiio
        w, n, c = self.spec.width, pixels.shape[0], self.spec.nchannels
        rows = np.ascontiguousarray(pixels, np.float32)
        if self.fmt != "float":
            typed = oiio.ImageBuf(oiio.ImageSpec(w, n, c, self.spec.format))
            typed.set_pixels(oiio.ROI(0, w, 0, n, 0, 1, 0, c), rows)
            rows = typed.get_pixels(oiio.FLOAT)
        self.full.set_pixels(oiio.ROI(0, w, r0, r0 + n, 0, 1, 0, c), rows)

    def _encode(self, r0: int, pixels: np.ndarray, ready=None, release=None) -> None:
        try:
            if self.failure is not None:
                raise self.failure
            if ready is not None:
                ready()
            if not self.out.write_scanlines(r0, r0 + pixels.shape[0], 0,
                                            np.ascontiguousarray(pixels)):
                raise self._write_failed(self.out.geterror())
        except BaseException as exc:
            if self.failure is None:
                self.failure = exc
            raise
        finally:
            if release is not None:
                release()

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
            self._make_texture()
        elif self.out is not None:
            out, self.out = self.out, None
            ok = out.close()
            if ok and self.failure is None and not _png_complete(self.path):
                # OpenImageIO's PNG writer does not report a failed write: a
                # full disk leaves a file cut short, without its last chunk
                ok = False
            if not ok and self.failure is None:
                # (the last rows and the file's index are written on close)
                self.failure = self._write_failed(out.geterror() or "the file is cut short")
                raise self.failure

    def _write_failed(self, message: str) -> BaseException:
        """The error of a write OpenImageIO refused: a BakeWriteError naming
        the file and the cause when the system refuses writes there (a full
        disk, a file-size limit, a quota, an I/O error), else internal."""
        why = write_refusal(self.path)
        if why is not None and why.errno in WRITE_REFUSALS:
            return write_error(self.name, why, message)
        return BakeInternalError(f"writing {self.name} failed: {message}")

    def _make_texture(self) -> None:
        oiio = self.oiio
        buf = self.full
        config = oiio.ImageSpec(self.spec)
        config.attribute("maketx:filtername", "box")
        # TIFF (maketx' container) keeps no custom attributes: the bake
        # parameters go in its ImageDescription
        params = self.spec.getattribute("baker:params")
        if params:
            config.attribute("ImageDescription", f"brick-baker params {params}")
        if not oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, buf, self.path, config):
            self.failure = self._write_failed(oiio.geterror())
            raise self.failure
        self.full = None
        _restamp_mip_dates(self.path, date_stamp() or EPOCH_STAMP)


PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"  # the empty IEND chunk every PNG ends with


def _png_complete(path: str) -> bool:
    """False for a .png file that does not end with its IEND chunk (cut short);
    True for any other file."""
    if not path.lower().endswith(".png"):
        return True
    try:
        with open(path, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - len(PNG_END)))
            return fh.read() == PNG_END
    except OSError:
        return False


# OpenImageIO stamps the current time into EXR and TIFF files (DateTime) unless
# the spec holds one; an empty DateTime omits it.  So files are byte-identical
# for the same inputs: the time is SOURCE_DATE_EPOCH's (reproducible builds'
# convention) when set, else there is none.
DATE_RE = re.compile(rb"\d{4}:\d\d:\d\d \d\d:\d\d:\d\d")
EPOCH_STAMP = "1970:01:01 00:00:00"


def date_stamp() -> str:
    """The DateTime to write: SOURCE_DATE_EPOCH as UTC, or "" (none)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if not epoch.isdigit():
        return ""
    return time.strftime("%Y:%m:%d %H:%M:%S", time.gmtime(int(epoch)))


def _restamp_mip_dates(path: str, stamp: str) -> None:
    """maketx stamps every MIP level below the first with the current time
    (TIFF DateTime and an XMP CreateDate, the same 19 ASCII characters), what
    ever the spec says; overwrite them in place with `stamp`, same length, so
    the file's structure is untouched.  `path` is the staged temporary file."""
    with open(path, "r+b") as fh:
        data = fh.read()
        fixed = DATE_RE.sub(stamp.encode(), data)
        if fixed != data:
            fh.seek(0)
            fh.write(fixed)


class TextureSink:
    """Writes the texture (and, for PNG/TIFF, one sibling file per extra output)
    band by band into staged files of a Transaction, so memory does not grow
    with the image.  Bands arrive top to bottom.

    aov_names: extra outputs in order ("mask", "light", "position", "normal").
    """

    def __init__(self, txn: Transaction, path: str, width: int, height: int, params,
                 aov_names: tuple[str, ...], header: dict,
                 siblings: Callable[..., str] = sibling):
        self.path = path
        self.siblings = siblings
        self.params = params
        self.aov_names = tuple(aov_names)
        self.format = texture_format(path)
        self.ext = self.format.ext
        meta = {
            "Software": f"brick-baker {header.get('version', '')}",
            "baker:params": json.dumps(header.get("params", {}), sort_keys=True),
            "baker:version": str(header.get("version", "")),
            "DateTime": date_stamp(),
        }
        self.files: list[tuple[str | None, _ImageFile]] = []
        self.paths = [path]
        if self.format.layered:
            self._open_layered(txn, width, height, meta)
        else:
            self._open_display(txn, width, height, meta)

    def _open_layered(self, txn: Transaction, width: int, height: int, meta: dict) -> None:
        """One float file: RGBA, then each extra output's channels."""
        params = self.params
        channels = ["R", "G", "B", "A"]
        for name in self.aov_names:
            channels += [f"{name}.Y"] if name in SCALAR_OUTPUTS else [
                f"{name}.{c}" for c in "XYZ"]
        attrs = dict(meta)
        attrs["oiio:ColorSpace"] = "srgb_rec709_scene" if params.raw else "lin_rec709_scene"
        compression = self.format.compression(params.half)
        if compression:
            attrs["compression"] = compression
        fmt = "half" if params.half else "float"
        self.files.append((None, _ImageFile(txn.stage(self.path), width, height, channels, fmt,
                                            attrs, mipmapped=self.format.mipmapped,
                                            name=self.path)))

    def _open_display(self, txn: Transaction, width: int, height: int, meta: dict) -> None:
        """An integer file of display code values, and a sibling per extra output."""
        params, path = self.params, self.path
        self.bits = 16 if params.png16 else 8
        fmt = "uint16" if self.bits == 16 else "uint8"
        attrs = dict(meta)
        attrs["oiio:ColorSpace"] = "srgb_rec709_scene"
        compression = self.format.compression(params.half)
        if compression:
            attrs["compression"] = compression
        if self.ext == ".png":
            attrs.update(png_attributes(params.png_compression))
        channels = ["R", "G", "B", "A"] if params.alpha else ["R", "G", "B"]
        self.files.append((None, _ImageFile(txn.stage(path), width, height, channels, fmt,
                                            attrs, name=path)))
        for name in self.aov_names:
            if name == "position":  # unbounded floats do not belong in an integer image
                dst = self.siblings(path, name, ".exr")
                f = _ImageFile(txn.stage(dst), width, height, ["X", "Y", "Z"], "float",
                               {**meta, "compression": "zip", "oiio:ColorSpace": "Raw"},
                               name=dst)
            else:
                dst = self.siblings(path, name)
                chans = ["R", "G", "B"] if name == "normal" else ["Y"]
                extra = png_attributes(params.png_compression) if dst.endswith(".png") else {}
                f = _ImageFile(txn.stage(dst), width, height, chans, fmt,
                               {**meta, "oiio:ColorSpace": "Raw", **extra}, name=dst)
            self.files.append((name, f))
            self.paths.append(dst)

    def device_encoding(self) -> DeviceEncoding | None:
        """How the device may encode the colour file's pixels, or None when
        the host must (a float or .tx file, or an EXR holding extra outputs)."""
        if self.format.layered:
            if self.format.mipmapped or not self.params.half or self.aov_names:
                return None
            return DeviceEncoding(half=True, raw=bool(self.params.raw))
        return DeviceEncoding(half=False, bits=self.bits, alpha=bool(self.params.alpha))

    def write_band(self, r0: int, color: np.ndarray | None, aovs: dict,
                   encoded: np.ndarray | None = None) -> None:
        """color (rows, W, 4) float32 display RGB + coverage; aovs name ->
        (rows, W) or (rows, W, 3) float32.  Never writes a non-finite value.
        encoded: the colour file's pixels made on the device (see
        device_encoding; (rows, W, C) of its dtype, checked finite there, or
        a list of encode_device.EncodedBlock that check themselves), written
        as they are; color is then not needed."""
        if encoded is None:
            _assert_finite("color", color)
        for k in self.aov_names:
            _assert_finite(k, aovs[k])
        if self.format.layered:
            self._write_layered(r0, color, aovs, encoded)
            return
        # each file's encoder thread compresses the previous band while this
        # one was shaded; wait for them, so at most one band is queued
        # (bounded memory), then hand this band over (new arrays, not reused)
        for _, f in self.files:
            f.flush()
        if encoded is None:
            pix = color if self.params.alpha else color[..., :3]
            encoded = encode_display(pix, self.bits)
        _write_encoded(self.files[0][1], r0, encoded)
        for name, f in self.files[1:]:
            a = aovs[name]
            if name == "position":
                f.write_rows(r0, a.astype(np.float32), wait=False)
                continue
            a = a * 0.5 + 0.5 if name == "normal" else a
            f.write_rows(r0, encode_display(a[..., None] if a.ndim == 2 else a, self.bits),
                         wait=False)

    def _write_layered(self, r0: int, color: np.ndarray | None, aovs: dict,
                       encoded: np.ndarray | None) -> None:
        f = self.files[0][1]
        # the previous band's blocks were compressed while this band was
        # shaded; wait for them, so at most one band is queued (bounded memory)
        f.flush()
        if encoded is not None:  # ready: the encoder thread takes the band as it is
            _write_encoded(f, r0, encoded)
            return
        # blocks of rows: each is converted while the previous one is
        # compressed on the encoder thread (a whole number of EXR zip blocks);
        # a .tx's go into its top level, a block's temporaries at a time
        step = EXR_BLOCK_ROWS
        for a in range(0, color.shape[0], step):
            b = min(color.shape[0], a + step)
            f.write_rows(r0 + a, self._layered_pixels(color[a:b], aovs, a, b, f), wait=False)

    def _layered_pixels(self, color: np.ndarray, aovs: dict, a: int, b: int,
                        f: _ImageFile) -> np.ndarray:
        """(b - a, W, C) channels of rows a:b of a band: linear (or raw)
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
        if half:
            _assert_fits_half(pix, f.spec.channelnames, self.path)
        return pix

    def close(self) -> list[str]:
        for _, f in self.files:
            f.close()
        return list(self.paths)

    def discard(self) -> None:
        # an unfinished file is removed after: what its library says of it
        # (libpng's "No IDATs written into file") is not the bake's error
        with _stderr_silenced():
            for _, f in self.files:
                try:
                    f.close()
                except Exception:  # noqa: BLE001 - closing while unwinding another error
                    pass


@contextlib.contextmanager
def _stderr_silenced():
    """File descriptor 2 to /dev/null meanwhile (native libraries write there)."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
        devnull = os.open(os.devnull, os.O_WRONLY)
    except (AttributeError, OSError, ValueError):
        yield
        return
    os.dup2(devnull, 2)
    os.close(devnull)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _write_encoded(f: _ImageFile, r0: int, encoded) -> None:
    """Hand rows made on the device to f's encoder thread: an array (rows,
    W, C) of the file's type, or a list of encode_device.EncodedBlock, each
    written once the device has made it."""
    if isinstance(encoded, np.ndarray):
        f.write_rows(r0, encoded, wait=False)
        return
    for block in encoded:
        f.write_rows(block.r0, block.pixels, wait=False, ready=block.ready,
                     release=block.release)


def write_texture(txn: Transaction, path: str, color: np.ndarray, aovs: dict, params,
                  header: dict) -> list[str]:
    """Stage a whole texture at once (see TextureSink).  color (H, W, 4)
    float32; aovs name -> (H, W) or (H, W, 3) float32."""
    h, w = color.shape[:2]
    sink = TextureSink(txn, path, w, h, params, tuple(aovs), header)
    try:
        sink.write_band(0, color, aovs)
    except BaseException:
        sink.discard()
        raise
    return sink.close()
