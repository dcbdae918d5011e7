"""The band loop: a texture's texel ids, band by band, shaded on the device
(baker/shade.py's Shader), handed to the writer (baker/io/write.py) and
committed with the UV mesh, so a bake's memory is a band's, not the image's."""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

from .encode import BandEncoder, NonFiniteBlock
from .errors import BakeInputError, BakeInternalError
from .io.files import Transaction
from .io.textures import EXR_BLOCK_ROWS, sibling
from .io.usd import GLTF_UNITS, SceneUnits
from .io.write import OutputWriter
from .notes import UnlitCount
from .params import SCALAR_OUTPUTS, BakeParams
from .patterns import is_file_pattern
from .shade import Shader
from .timing import StageClock

# Images are processed in bands of at most this many texels (~60 bytes each
# of working memory).
BAND_TEXELS = 1 << 23
# A band's extra outputs are shaded and written this many rows at a time,
# after its colour (the fill needs the whole band's): their memory is a
# block's, whatever the outputs asked for.  The EXR writer's own blocks, so
# the file gets the rows in the same calls.
AOV_BLOCK_ROWS = EXR_BLOCK_ROWS


def bands(height: int, width: int, band_texels: int, progress=None):
    """(first row, rows) of each band, top to bottom, through `progress` if given."""
    band = max(1, min(height, band_texels // max(width, 1)))
    starts = range(0, height, band)
    if progress:
        starts = progress(starts)
    for r0 in starts:
        yield r0, min(band, height - r0)


class ImageArrays:
    """The whole-image arrays a bake returns (the Python API); bands shade
    straight into their rows.

    color (H, W, 4) float32 display RGB + coverage; ids (H, W) int32 triangle
    id + 1, 0 = empty; aovs name -> (H, W) or (H, W, 3) float32."""

    def __init__(self, width: int, height: int, aov_names: tuple[str, ...]):
        # (aov_names () keeps the colour and ids alone: the CLI's, which reads
        # nothing else, so its memory does not grow with the outputs)
        self.color = np.zeros((height, width, 4), np.float32)
        self.ids = np.zeros((height, width), np.int32)
        self.aovs = {k: np.zeros((height, width) if k in SCALAR_OUTPUTS else (height, width, 3),
                                 np.float32) for k in aov_names}

    @staticmethod
    def result_fields(arrays: ImageArrays | None) -> dict:
        """BakeResult's array fields (None for a streamed bake)."""
        if arrays is None:
            return {"color": None, "mask": None, "aovs": {}, "ids": None}
        return {"color": arrays.color, "mask": arrays.color[..., 3].copy(),
                "aovs": arrays.aovs, "ids": arrays.ids}

    def rows(self, r0: int, rows: int, names: tuple[str, ...]) -> dict:
        """Views of rows r0:r0+rows of the colour and of the named outputs
        this holds (those of `names` in self.aovs)."""
        views = {"color": self.color[r0 : r0 + rows]}
        views.update({k: self.aovs[k][r0 : r0 + rows] for k in names if k in self.aovs})
        return views


class CountedIds:
    """A texel-id source (geometry.py) that counts the covered texels it hands out."""

    def __init__(self, source):
        self.source, self.covered = source, 0
        self.stages = source.stages

    def band(self, r0: int, rows: int) -> tuple[np.ndarray | None, np.ndarray]:
        ids, ext = self.source.band(r0, rows)
        self.covered += int(np.count_nonzero(ext > 0 if ids is None else ids))
        return ids, ext

    def commit(self) -> None:
        self.source.commit()

    def abort(self) -> None:
        self.source.abort()


def shade_and_write(make_shader: Callable[[], Shader], source, out: str | None,
                    mesh_out: str, uvmesh, params: BakeParams, header: dict,
                    arrays: ImageArrays | None, band_iter, clock: StageClock,
                    units: SceneUnits = GLTF_UNITS, outer: Transaction | None = None,
                    siblings=sibling) -> tuple[list[str], UnlitCount]:
    """Shade every band of texel ids from `source`, write it (with `header`:
    version and the output key, the fits' choices included), and commit the
    files together (or remove them all on any failure). Returns the paths
    written and the count of unlit texels; `units`: what a USD mesh declares;
    `outer`, `siblings`: see write.OutputWriter (a UDIM tile's).

    The writer starts first, so the UV mesh's text is formatted on its
    thread while `make_shader` sets up the triangles (seconds each on a
    million faces; NumPy lets the GIL go)."""
    aov_names = tuple(o for o in params.outputs if o != "color")
    unlit = UnlitCount(params, uvmesh.positions)
    with clock("write"):
        writer = OutputWriter(out, mesh_out, uvmesh, params, aov_names, header,
                              keeps_color=arrays is not None, units=units, outer=outer,
                              siblings=siblings)
    try:
        with clock("shade"):
            shader = make_shader()
        # the texture's pixels are encoded on the device when its format allows
        encoding = writer.device_encoding()
        encoder = None
        # a user's pattern file: each band's non-finite texels are counted before the
        # next is shaded, and found (check_pattern_finite) if there are any
        checked = is_file_pattern(params)
        if encoding is not None and not (writer.needs_color or aov_names):
            # nothing but the pixels needed on the host: handed over in blocks
            encoder = BandEncoder(shader.device, encoding, params.width, interruptible=checked)
        recent: dict[int, np.ndarray] = {}  # a pattern file's last bands' ext ids, by row
        try:
            for r0, rows in band_iter:
                ids, ext = source.band(r0, rows)
                if checked and encoder is not None:  # the encoder holds two bands at most
                    recent = {k: v for k, v in recent.items() if k + v.shape[0] >= r0 - rows}
                    recent[r0] = ext
                with clock("shade"):
                    color, aovs, encoded = shade_band(shader, ids, ext, r0, aov_names, arrays,
                                                      encoding, writer.needs_color, unlit,
                                                      encoder)
                if aovs is None:
                    with clock("write"):
                        writer.write_band(r0, color, {}, encoded)
                else:
                    write_blocks(writer, aovs, color, encoded, clock)
                if encoder is not None:
                    with clock("shade"):  # the writer has the band's blocks: wait here
                        shader.finish_band(None if arrays is None
                                           else arrays.color[r0 : r0 + rows])
            source.commit()
            shader.pool.clear()  # the bands' device buffers: a .tx is made after them
            with clock("write"):
                outputs = writer.commit(None if arrays is None else arrays.color)
        except NonFiniteBlock as exc:
            if checked:  # the block's band shaded again, its texel found
                for b0, ext in recent.items():
                    if b0 <= exc.r0 < b0 + ext.shape[0]:
                        again = shader.tile(np.ascontiguousarray(ext), 0, b0, fill=True)
                        check_pattern_finite(params, again["color"], ext, b0)
            raise
        if encoder is not None:
            unlit.add_counts(encoder.covered, encoder.dark)
        return outputs, unlit
    except BaseException:
        writer.abort()
        raise


def check_pattern_finite(params: BakeParams, color: np.ndarray, ext: np.ndarray,
                         r0: int) -> None:
    """A user's pattern file that returned NaN or infinity is the user's
    error, said before anything is written: the first such texel of the
    band (a shaded one before one the fill reached), its colour."""
    bad = ~np.isfinite(color[..., :3]).all(axis=-1)
    if not bad.any():
        return
    first = np.argwhere(bad & (ext != 0))
    y, x = (first if len(first) else np.argwhere(bad))[0]
    rgb = ", ".join(f"{float(c):g}" for c in color[y, x, :3])
    raise BakeInputError(
        f"{os.path.basename(params.pattern)}: the pattern returned a non-finite colour "
        f"({rgb}) at texel ({x}, {r0 + y}) (column, row from the top of the "
        f"{params.width}x{params.height} texture); nothing written")


class AovBlocks:
    """A band's extra outputs, shaded a block of rows at a time once its
    colour is (Shader.aov_block; the mask from the ids), into the whole-image
    arrays' rows when they hold them: a block's memory, not the band's."""

    def __init__(self, shader: Shader, ext: np.ndarray, ids: np.ndarray, r0: int,
                 aov_names: tuple[str, ...], arrays: ImageArrays | None,
                 block_rows: int | None = None):
        self.shader, self.ext, self.ids, self.r0 = shader, ext, ids, r0
        self.aov_names, self.arrays = aov_names, arrays
        self.block_rows = block_rows or AOV_BLOCK_ROWS

    def ranges(self) -> list[tuple[int, int]]:
        """(first, end) rows of each block, relative to the band."""
        rows = self.ext.shape[0]
        return [(a, min(rows, a + self.block_rows)) for a in range(0, rows, self.block_rows)]

    def shade(self, a: int, b: int) -> dict:
        """name -> the outputs of band rows a:b ((b - a, W) or (b - a, W, 3) float32)."""
        r = self.r0 + a
        dest = None if self.arrays is None else self.arrays.rows(r, b - a, self.aov_names)
        out = {}
        if self.shader.outputs:
            out = self.shader.aov_block(self.ext[a:b], r, dest)
        for k in self.aov_names:
            if k == "mask":  # the coverage: ids > 0
                mask = (self.ids[a:b] > 0).astype(np.float32)
                if dest is not None and "mask" in dest:
                    dest["mask"][:] = mask
                    mask = dest["mask"]
                out["mask"] = mask
        return {k: out[k] for k in self.aov_names}


def write_blocks(writer: OutputWriter, blocks: AovBlocks, color: np.ndarray,
                 encoded: np.ndarray | None, clock: StageClock) -> None:
    """Hand a band to the writer a block at a time, each with its extra
    outputs shaded just before (the writer's encoder thread compresses a
    block while the next is shaded)."""
    for a, b in blocks.ranges():
        with clock("shade"):
            aovs = blocks.shade(a, b)
        with clock("write"):
            writer.write_band(blocks.r0 + a, color[a:b], aovs,
                              None if encoded is None else encoded[a:b])


def shade_band(shader: Shader, ids: np.ndarray | None, ext: np.ndarray, r0: int,
               aov_names: tuple[str, ...], arrays: ImageArrays | None, encoding,
               needs_color: bool, unlit: UnlitCount, encoder: BandEncoder | None = None):
    """Shade one band's colour (and fill what lies beyond the gutter, on the
    device), counting its unlit texels into `unlit` (with `encoder`, it
    counts them).

    Returns colour (rows, W, 4) float32 with A = coverage (with ``arrays``,
    its rows), the extra outputs still to shade (an AovBlocks, or None when
    there are none), and the texture file's pixels when `encoding` (a
    textures.DeviceEncoding) has the device make them, else None; the colour
    is then None unless something needs it.  With `encoder` the pixels are
    a list of encode_device.EncodedBlock still being made (see
    Shader.enqueue_band) and the colour is None.  ids: max(ext, 0), or None
    (made here when needed)."""
    rows = ext.shape[0]
    if arrays is not None:  # the ids are max(ext, 0) (geometry.py)
        ids = np.maximum(ext, 0, out=arrays.ids[r0 : r0 + rows])
    elif ids is None and encoder is None:
        ids = np.maximum(ext, 0)
    if encoder is not None:
        return None, None, shader.enqueue_band(ext, r0, encoder)
    dest = None if arrays is None else arrays.rows(r0, rows, ())
    color_back = encoding is None or needs_color or bool(aov_names) or arrays is not None
    ext = np.ascontiguousarray(ext)
    # the extra outputs wait for the colour's fill: shaded by blocks after it
    shaded = shader.tile(ext, 0, r0, out=dest, fill=True, encode=encoding,
                         color_back=color_back, aov_rows=AOV_BLOCK_ROWS)
    # the kernel's coverage (A), ext > 0, is ids > 0: both sources give ids = max(ext, 0)
    color = shaded.get("color")
    if color is not None and is_file_pattern(shader.params):
        check_pattern_finite(shader.params, color, ext, r0)
    aovs = AovBlocks(shader, ext, ids, r0, aov_names, arrays) if aov_names else None
    if "stats" in shaded:
        covered, dark, bad = shaded["stats"]
        if bad and is_file_pattern(shader.params):  # shade the band again to find the texel
            again = shader.tile(ext, 0, r0, fill=True, aov_rows=AOV_BLOCK_ROWS)["color"]
            check_pattern_finite(shader.params, again, ext, r0)
        if bad:
            raise BakeInternalError("refusing to write non-finite values in color")
        unlit.add_counts(covered, dark)
    else:
        unlit.add(ids, color)
    return color, aovs, shaded.get("encoded")
