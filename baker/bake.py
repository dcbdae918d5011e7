"""bake(): load -> unwrap -> raster -> shade -> gutter -> write, with timings.

The stages in order: the geometry (loaded and unwrapped, or from the cache),
the fits that need the mesh, then one texture (or a UDIM tile's each) shaded
band by band (baker/bands.py), and the notes (baker/notes.py)."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field

import numpy as np

from .bands import BAND_TEXELS, CountedIds, ImageArrays, bands, shade_and_write
from .cache import GeometryLookup, open_cache
from .device import build_log, get_device
from .errors import BakeInputError
from .geometry import CachedIds, RasterizedIds
from .io.files import Transaction, as_write_error
from .io.frames import coordinates_report
from .io.mesh import MeshData, check_mesh_path, load_mesh, mesh_from_trimesh
from .io.mesh_writers import MeshTexture, check_mesh_out, default_mesh_out, mesh_format
from .io.textures import HALF_MAX, check_texture_out, ignored_options, sibling, texture_format
from .io.usd import GLTF_UNITS, MeshScene, SceneUnits, is_usd, stage_units
from .notes import UnlitCount, too_coarse_note, too_fine_note
from .params import BakeParams, api_error, make_params
from .pattern_coords import fit_params, fit_report, pattern_transform
from .patterns import is_file_pattern, pattern_of
from .shade import Shader
from .timing import StageClock
from .unwrap.atlas import UVMesh, choose_uvs
from .unwrap.udim import PATTERN, split_tiles, tile_path, tile_sibling
from .version import __version__

STAGES = ("load", "unwrap", "raster", "shade", "gutter", "write")
# extra outputs the shade kernel computes (the mask is the coverage itself)
SHADED_OUTPUTS = ("light", "position", "normal")
# Only bakes up to KEEP_ARRAYS_TEXELS keep the whole image in memory for the
# Python API by default (larger ones stream bands: baker/bands.py).
KEEP_ARRAYS_TEXELS = 4096 * 4096


@dataclass
class BakeResult:
    """What a bake produced.

    color:  (H, W, 4) float32 display-referred RGB (the book's values), A = coverage
    mask:   (H, W) float32 coverage, 1 = texel centre inside a triangle
    aovs:   name -> (H, W) or (H, W, 3) float32 extra outputs asked for
            ({} with keep_outputs=False: they are in the files alone)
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
    build_log: list = field(default_factory=list)  # the compiler's output per build
    resolution: tuple = (0, 0)
    cache: dict = field(default_factory=dict)
    # a UDIM bake's tiles: {"tile", "outputs", "covered_texels", "coverage"}
    tiles: list = field(default_factory=list)
    # what the UV mesh's coordinates mean, when there is something to say
    # (bake.mesh_coordinates): its frame, "converted_from", "offset", "kept"
    mesh_coordinates: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-able report (the CLI's --json); a UDIM bake adds ``udim``, a UV
        mesh from a USD stage or far from the origin ``mesh_coordinates``."""
        w, h = self.resolution
        extra = {"udim": {"tiles": self.tiles}} if self.tiles else {}
        if self.mesh_coordinates:
            extra["mesh_coordinates"] = self.mesh_coordinates
        return {**extra,
            "outputs": self.outputs,
            "resolution": [w, h],
            "timings": {k: round(v, 6) for k, v in self.timings.items()},
            "stages": self.stages,
            "kernel_build_seconds": round(self.build_seconds, 6),
            "build_log": self.build_log,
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
         keep_outputs: bool = True, band_texels: int = BAND_TEXELS, cache: bool | None = None,
         cache_dir: str | os.PathLike | None = None, cache_max: str | int | None = None,
         **kwargs) -> BakeResult:
    """Bake the brick shader into a texture.

    mesh: a path, a trimesh.Trimesh/Scene, or a MeshData.
    out: texture path (.exr .png .tif .tx) or None to only return arrays.
    mesh_out: UV mesh path (.obj or .glb); default ``<out stem>.obj`` when out
    is given; pass "" for none.  Other keywords: BakeParams fields (validated),
    or pass ``params``.
    keep_arrays: return the full-image arrays (default: when W*H <= 4096^2;
    larger bakes stream bands to disk and return none, so memory stays bounded).
    keep_outputs: with the arrays, keep the extra outputs' too (``aovs``);
    False keeps the colour, mask and ids alone, so memory does not grow with
    the outputs asked for (the CLI's: its preview and report read no more).
    band_texels: texels shaded per band (memory per band ~ 60 bytes a texel).
    progress: optional wrapper for the band iterator (e.g. tqdm); if it has a
    ``stage(name)`` method, it is told each stage as it starts
    (baker/progress.py: StageProgress).
    cache, cache_dir: the geometry cache (baker/cache/).  By default the
    Python API caches only when given a ``cache_dir``; ``cache=True`` uses
    the default folder, ``cache=False`` never caches (the CLI caches by default).
    cache_max: the cache folder's size cap, least recently used entries
    evicted beyond it ("2G", bytes, "unlimited"; default $BAKER_CACHE_MAX,
    else 2 GiB: baker/cache/size.py).
    """
    try:
        return _bake(mesh, out, mesh_out, params, progress, (keep_arrays, keep_outputs),
                     band_texels, (cache, cache_dir, cache_max), kwargs)
    except BakeInputError as exc:  # in the caller's words: keywords, or the CLI's flags
        error = api_error(exc)
        if error is exc:
            raise
        raise error from None


def _bake(mesh, out, mesh_out, params, progress, keeping, band_texels, caching,
          kwargs) -> BakeResult:
    keep_arrays, keep_outputs = keeping
    params = resolve_params(params, kwargs)
    out, mesh_out, notes = check_paths(mesh, out, mesh_out, params)
    device = get_device(params.device)  # fail on a missing OpenCL before the slow stages
    if is_file_pattern(params):  # a user's pattern file that does not compile: before anything
        from .shade import shade_defines

        device.program("shade.cl", shade_defines(params, tuple(
            o for o in params.outputs if o in SHADED_OUTPUTS)))
    build0, log0 = device.build_seconds, len(build_log())
    clock = StageClock(STAGES + ("cache",), on_enter=getattr(progress, "stage", None))
    lookup = GeometryLookup(open_cache(*caching), params)
    params, uvmesh, source, stage_notes, stages, loaded = prepare_geometry(
        mesh, params, lookup, device, clock, progress, out, mesh_out)
    notes += stage_notes
    if out is not None and keeps_scene(mesh, mesh_out, params):
        attach_scene(uvmesh, loaded if loaded is not None else load_input(mesh), notes)
    params, header = fitted_params(params, uvmesh, source)
    if (is_file_pattern(params) and params.aa == "adaptive"
            and "may_cross" not in pattern_of(params).has):
        notes.append(f"--aa adaptive:{params.aa_samples} samples every texel, as ssaa:"
                     f"{params.aa_samples}: {os.path.basename(params.pattern)} does not say where "
                     "its edges can be (no pattern_may_cross; docs/patterns.md)")
    for note in (too_fine_note(params, uvmesh), too_coarse_note(params, uvmesh.positions)):
        if note:
            notes.append(note)
    if keep_arrays is None:  # (a UDIM bake returns none: one image per tile)
        keep_arrays = params.width * params.height <= KEEP_ARRAYS_TEXELS and not params.udim
    aov_names = tuple(o for o in params.outputs if o != "color")
    arrays = (ImageArrays(params.width, params.height, aov_names if keep_outputs else ())
              if keep_arrays else None)
    units = mesh_units(mesh, mesh_out)
    coordinates = mesh_coordinates(mesh, mesh_out if out is not None else None, units, uvmesh,
                                   notes)
    job = ShadeJob(device, out, mesh_out or "", params, header, clock, progress,
                   band_texels, units)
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
        build_seconds=device.build_seconds - build0, build_log=build_log(log0),
        cache=lookup.report(), tiles=tiles, mesh_coordinates=coordinates,
    )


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


def check_half_range(out: str | None, params: BakeParams, positions: np.ndarray) -> None:
    """Refuse, before shading, a `position` output that a half-float texture
    (EXR without --float) cannot hold: the mesh's vertices reach beyond half
    float's 65504 (the write would refuse it after the whole bake).  Values
    within a few texels of the limit are still checked as they are written
    (the gutter extends the triangles' planes a little)."""
    if out is None or "position" not in params.outputs or not params.half:
        return
    fmt = texture_format(out)
    if not fmt.layered or fmt.mipmapped:  # a float sibling EXR, a float .tx
        return
    reach = float(np.max(np.abs(positions))) if len(positions) else 0.0
    if reach > HALF_MAX:
        raise BakeInputError(
            f"the position output would exceed half float's range ({HALF_MAX:g}) in {out}: "
            f"the mesh reaches {reach:.6g} from the origin; bake with --float for 32-bit "
            "channels")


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
        def make_shader() -> Shader:
            return Shader(job.device, uvmesh, p.width, p.height, p,
                          tuple(o for o in aov_names if o in SHADED_OUTPUTS))

        return shade_and_write(
            make_shader, source, job.out if out is None else out,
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
            try:
                outputs += mesh_format(job.mesh_out).write(outer, job.mesh_out, uvmesh, texture)
            except OSError as exc:
                refused = as_write_error(exc, job.mesh_out, outer.staged_path(job.mesh_out))
                if refused is None:
                    raise
                raise refused from None
        outer.commit()
    except BaseException:
        outer.abort()
        raise
    return outputs, unlit, tiles


def mesh_units(mesh, mesh_out: str | None) -> SceneUnits:
    """The frame of the baked coordinates: the input stage's upAxis and
    metersPerUnit when the mesh is a USD file, else glTF's.  A USD UV mesh
    declares them, a GLB is converted from them, an OBJ keeps them."""
    if mesh_out and isinstance(mesh, str | os.PathLike) and is_usd(os.fspath(mesh)):
        return stage_units(os.fspath(mesh))
    return GLTF_UNITS


def mesh_coordinates(mesh, mesh_out: str | None, units: SceneUnits, uvmesh,
                     notes: list[str]) -> dict:
    """For --json, what the UV mesh's coordinates mean (frames.coordinates_report)
    when there is something to say: a USD stage's frame (kept, or converted
    for glTF) or an offset far from the origin; {} otherwise.  An OBJ that
    keeps a stage's frame adds a warning to `notes`."""
    if not mesh_out:
        return {}
    from_usd = isinstance(mesh, str | os.PathLike) and is_usd(os.fspath(mesh))
    scene = uvmesh.scene
    if scene is not None:  # the offsets are per object (their own spaces)
        report, warning = coordinates_report(mesh_out, units, uvmesh.positions[:0])
        report.pop("offset", None)
        meshes = [n.path for n in scene.objects() if n.part is not None]
        report.update(layout="scene", objects=meshes)
    else:
        report, warning = coordinates_report(mesh_out, units, uvmesh.positions)
        if from_usd:
            report["layout"] = "flat"
    if warning:
        notes.append(warning)
    return report if from_usd or "offset" in report else {}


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
    notes = ignored_options(fmt, params)
    if mesh_out and params.udim and fmt_out.ext == ".obj":
        notes.append(udim_obj_note(mesh_out))
    return mesh_out, notes


def udim_obj_note(mesh_out: str) -> str:
    """What a UDIM bake's OBJ means in Blender: its OBJ importer does not
    read <UDIM> in map_Kd (it loads an empty image), a USD layer opens with
    every tile."""
    stem = os.path.splitext(mesh_out)[0]
    return (f"{os.path.basename(mesh_out)}'s MTL names the tiles as <UDIM> in map_Kd, which "
            "Blender's OBJ importer does not read (it shows no texture): "
            f"--mesh-out {stem}.usda opens in Blender with every tile")


def prepare_geometry(mesh, params: BakeParams, lookup: GeometryLookup, device,
                     clock: StageClock, progress=None, out: str | None = None,
                     mesh_out: str | None = None):
    """Load and unwrap the mesh, or take both from the cache; a texture `out`
    that cannot hold the mesh's positions is refused once they are known.
    mesh_out: the UV mesh to be written (its program is built beside the
    load too), or None.

    Returns (params, with the resolution --texel-density chose; uvmesh;
    source of the per-band texel ids; warnings; stages; the MeshData loaded,
    None on a cache hit)."""
    with clock("cache"):
        cached = lookup.lookup(mesh)  # None: a miss, or no cache
    if cached is not None:
        check_half_range(out, params, cached.uvmesh.positions)
        stages = {"load": "cached", "unwrap": "cached"}
        return (params, cached.uvmesh, CachedIds(cached.ext, clock), list(cached.notes),
                stages, None)
    notes: list[str] = []
    # a miss: the load and unwrap take a while, and the kernels the bake will
    # need build meanwhile (in the order they are needed after the unwrap)
    prebuild = device.prebuild(layout_programs(device, params) + cold_programs(params)
                               + mesh_programs(device, mesh, out, mesh_out))
    try:
        with clock("load"):
            md = load_input(mesh)
        check_half_range(out, params, md.positions)
        notes += md.warnings
        with clock("unwrap"):
            uvmesh = choose_uvs(md, params.uv, params.width, params.height, params.margin,
                                params.unwrap_timeout, notes, method=params.unwrap_method,
                                jobs=params.unwrap_jobs, progress=piece_progress(progress),
                                charts_cache=lookup.charts_cache(),
                                texel_density=params.texel_density, udim=params.udim)
    except BaseException as exc:
        # a bad mesh is reported at once, and the caller's report must not land
        # in a build's stderr spool (Ctrl-C does not wait for the build)
        prebuild.cancel(wait=not isinstance(exc, KeyboardInterrupt))
        raise
    params = density_resolution(params, uvmesh)
    stages = {"load": "ran",
              "unwrap": "ran" if uvmesh.source == "xatlas" else "kept file UVs"}
    if params.udim:  # rasterized tile by tile (shade_tiles)
        return params, uvmesh, None, notes, stages, md
    store = lookup.writer(uvmesh, list(notes))
    try:
        source = RasterizedIds(device, uvmesh, params.width, params.height, params.margin,
                               store, clock)
    except BaseException:
        if store is not None:
            store.abort()
        raise
    return params, uvmesh, source, notes, stages, md


def keeps_scene(mesh, mesh_out: str | None, params: BakeParams) -> bool:
    """Whether the UV mesh is written object by object: a USD input's
    (its scene kept) unless --flatten."""
    return (bool(mesh_out) and not params.flatten and isinstance(mesh, str | os.PathLike)
            and is_usd(os.fspath(mesh)))


def attach_scene(uvmesh: UVMesh, md: MeshData, notes: list[str]) -> None:
    """Give `uvmesh` its source scene (usd.MeshScene) from the MeshData it
    was made from (the same load: uvmesh.vmapping indexes its vertices), so
    the writers keep each source mesh as its own object."""
    if md.vertex_parts is None or not md.scene:
        return
    face_part = md.vertex_parts[uvmesh.vmapping[uvmesh.faces[:, 0]]]
    uvmesh.scene = MeshScene(md.scene, md.default_prim, face_part)
    split = uvmesh.scene.instances()
    if split:
        notes.append(f"{split} instanced meshes are written as meshes of their own: each "
                     "has its own part of the atlas (the bricks lie in world space)")


def layout_programs(device, params: BakeParams) -> list[tuple[str, dict | None]]:
    """The skyline layout's program when the unwrap may lay out charts on
    `device` (a CPU device: baker/unwrap/skyline.py), first of the
    prebuild's, so it is built while the mesh loads; else none."""
    from .unwrap.skyline import runs_on

    return [("skyline.cl", None)] if params.uv != "keep" and runs_on(device) else []


def cold_programs(params: BakeParams) -> list[tuple[str, dict | None]]:
    """The programs a bake that rasterizes builds, as (file, defines): the
    shade kernel's variant, the raster, the gutter ids and the fill."""
    from .shade import aov_defines, shade_defines

    shaded = tuple(o for o in params.outputs if o in SHADED_OUTPUTS)
    programs = [("raster.cl", None), ("shade.cl", shade_defines(params, shaded)),
                ("gutter.cl", None), ("fill.cl", None)]
    if shaded:  # the extra outputs' own variant, shaded after the fill (bands.py)
        programs.append(("shade.cl", aov_defines(params, shaded)))
    return programs


def mesh_programs(device, mesh, out: str | None,
                  mesh_out: str | None) -> list[tuple[str, None]]:
    """The OBJ lines' program (baker/io/obj_lines.py) when the bake writes an
    OBJ of a mesh big enough for its lines to be made on `device` (a file of
    LIKELY_ROWS_BYTES or more, before it is read); else none, so a small
    bake's builds (the encode's, after these) never wait behind it."""
    from .io.obj_lines import DEVICE_ROWS, LIKELY_ROWS_BYTES, PROGRAM, text_device

    if out is None or not (mesh_out or "").lower().endswith(".obj") or text_device() is not device:
        return []
    if isinstance(mesh, str | os.PathLike):
        try:
            big = os.path.getsize(mesh) >= LIKELY_ROWS_BYTES
        except OSError:
            big = False
    else:  # a MeshData or a trimesh object
        rows = getattr(mesh, "positions", getattr(mesh, "vertices", None))
        big = rows is not None and len(rows) >= DEVICE_ROWS
    return [(PROGRAM, None)] if big else []


def density_resolution(params: BakeParams, uvmesh: UVMesh) -> BakeParams:
    """params with the side --texel-density led to (the unwrap's report);
    params as given without one, or when the unwrap chose none (--udim with
    the file's UVs kept: the resolution is the tile's, as given)."""
    if params.texel_density is None or "resolution" not in uvmesh.report:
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


