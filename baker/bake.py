"""bake(): load -> unwrap -> raster -> shade -> gutter -> write, with timings."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from . import __version__
from .errors import BakeInputError
from .gutter import gutter_ids, push_pull
from .mesh import MeshData, load_mesh, mesh_from_trimesh
from .output import (
    MESH_EXTS,
    TEXTURE_EXTS,
    Transaction,
    check_not_input,
    check_writable,
    write_glb,
    write_obj,
    write_texture,
)
from .params import BakeParams, make_params
from .unwrap import UVMesh, choose_uvs

STAGES = ("load", "unwrap", "raster", "shade", "gutter", "write")


@dataclass
class BakeResult:
    """What a bake produced.

    color:  (H, W, 4) float32 display-referred RGB (the book's values), A = coverage
    mask:   (H, W) float32 coverage, 1 = texel centre inside a triangle
    aovs:   name -> (H, W) or (H, W, 3) float32 extra outputs asked for
    ids:    (H, W) int32 triangle id + 1 per texel, 0 = empty (uvmesh.faces order)
    uvmesh: the mesh as baked, with its UVs
    """

    color: np.ndarray
    mask: np.ndarray
    aovs: dict
    ids: np.ndarray
    uvmesh: UVMesh
    params: BakeParams
    timings: dict = field(default_factory=dict)
    outputs: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    stages: dict = field(default_factory=dict)
    device: str = ""
    build_seconds: float = 0.0

    def summary(self) -> dict:
        """JSON-able report (the CLI's --json)."""
        h, w = self.mask.shape
        return {
            "outputs": self.outputs,
            "resolution": [w, h],
            "timings": {k: round(v, 6) for k, v in self.timings.items()},
            "stages": self.stages,
            "kernel_build_seconds": round(self.build_seconds, 6),
            "device": self.device,
            "triangles": int(self.uvmesh.faces.shape[0]),
            "uv_source": self.uvmesh.source,
            "covered_texels": int(self.mask.sum()),
            "warnings": self.warnings,
            "version": __version__,
        }


def default_mesh_out(out: str) -> str:
    return os.path.splitext(out)[0] + ".obj"


def bake(mesh, out: str | None = None, *, mesh_out: str | None = None,
         params: BakeParams | None = None, progress=None, **kwargs) -> BakeResult:
    """Bake the brick shader into a texture.

    mesh: a path, a trimesh.Trimesh/Scene, or a MeshData.
    out: texture path (.exr .png .tif .tx) or None to only return arrays.
    mesh_out: UV mesh path (.obj or .glb); default ``<out stem>.obj`` when out
    is given; pass "" for none.  Other keywords: BakeParams fields (validated),
    or pass ``params``.
    """
    if params is None:
        params = make_params(**kwargs)
    elif kwargs:
        raise BakeInputError("pass either params= or keyword parameters, not both")
    timings = {k: 0.0 for k in STAGES}
    stages = {}
    notes: list[str] = []
    if out is not None:
        check_writable(out, TEXTURE_EXTS, "texture")
        if mesh_out is None:
            mesh_out = default_mesh_out(out)
        if mesh_out:
            check_writable(mesh_out, MESH_EXTS, "mesh")
            check_not_input(mesh_out, mesh)
    # the device is needed anyway: fail on a missing OpenCL before the slow stages
    from .device import get_device

    device = get_device(params.device)
    build0 = device.build_seconds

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
    w, h = params.width, params.height
    uvmesh = choose_uvs(md, params.uv, w, h, params.margin, params.unwrap_timeout, notes)
    timings["unwrap"] = time.perf_counter() - t0
    stages["unwrap"] = "ran" if uvmesh.source == "xatlas" else "kept file UVs"

    from .raster import rasterize
    from .shade import Shader

    t0 = time.perf_counter()
    ids = rasterize(device, uvmesh.uvs, uvmesh.faces, w, h)
    timings["raster"] = time.perf_counter() - t0
    stages["raster"] = "ran"

    t0 = time.perf_counter()
    ext = gutter_ids(ids, params.margin)
    t_gutter = time.perf_counter() - t0

    t0 = time.perf_counter()
    extra = tuple(o for o in params.outputs if o in ("light", "position", "normal"))
    shader = Shader(device, uvmesh, w, h, params, extra)
    shaded = shader.tile(ext)
    timings["shade"] = time.perf_counter() - t0
    stages["shade"] = "ran"

    t0 = time.perf_counter()
    color = shaded["color"]
    known = ext != 0
    push_pull(color, known)
    color[..., 3] = (ids > 0).astype(np.float32)  # coverage stays coverage
    aovs = {}
    if "mask" in params.outputs:
        aovs["mask"] = color[..., 3].copy()
    for name in extra:
        aovs[name] = shaded[name]
    timings["gutter"] = t_gutter + time.perf_counter() - t0
    stages["gutter"] = "ran"

    result = BakeResult(
        color=color, mask=color[..., 3].copy(), aovs=aovs, ids=ids, uvmesh=uvmesh,
        params=params, timings=timings, warnings=notes, stages=stages, device=device.name,
    )
    result.build_seconds = device.build_seconds - build0

    t0 = time.perf_counter()
    if out is not None:
        header = {"version": __version__, "params": params.shading_key()}
        txn = Transaction()
        try:
            written = write_texture(txn, out, color, aovs, params, header)
            if mesh_out:
                if mesh_out.lower().endswith(".glb"):
                    written += write_glb(txn, mesh_out, uvmesh, color)
                else:
                    written += write_obj(txn, mesh_out, uvmesh, out)
            result.outputs = txn.commit()
        except BaseException:
            txn.abort()
            raise
        stages["write"] = "ran"
    else:
        stages["write"] = "skipped (no output path)"
    timings["write"] = time.perf_counter() - t0
    timings["total"] = sum(timings[k] for k in STAGES)
    return result
