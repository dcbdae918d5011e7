"""bake(): load -> unwrap -> raster -> shade -> gutter -> write, with timings."""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from . import __version__
from .cache import GeometryLookup, open_cache
from .errors import BakeInputError
from .gutter import gutter_ids
from .mesh import MeshData, load_mesh, mesh_from_trimesh
from .output import (
    MESH_EXTS,
    TEXTURE_EXTS,
    TextureSink,
    Transaction,
    check_not_input,
    check_writable,
    encode_display,
    write_glb,
    write_obj,
)
from .params import SCALAR_OUTPUTS, BakeParams, make_params
from .unwrap import UVMesh, choose_uvs

STAGES = ("load", "unwrap", "raster", "shade", "gutter", "write")
# Images are processed in bands of at most this many texels (~60 bytes each
# of working memory), and only bakes up to KEEP_ARRAYS_TEXELS keep the whole
# image in memory for the Python API by default.
BAND_TEXELS = 1 << 23
KEEP_ARRAYS_TEXELS = 4096 * 4096
TX_MAX_TEXELS = 8192 * 8192


@dataclass
class BakeResult:
    """What a bake produced.

    color:  (H, W, 4) float32 display-referred RGB (the book's values), A = coverage
    mask:   (H, W) float32 coverage, 1 = texel centre inside a triangle
    aovs:   name -> (H, W) or (H, W, 3) float32 extra outputs asked for
    ids:    (H, W) int32 triangle id + 1 per texel, 0 = empty (uvmesh.faces order)
    uvmesh: the mesh as baked, with its UVs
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

    def summary(self) -> dict:
        """JSON-able report (the CLI's --json)."""
        w, h = self.resolution
        return {
            "outputs": self.outputs,
            "resolution": [w, h],
            "timings": {k: round(v, 6) for k, v in self.timings.items()},
            "stages": self.stages,
            "kernel_build_seconds": round(self.build_seconds, 6),
            "cache": self.cache,
            "device": self.device,
            "triangles": int(self.uvmesh.faces.shape[0]),
            "uv_source": self.uvmesh.source,
            "covered_texels": None if self.mask is None else int(self.mask.sum()),
            "warnings": self.warnings,
            "version": __version__,
        }


def default_mesh_out(out: str) -> str:
    return os.path.splitext(out)[0] + ".obj"


def bake(mesh, out: str | None = None, *, mesh_out: str | None = None,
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
    progress: optional wrapper for the band iterator (e.g. tqdm).
    cache, cache_dir: the geometry cache (baker/cache.py).  By default the
    Python API caches only when given a ``cache_dir``; ``cache=True`` uses
    the default folder, ``cache=False`` never caches (the CLI caches by default).
    """
    if params is None:
        params = make_params(**kwargs)
    elif kwargs:
        raise BakeInputError("pass either params= or keyword parameters, not both")
    timings = {k: 0.0 for k in STAGES}
    timings["cache"] = 0.0
    stages = {}
    notes: list[str] = []
    if out is not None:
        check_writable(out, TEXTURE_EXTS, "texture")
        if out.lower().endswith(".tx") and params.width * params.height > TX_MAX_TEXELS:
            raise BakeInputError(
                f".tx output is built in memory: at most {TX_MAX_TEXELS} texels; "
                "bake an .exr and convert it with maketx"
            )
        if mesh_out is None:
            mesh_out = default_mesh_out(out)
        if mesh_out:
            check_writable(mesh_out, MESH_EXTS, "mesh")
            check_not_input(mesh_out, mesh)
    # the device is needed anyway: fail on a missing OpenCL before the slow stages
    from .device import get_device

    device = get_device(params.device)
    build0 = device.build_seconds

    w, h = params.width, params.height
    geo_cache = GeometryLookup(open_cache(cache, cache_dir), params)
    cached = geo_cache.lookup(mesh, timings)  # None: a miss, or no cache
    n_notes = len(notes)
    if cached is not None:
        uvmesh = cached.uvmesh
        notes += cached.notes
        stages.update(load="cached", unwrap="cached")
    else:
        t0 = time.perf_counter()
        if isinstance(mesh, MeshData):
            md = mesh
        elif isinstance(mesh, str | os.PathLike):
            md = load_mesh(mesh)
        else:
            md = mesh_from_trimesh(mesh)
        notes += md.warnings
        timings["load"] = time.perf_counter() - t0
        stages["load"] = "ran"

        t0 = time.perf_counter()
        uvmesh = choose_uvs(md, params.uv, w, h, params.margin, params.unwrap_timeout, notes)
        timings["unwrap"] = time.perf_counter() - t0
        stages["unwrap"] = "ran" if uvmesh.source == "xatlas" else "kept file UVs"

    from .raster import Rasterizer
    from .shade import Shader

    rasterizer = None
    if cached is None:
        t0 = time.perf_counter()
        rasterizer = Rasterizer(device, uvmesh.uvs, uvmesh.faces, w, h)
        timings["raster"] += time.perf_counter() - t0
    t0 = time.perf_counter()
    extra = tuple(o for o in params.outputs if o in ("light", "position", "normal"))
    aov_names = tuple(o for o in params.outputs if o != "color")
    shader = Shader(device, uvmesh, w, h, params, extra)
    timings["shade"] += time.perf_counter() - t0

    if keep_arrays is None:
        keep_arrays = w * h <= KEEP_ARRAYS_TEXELS
    full = None
    if keep_arrays:
        full = {"color": np.zeros((h, w, 4), np.float32), "ids": np.zeros((h, w), np.int32)}
        full.update({k: np.zeros((h, w) if k in SCALAR_OUTPUTS else (h, w, 3), np.float32)
                     for k in aov_names})
    glb_rgb = None
    if out is not None and mesh_out and mesh_out.lower().endswith(".glb") and not keep_arrays:
        glb_rgb = np.zeros((h, w, 3), np.uint8)  # the GLB embeds an 8-bit copy

    header = {"version": __version__, "params": params.output_key()}
    txn, mesh_txn = Transaction(), Transaction()
    sink = geo_store = mesh_job = None
    pool = ThreadPoolExecutor(1)
    try:
        if cached is None:
            geo_store = geo_cache.writer(uvmesh, notes[n_notes:])
        if out is not None and mesh_out and not mesh_out.lower().endswith(".glb"):
            # the OBJ is formatted (Python) while the bands shade and encode
            mesh_job = pool.submit(write_obj, mesh_txn, mesh_out, uvmesh, out)
        if out is not None:
            t0 = time.perf_counter()
            sink = TextureSink(txn, out, w, h, params, aov_names, header)
            timings["write"] += time.perf_counter() - t0
        band = max(1, min(h, band_texels // max(w, 1)))
        margin = params.margin
        bands = range(0, h, band)
        if progress:
            bands = progress(bands)
        for r0 in bands:
            bh = min(band, h - r0)
            # a halo of `margin` rows: the gutter of this band's texels may
            # continue a triangle covering a texel of the neighbouring band
            h0, h1 = max(0, r0 - margin), min(h, r0 + bh + margin)
            if cached is not None:
                t0 = time.perf_counter()
                ext = np.array(cached.ext[r0 : r0 + bh])
                ids = np.maximum(ext, 0)
                timings["cache"] += time.perf_counter() - t0
            else:
                t0 = time.perf_counter()
                ids_halo = rasterizer.tile(0, h0, w, h1 - h0)
                timings["raster"] += time.perf_counter() - t0
                t0 = time.perf_counter()
                ext_halo = gutter_ids(ids_halo, margin)
                core = slice(r0 - h0, r0 - h0 + bh)
                ids, ext = ids_halo[core], ext_halo[core]
                timings["gutter"] += time.perf_counter() - t0
                if geo_store is not None:
                    geo_store.write_band(r0, ext, timings)
            t0 = time.perf_counter()
            # a bake that keeps its arrays shades straight into their rows
            dest = None if full is None else {
                k: full[k][r0 : r0 + bh] for k in ("color",) + extra}
            # the fill beyond the gutter (push-pull over the band) runs on the
            # device too, before the colour comes back: its time is in "shade"
            shaded = shader.tile(np.ascontiguousarray(ext), 0, r0, out=dest, fill=True)
            timings["shade"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            color = shaded["color"]
            color[..., 3] = (ids > 0).astype(np.float32)  # coverage stays coverage
            aovs = {}
            for name in aov_names:
                aovs[name] = color[..., 3].copy() if name == "mask" else shaded[name]
            timings["gutter"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            if sink is not None:
                sink.write_band(r0, color, aovs)
            if full is not None:  # (color and the shaded outputs are in place)
                full["ids"][r0 : r0 + bh] = ids
                for name in aov_names:
                    if name not in dest:
                        full[name][r0 : r0 + bh] = aovs[name]
            if glb_rgb is not None:
                glb_rgb[r0 : r0 + bh] = encode_display(color[..., :3], 8)
            timings["write"] += time.perf_counter() - t0

        if geo_store is not None:
            geo_store.commit(timings)
            geo_store = None
        t0 = time.perf_counter()
        outputs = []
        if sink is not None:
            outputs += sink.close()
            sink = None
            if mesh_out:
                if mesh_out.lower().endswith(".glb"):
                    rgb = glb_rgb if glb_rgb is not None else encode_display(
                        full["color"][..., :3], 8)
                    outputs += write_glb(txn, mesh_out, uvmesh, rgb)
                else:
                    outputs += mesh_job.result()
                    txn.staged += mesh_txn.staged
                    mesh_txn.staged = []
            txn.commit()
            stages["write"] = "ran"
        else:
            stages["write"] = "skipped (no output path)"
        timings["write"] += time.perf_counter() - t0
    except BaseException:
        if sink is not None:
            sink.discard()
        if geo_store is not None:
            geo_store.abort()
        if mesh_job is not None:
            mesh_job.exception()  # let it finish staging before the abort
        txn.abort()
        mesh_txn.abort()
        raise
    finally:
        pool.shutdown()
    for k in ("raster", "shade", "gutter"):
        stages[k] = "ran"
    if cached is not None:
        stages.update(raster="cached", gutter="ran (fill only; gutter ids cached)")
    stages["cache"] = geo_cache.status

    result = BakeResult(
        color=full["color"] if full else None,
        mask=full["color"][..., 3].copy() if full else None,
        aovs={k: full[k] for k in aov_names} if full else {},
        ids=full["ids"] if full else None,
        uvmesh=uvmesh, params=params, timings=timings, warnings=notes, stages=stages,
        device=device.name, outputs=outputs, resolution=(w, h),
    )
    result.build_seconds = device.build_seconds - build0
    result.cache = geo_cache.report()
    if geo_cache.error:
        notes.append(geo_cache.error)
    result.timings["total"] = sum(timings[k] for k in STAGES) + timings.get("cache", 0.0)
    return result
