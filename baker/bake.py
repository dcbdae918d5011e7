"""bake(): load -> unwrap -> raster -> shade -> gutter -> write, with timings."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field

import numpy as np

from .cache import GeometryLookup, open_cache
from .device import get_device
from .encode import BandEncoder
from .errors import BakeInputError, BakeInternalError
from .fill import enqueue_push_pull
from .geometry import CachedIds, RasterizedIds
from .io.files import Transaction
from .io.mesh import MeshData, check_mesh_path, load_mesh, mesh_from_trimesh
from .io.mesh_writers import MeshTexture, check_mesh_out, default_mesh_out, mesh_format
from .io.textures import check_texture_out, ignored_options, sibling
from .io.usd import GLTF_UNITS, SceneUnits, is_usd, stage_units
from .io.write import OutputWriter
from .params import SCALAR_OUTPUTS, BakeParams, default_modelview, make_params
from .pattern_coords import fit_params, fit_report, pattern_transform
from .shade import Shader
from .timing import StageClock
from .unwrap.atlas import UVMesh, choose_uvs
from .unwrap.udim import PATTERN, split_tiles, tile_path, tile_sibling
from .version import __version__

STAGES = ("load", "unwrap", "raster", "shade", "gutter", "write")
# extra outputs the shade kernel computes (the mask is the coverage itself)
SHADED_OUTPUTS = ("light", "position", "normal")
# Images are processed in bands of at most this many texels (~60 bytes each
# of working memory), and only bakes up to KEEP_ARRAYS_TEXELS keep the whole
# image in memory for the Python API by default.
BAND_TEXELS = 1 << 23
KEEP_ARRAYS_TEXELS = 4096 * 4096


@dataclass
class BakeResult:
    """What a bake produced.

    color:  (H, W, 4) float32 display-referred RGB (the book's values), A = coverage
    mask:   (H, W) float32 coverage, 1 = texel centre inside a triangle
    aovs:   name -> (H, W) or (H, W, 3) float32 extra outputs asked for
    ids:    (H, W) int32 triangle id + 1 per texel, 0 = empty (uvmesh.faces order)
    uvmesh: the mesh as baked, with its UVs
    params: the parameters used: the fits (--frame auto, --bricks-across)
            applied, so baking them again gives the same result
    The arrays are None for a streamed bake (keep_arrays=False).
    """

    color: np.ndarray | None
    mask: np.ndarray | None
    aovs: dict
    ids: np.ndarray | None
    uvmesh: UVMesh
    params: BakeParams
    timings: dict = field(default_factory=dict)
    outputs: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    stages: dict = field(default_factory=dict)
    device: str = ""
    build_seconds: float = 0.0
    resolution: tuple = (0, 0)
    cache: dict = field(default_factory=dict)
    # a UDIM bake's tiles: {"tile", "outputs", "covered_texels", "coverage"}
    tiles: list = field(default_factory=list)

    def summary(self) -> dict:
        """JSON-able report (the CLI's --json); a UDIM bake adds ``udim``."""
        w, h = self.resolution
        udim = {"udim": {"tiles": self.tiles}} if self.tiles else {}
        return {**udim,
            "outputs": self.outputs,
            "resolution": [w, h],
            "timings": {k: round(v, 6) for k, v in self.timings.items()},
            "stages": self.stages,
            "kernel_build_seconds": round(self.build_seconds, 6),
            "cache": self.cache,
            "device": self.device,
            "triangles": int(self.uvmesh.faces.shape[0]),
            "uv_source": self.uvmesh.source,
            # pieces, charts, utilization, texel density, seconds charting and
            # packing (docs/unwrap.md); empty for file UVs and cache hits
            "unwrap": self.uvmesh.report,
            "covered_texels": None if self.mask is None else int(self.mask.sum()),
            "warnings": self.warnings,
            "modelview": [float(v) for v in self.params.modelview],
            "pattern_transform": [float(v) for v in pattern_transform(self.params).reshape(-1)],
            "version": __version__,
        }


def bake(mesh, out: str | os.PathLike | None = None, *,
         mesh_out: str | os.PathLike | None = None,
         params: BakeParams | None = None, progress=None, keep_arrays: bool | None = None,
         band_texels: int = BAND_TEXELS, cache: bool | None = None,
         cache_dir: str | os.PathLike | None = None, **kwargs) -> BakeResult:
    """Bake the brick shader into a texture.

    mesh: a path, a trimesh.Trimesh/Scene, or a MeshData.
    out: texture path (.exr .png .tif .tx) or None to only return arrays.
    mesh_out: UV mesh path (.obj or .glb); default ``<out stem>.obj`` when out
    is given; pass "" for none.  Other keywords: BakeParams fields (validated),
    or pass ``params``.
    keep_arrays: return the full-image arrays (default: when W*H <= 4096^2;
    larger bakes stream bands to disk and return none, so memory stays bounded).
    band_texels: texels shaded per band (memory per band ~ 60 bytes a texel).
    progress: optional wrapper for the band iterator (e.g. tqdm); if it has a
    ``stage(name)`` method, it is told each stage as it starts
    (baker/progress.py: StageProgress).
    cache, cache_dir: the geometry cache (baker/cache/).  By default the
    Python API caches only when given a ``cache_dir``; ``cache=True`` uses
    the default folder, ``cache=False`` never caches (the CLI caches by default).
    """
    params = resolve_params(params, kwargs)
    out, mesh_out, notes = check_paths(mesh, out, mesh_out, params)
    device = get_device(params.device)  # fail on a missing OpenCL before the slow stages
    build0 = device.build_seconds
    clock = StageClock(STAGES + ("cache",), on_enter=getattr(progress, "stage", None))
    lookup = GeometryLookup(open_cache(cache, cache_dir), params)
    params, uvmesh, source, stage_notes, stages = prepare_geometry(mesh, params, lookup,
                                                                   device, clock, progress)
    notes += stage_notes
    params, header = fitted_params(params, uvmesh, source)
    fine = too_fine_note(params, uvmesh)
    if fine:
        notes.append(fine)
    if keep_arrays is None:  # (a UDIM bake returns none: one image per tile)
        keep_arrays = params.width * params.height <= KEEP_ARRAYS_TEXELS and not params.udim
    aov_names = tuple(o for o in params.outputs if o != "color")
    arrays = ImageArrays(params.width, params.height, aov_names) if keep_arrays else None
    job = ShadeJob(device, out, mesh_out or "", params, header, clock, progress,
                   band_texels, mesh_units(mesh, mesh_out))
    if params.udim:
        outputs, unlit, tiles = shade_tiles(job, uvmesh)
    else:
        outputs, unlit = shade_one(job, source, uvmesh, arrays)
        tiles = []
    stages.update(RasterizedIds.stages if source is None else source.stages, shade="ran",
                  write="ran" if out is not None else "skipped (no output path)",
                  cache=lookup.status)
    if lookup.error:
        notes.append(lookup.error)
    if unlit.note():
        notes.append(unlit.note())
    return BakeResult(
        **ImageArrays.result_fields(arrays), uvmesh=uvmesh, params=params,
        timings={**clock.seconds, "total": clock.total()},
        warnings=notes, stages=stages, device=device.name, outputs=outputs,
        resolution=(params.width, params.height),
        build_seconds=device.build_seconds - build0, cache=lookup.report(), tiles=tiles,
    )


# A brick row (BrickSize.y, the pattern's smallest period) spanning fewer
# texels than this cannot be seen in the texture: --aa none aliases it into
# noise, --aa analytic averages it into one colour.  nefertiti-lowres.obj
# (500 units tall) at 1024^2: 1.19 texels per unit, a row 0.18 texels.
MIN_ROW_TEXELS = 2.0


def too_fine_note(params: BakeParams, uvmesh) -> str | None:
    """The note for bricks too small for the texture to show, with the
    fixes, or None.  params: fitted (--bricks-across folded into the
    pattern scale); uvmesh: as baked (UDIM UVs in tile units)."""
    from .pattern_coords import pattern_transform
    from .unwrap.quality import texel_density

    # the unwrap's own figure, else (file UVs, a cache hit) an estimate from
    # at most ~65k faces: the full sum costs ~1.5 s on 1M faces, and only
    # which side of MIN_ROW_TEXELS it falls matters
    density = uvmesh.report.get("texel_density")
    if density is None:
        faces = uvmesh.faces[::max(1, len(uvmesh.faces) >> 16)]
        density = texel_density(uvmesh.uvs, faces, uvmesh.positions, params.width,
                                params.height)
    # pattern units per modeling unit: the pattern transform's mean scale
    scale = abs(float(np.linalg.det(pattern_transform(params)[:3, :3]))) ** (1.0 / 3.0)
    if not (density > 0 and scale > 0):
        return None
    row = float(min(params.brick_size)) / scale  # modeling units
    texels = density * row
    if texels >= MIN_ROW_TEXELS:
        return None
    return (f"a brick row spans {texels:.2g} texels ({row:.3g} units at {density:.3g} texels "
            "per unit): too fine for the texture to show; --bricks-across N sizes the bricks "
            "to the object (or --pattern-scale, --brick-size), or raise --resolution")


def fitted_params(requested: BakeParams, uvmesh, source) -> tuple[BakeParams, dict]:
    """The fits that need the mesh (--frame auto, --bricks-across) applied,
    and the output files' header: the requested output key with what the
    fits chose (the modelview used, the pattern transform used).  On a bad
    fit the texel-id source is aborted (nothing half-cached)."""
    try:
        params = fit_params(requested, uvmesh.positions)
    except BaseException:
        source.abort()
        raise
    header = {**requested.output_key(), **fit_report(requested, params)}
    if requested.texel_density is not None:
        # the side it led to and the density the pack reached (>= the request)
        header.update(resolution=[params.width, params.height],
                      texel_density_reached=uvmesh.report.get("texel_density"))
    return params, {"version": __version__, "params": header}


@dataclass
class ShadeJob:
    """What shading every texture of a bake needs besides its geometry:
    mesh_out "" for no UV mesh; units what a USD mesh declares."""

    device: object
    out: str | None
    mesh_out: str
    params: BakeParams
    header: dict
    clock: StageClock
    progress: object
    band_texels: int
    units: SceneUnits


def shade_one(job: ShadeJob, source, uvmesh, arrays: ImageArrays | None,
              out: str | None = None, mesh_out: str | None = None,
              outer: Transaction | None = None) -> tuple[list[str], UnlitCount]:
    """One texture of `uvmesh` (UVs in [0, 1]) from the texel ids of
    `source`: shaded, written (to `out`, default the job's; with `outer`,
    staged there to commit with other tiles).  `source` is aborted on failure."""
    p = job.params
    aov_names = tuple(o for o in p.outputs if o != "color")
    try:
        with job.clock("shade"):
            shader = Shader(job.device, uvmesh, p.width, p.height, p,
                            tuple(o for o in aov_names if o in SHADED_OUTPUTS))
        return shade_and_write(
            shader, source, job.out if out is None else out,
            job.mesh_out if mesh_out is None else mesh_out, uvmesh, p, job.header, arrays,
            bands(p.height, p.width, job.band_texels, job.progress), job.clock,
            units=job.units, outer=outer, siblings=sibling if outer is None else tile_sibling)
    except BaseException:
        source.abort()
        raise


def shade_tiles(job: ShadeJob, uvmesh) -> tuple[list[str], UnlitCount, list[dict]]:
    """A UDIM bake (baker/unwrap/udim.py): each tile's faces rasterized, given
    their gutter, shaded and written as ``<stem>.<tile>.<ext>`` by the
    single-texture pipeline, the UV mesh naming ``<stem>.<UDIM>.<ext>``;
    every file is committed together, or none.  Returns the paths, the
    unlit count over all tiles and per tile {"tile", "outputs",
    "covered_texels", "coverage"} (covered fraction of the tile)."""
    p, outer = job.params, Transaction()
    unlit, outputs, tiles = UnlitCount(p, uvmesh.positions), [], []
    try:
        for t in split_tiles(uvmesh):
            source = CountedIds(RasterizedIds(job.device, t.uvmesh, p.width, p.height,
                                              p.margin, None, job.clock))
            out = None if job.out is None else tile_path(job.out, t.number)
            files, part = shade_one(job, source, t.uvmesh, None, out, "", outer)
            unlit.add_counts(part.covered, part.dark)
            outputs += files
            tiles.append({"tile": t.number, "outputs": files, "covered_texels": source.covered,
                          "coverage": source.covered / (p.width * p.height)})
        if job.out is not None and job.mesh_out:
            texture = MeshTexture(tile_path(job.out, PATTERN), raw=bool(p.raw), units=job.units)
            outputs += mesh_format(job.mesh_out).write(outer, job.mesh_out, uvmesh, texture)
        outer.commit()
    except BaseException:
        outer.abort()
        raise
    return outputs, unlit, tiles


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


def shade_and_write(shader: Shader, source, out: str | None, mesh_out: str, uvmesh,
                    params: BakeParams, header: dict, arrays: ImageArrays | None, band_iter,
                    clock: StageClock, units: SceneUnits = GLTF_UNITS,
                    outer: Transaction | None = None, siblings=sibling,
                    ) -> tuple[list[str], UnlitCount]:
    """Shade every band of texel ids from `source`, write it (with `header`:
    version and the output key, the fits' choices included), and commit the
    files together (or remove them all on any failure). Returns the paths
    written and the count of unlit texels; `units`: what a USD mesh declares;
    `outer`, `siblings`: see write.OutputWriter (a UDIM tile's)."""
    aov_names = tuple(o for o in params.outputs if o != "color")
    unlit = UnlitCount(params, uvmesh.positions)
    with clock("write"):
        writer = OutputWriter(out, mesh_out, uvmesh, params, aov_names, header,
                              keeps_color=arrays is not None, units=units, outer=outer,
                              siblings=siblings)
    try:
        # the texture's pixels are encoded on the device when its format allows
        encoding = writer.device_encoding()
        encoder = None
        if encoding is not None and not (writer.needs_color or aov_names):
            # nothing but the pixels needed on the host: handed over in blocks
            encoder = BandEncoder(shader.device, encoding, params.width)
        for r0, rows in band_iter:
            ids, ext = source.band(r0, rows)
            with clock("shade"):
                color, aovs, encoded = shade_band(shader, ids, ext, r0, aov_names, arrays,
                                                  encoding, writer.needs_color, unlit, encoder)
            with clock("write"):
                writer.write_band(r0, color, aovs, encoded)
            if encoder is not None:
                with clock("shade"):  # the writer has the band's blocks: wait here
                    finish_band(shader, None if arrays is None else arrays.color[r0 : r0 + rows])
        source.commit()
        with clock("write"):
            outputs = writer.commit(None if arrays is None else arrays.color)
        if encoder is not None:
            unlit.add_counts(encoder.covered, encoder.dark)
        return outputs, unlit
    except BaseException:
        writer.abort()
        raise


def mesh_units(mesh, mesh_out: str | None) -> SceneUnits:
    """The upAxis and metersPerUnit a USD UV mesh declares: the input stage's
    when the mesh is a USD file (its coordinates are kept), else glTF's."""
    if mesh_out and is_usd(mesh_out) and isinstance(mesh, str | os.PathLike):
        return stage_units(os.fspath(mesh))
    return GLTF_UNITS


def resolve_params(params: BakeParams | None, kwargs: dict) -> BakeParams:
    if params is None:
        return make_params(**kwargs)
    if kwargs:
        raise BakeInputError("pass either params= or keyword parameters, not both")
    return params


def check_paths(mesh, out: str | os.PathLike | None, mesh_out: str | os.PathLike | None,
                params: BakeParams) -> tuple[str | None, str | None, list[str]]:
    """The mesh first, then the outputs, before any work (and alike with a
    warm cache or without). Returns the texture and UV mesh paths as str and
    notes on options the texture ignores."""
    out = None if out is None else os.fspath(out)  # reports and writers hold str paths
    mesh_out = None if mesh_out is None else os.fspath(mesh_out)
    if isinstance(mesh, str | os.PathLike):
        check_mesh_path(mesh)
    mesh_out, notes = check_outputs(mesh, out, mesh_out, params)
    return out, mesh_out, notes


def check_outputs(mesh, out: str | None, mesh_out: str | None,
                  params: BakeParams) -> tuple[str | None, list[str]]:
    """Refuse unwritable outputs before any work. Returns the UV mesh path to
    write ("" or None for none) and notes on options the texture ignores."""
    if out is None:
        return mesh_out, []
    fmt = check_texture_out(out, params.width, params.height)
    if mesh_out is None:
        mesh_out = default_mesh_out(out)
    if mesh_out:
        fmt_out = check_mesh_out(mesh_out, mesh)
        if params.udim and fmt_out.embeds_texture:
            raise BakeInputError(
                f"--udim writes one texture per tile, which {os.path.basename(mesh_out)} "
                f"cannot hold ({fmt_out.ext}: no UDIM tiles in glTF or a .usdz here): "
                "write the UV mesh as .obj, .usda or .usdc")
    return mesh_out, ignored_options(fmt, params)


def prepare_geometry(mesh, params: BakeParams, lookup: GeometryLookup, device,
                     clock: StageClock, progress=None):
    """Load and unwrap the mesh, or take both from the cache.

    Returns (params, with the resolution --texel-density chose; uvmesh;
    source of the per-band texel ids; warnings; stages)."""
    with clock("cache"):
        cached = lookup.lookup(mesh)  # None: a miss, or no cache
    if cached is not None:
        stages = {"load": "cached", "unwrap": "cached"}
        return (params, cached.uvmesh, CachedIds(cached.ext, clock), list(cached.notes),
                stages)
    notes: list[str] = []
    with clock("load"):
        md = load_input(mesh)
    notes += md.warnings
    with clock("unwrap"):
        uvmesh = choose_uvs(md, params.uv, params.width, params.height, params.margin,
                            params.unwrap_timeout, notes, method=params.unwrap_method,
                            jobs=params.unwrap_jobs, progress=piece_progress(progress),
                            charts_cache=lookup.charts_cache(),
                            texel_density=params.texel_density, udim=params.udim)
    params = density_resolution(params, uvmesh)
    stages = {"load": "ran",
              "unwrap": "ran" if uvmesh.source == "xatlas" else "kept file UVs"}
    if params.udim:  # rasterized tile by tile (shade_tiles)
        return params, uvmesh, None, notes, stages
    store = lookup.writer(uvmesh, list(notes))
    try:
        source = RasterizedIds(device, uvmesh, params.width, params.height, params.margin,
                               store, clock)
    except BaseException:
        if store is not None:
            store.abort()
        raise
    return params, uvmesh, source, notes, stages


def density_resolution(params: BakeParams, uvmesh: UVMesh) -> BakeParams:
    """params with the side --texel-density led to (the unwrap's report);
    params as given without one."""
    if params.texel_density is None:
        return params
    side = int(uvmesh.report["resolution"][0])
    return dataclasses.replace(params, width=side, height=side)


def piece_progress(progress):
    """The unwrap's progress(pieces done, pieces) for a progress line with a
    ``stage`` method, else None."""
    stage = getattr(progress, "stage", None)
    if stage is None:
        return None
    return lambda done, total: stage("unwrap", done, total, "pieces")


def load_input(mesh) -> MeshData:
    """A path, a trimesh object or a MeshData -> MeshData."""
    if isinstance(mesh, MeshData):
        return mesh
    if isinstance(mesh, str | os.PathLike):
        return load_mesh(mesh)
    return mesh_from_trimesh(mesh)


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
        """Views of rows r0:r0+rows of the colour and of the named outputs."""
        views = {"color": self.color[r0 : r0 + rows]}
        views.update({k: self.aovs[k][r0 : r0 + rows] for k in names})
        return views


def shade_band(shader: Shader, ids: np.ndarray | None, ext: np.ndarray, r0: int,
               aov_names: tuple[str, ...], arrays: ImageArrays | None, encoding,
               needs_color: bool, unlit: UnlitCount, encoder: BandEncoder | None = None):
    """Shade one band (and fill what lies beyond the gutter, on the device),
    counting its unlit texels into `unlit` (with `encoder`, it counts them).

    Returns colour (rows, W, 4) float32 with A = coverage, the extra outputs
    by name (with ``arrays``, views of its rows), and the texture file's
    pixels when `encoding` (a textures.DeviceEncoding) has the device make
    them, else None; the colour is then None unless something needs it.
    With `encoder` the pixels are a list of encode_device.EncodedBlock
    still being made (see shade_encoded) and the colour is None.  ids:
    max(ext, 0), or None (made here when needed)."""
    rows = ext.shape[0]
    if arrays is not None:  # the ids are max(ext, 0) (geometry.py)
        ids = np.maximum(ext, 0, out=arrays.ids[r0 : r0 + rows])
    elif ids is None and encoder is None:
        ids = np.maximum(ext, 0)
    if encoder is not None:
        return None, {}, shade_encoded(shader, ext, r0, encoder)
    dest = None if arrays is None else arrays.rows(r0, rows, shader.outputs)
    color_back = encoding is None or needs_color or bool(aov_names) or arrays is not None
    shaded = shader.tile(np.ascontiguousarray(ext), 0, r0, out=dest, fill=True,
                         encode=encoding, color_back=color_back)
    # the kernel's coverage (A), ext > 0, is ids > 0: both sources give ids = max(ext, 0)
    color = shaded.get("color")
    aovs = {k: (ids > 0).astype(np.float32) if k == "mask" else shaded[k] for k in aov_names}
    if arrays is not None:
        if "mask" in aovs:
            arrays.aovs["mask"][r0 : r0 + rows] = aovs["mask"]
    if "stats" in shaded:
        covered, dark, bad = shaded["stats"]
        if bad:
            raise BakeInternalError("refusing to write non-finite values in color")
        unlit.add_counts(covered, dark)
    else:
        unlit.add(ids, color)
    return color, aovs, shaded.get("encoded")


def shade_encoded(shader: Shader, ext: np.ndarray, r0: int, encoder: BandEncoder) -> list:
    """Enqueue a band's shading, fill and encode, waiting for none of it:
    the same kernels, buffers and order as Shader.tile(fill=True,
    encode=...), so the same pixels.  ext (rows, W) int32 ext ids (kept
    alive by the queue until copied); the filled colour stays on the device
    (finish_band)."""
    device = shader.device
    cl, q = device.cl, device.queue
    rows, w = ext.shape
    ext = np.ascontiguousarray(ext, np.int32)
    id_buf = shader.pool.get("ext", ext.nbytes)
    cl.enqueue_copy(q, id_buf, ext, is_blocking=False)
    color_buf = shader.pool.get("color", rows * w * 16)
    shader.launch(id_buf, 0, r0, w, rows, {"color": color_buf})
    enqueue_push_pull(device, color_buf, id_buf, rows, w, shader.pool)
    return encoder.enqueue(color_buf, id_buf, r0, rows, shader.pool)


def finish_band(shader: Shader, dest: np.ndarray | None) -> None:
    """Wait for the band shade_encoded enqueued, once its blocks are the
    writer's: the next band's raster (a cold bake) would wait for it anyway
    in the in-order queue, and the stage clocks then say which stage the
    device's time was.  dest: rows (rows, W, 4) float32 of ImageArrays.color
    to copy the band's filled colour into (PoCL makes even a non-blocking
    read of it wait), or None."""
    q = shader.device.queue
    if dest is None:
        q.finish()
    else:
        shader.device.cl.enqueue_copy(q, dest, shader.pool.get("color", dest.nbytes))


# A closed object lit by the book's point light always has about half its
# surface facing away (the bundled torus 52 % of its covered texels, the
# sphere and CesiumMilkTruck.glb 55 %): the unlit note is for more than this.
UNLIT_SHARE = 0.6


class UnlitCount:
    """Counts covered texels that get no light at all, for one note when they
    are most of the texture (over UNLIT_SHARE): the book's light sits at eye
    (0, 0, 4), and on many real meshes most surfaces face away from it and
    come out black (nefertiti-lowres.obj 89 %, wallhole.obj 78 %)."""

    def __init__(self, params: BakeParams, positions: np.ndarray | None = None):
        """positions: (V, 3) float64 of the baked mesh, or None."""
        # black means "no light" only when neither colour is black itself
        self.active = params.lighting != "none" and min(
            max(params.brick_color), max(params.mortar_color)) > 0
        self.covered = self.dark = 0
        self.light = tuple(params.light_position)
        # at the book's modelview an object unlike the book's (about unit
        # size, at the origin) is lit from wherever that puts the light:
        # --frame auto frames and lights it as the book does its objects
        self.reframe = (positions is not None and len(positions) > 0
                        and tuple(params.modelview) == default_modelview()
                        and not book_sized(positions))

    def add(self, ids: np.ndarray, color: np.ndarray) -> None:
        """ids (rows, W) int32 triangle id + 1; color (rows, W, 4) float32."""
        if self.active:
            covered = ids > 0
            self.covered += int(covered.sum())
            self.dark += int((covered & (color[..., :3].max(axis=-1) <= 0)).sum())

    def add_counts(self, covered: int, dark: int) -> None:
        """The counts of a band, made on the device (kernels/encode.cl)."""
        if self.active:
            self.covered += covered
            self.dark += dark

    def note(self) -> str | None:
        if not self.covered or self.dark <= UNLIT_SHARE * self.covered:
            return None
        frame = ", --frame auto to light it as the book lights its objects" if self.reframe else ""
        return (f"{100 * self.dark / self.covered:.0f} % of the covered texels get no light "
                f"(they face away from the light at eye {self.light}): use --lighting none "
                f"for albedo{frame}, or move the light with --light-position")


def book_sized(positions: np.ndarray) -> bool:
    """Whether (V, 3) positions are roughly one of the book's objects at its
    modelview: a bounding box of half-diagonal r in [0.25, 4] whose centre
    lies within r of the origin."""
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    r = 0.5 * float(np.linalg.norm(hi - lo))
    return 0.25 <= r <= 4.0 and float(np.linalg.norm(0.5 * (lo + hi))) <= r
