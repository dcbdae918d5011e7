"""UV atlas: keep the file's UVs or unwrap with xatlas (in subprocesses).

Three unwraps: ``method="partitioned"`` charts pieces of the mesh with
xatlas in parallel workers (baker/unwrap/charts.py) and packs every chart at
once (baker/unwrap/pack.py); ``method="project"`` charts by projection
(baker/unwrap/project.py, NumPy only) and packs the charts' boxes in a
skyline; ``method="whole"`` is one xatlas run over the whole mesh
(``unwrap``), kept for comparison.  ``method="auto"`` (the default) is
"project" past PROJECT_FACES faces, else "partitioned" (``auto_method``).
See docs/unwrap.md.

xatlas-python normalizes u by the atlas width and v by its height, so a
non-square atlas is rescaled here onto the output's W x H with one uniform
texel density (square texels), never stretched.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import BakeInputError
from ..io.mesh import MeshData
from ..lifeline import child_env
from .partition import check_outliers, piece_faces, unwrap_budget, xatlas_scale
from .quality import texel_density


@dataclass
class UVMesh:
    """The mesh as baked: vertices split along UV seams.

    positions: (V, 3) float64 modeling coordinates
    normals:   (V, 3) float64 unit normals (the ones the lighting uses)
    uvs:       (V, 2) float64 in [0, 1], OBJ convention (v = 0 at the image bottom)
    faces:     (F, 3) int64
    vmapping:  (V,) int64 index of each vertex in the loaded mesh
    """

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    faces: np.ndarray
    vmapping: np.ndarray
    source: str  # "file" or "xatlas"
    charts: int = 0
    report: dict = field(default_factory=dict)  # see unwrap_partitioned
    # the source scene to write it object by object (baker.io.usd.MeshScene),
    # set by the bake for a USD input unless --flatten; never cached
    scene: object | None = None


def uv_problem(uvs: np.ndarray, faces: np.ndarray, width: int, height: int) -> str | None:
    """Why these UVs cannot be baked as they are, or None if they can.

    uvs (V, 2) float64, faces (F, 3) int64.  Checked: inside [0, 1], some UV
    area, and no two triangles covering one texel centre (at up to 1024^2).
    """
    from ..reference.kernels import raster_coverage_count

    used = uvs[np.unique(faces)]
    eps = 1e-6
    if used.min() < -eps or used.max() > 1 + eps:
        return "UVs lie outside [0, 1] (tiled or unnormalized)"
    t = uvs[faces]
    area = np.abs(
        (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
        - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
    )
    if not (area > 0).any():
        return "every UV triangle has zero area"
    scale = min(1.0, 1024 / max(width, height))
    w, h = max(1, int(width * scale)), max(1, int(height * scale))
    count = raster_coverage_count(uvs, faces, w, h)
    overlapped = int((count > 1).sum())
    if overlapped > 0:
        return f"UV triangles overlap ({overlapped} texels at {w}x{h} covered twice)"
    return None


def keep_uvs(mesh: MeshData) -> UVMesh:
    return UVMesh(
        positions=mesh.positions,
        normals=mesh.normals,
        uvs=np.clip(mesh.uvs, 0.0, 1.0),
        faces=mesh.faces,
        vmapping=np.arange(mesh.positions.shape[0], dtype=np.int64),
        source="file",
    )


def kept_uvs(mesh: MeshData, density: float | None, udim: bool = False,
             notes: list[str] | None = None) -> UVMesh:
    """The file's UVs, with the side for `density` when one is asked for.
    With `udim` the resolution is the tile's and the file's UVs decide the
    tiles, so a density cannot apply: a note says so."""
    uvm = keep_uvs(mesh)
    if udim:
        if density is not None and notes is not None:
            notes.append(f"--texel-density {density:g} not applied: the file's UVs are kept "
                         "and decide the UDIM tiles at --resolution; --uv unwrap charts the "
                         "mesh at that density")
        return uvm
    return uvm if density is None else file_uvs_at_density(uvm, density)


METHODS = ("auto", "partitioned", "whole", "project")
# Past this many faces (a small mesh, partition.SMALL_MESH_FACES) the
# default unwrap charts by projection: xatlas' charting costs 40-50 us of
# CPU a face (1-2 s of a cold bake at 15,000-45,000 faces, more than
# Blender's whole process), the projection's 0.1-0.25 s there; xatlas'
# charts pack 0-17 % denser (measured: docs/unwrap.md, Measurements).
PROJECT_FACES = 10_000
# ... unless the projection gives more charts than this share of the faces:
# a mesh of many small flat facets would be cut into more charts than the
# texture can fill, and is left to xatlas; scans give 0.3-0.9 %, decimated
# scans 1.2-3 %, CAD models 7-60 % (measured: docs/unwrap.md, Measurements).
PROJECT_MAX_CHARTS = 0.04
# ... and, for a mesh of at most partition.MID_MESH_FACES faces, only up to
# this many texels: past them xatlas' charts cover far more (56-61 % of 4096²
# on seven mid-size meshes against the projection's 46-51 %, which on one
# falls below Smart UV's coverage at our gutter) and its charting is a
# small part of a bake that size (measured: docs/unwrap.md, Measurements).
PROJECT_MAX_TEXELS = 2048 * 2048


def auto_method(n_faces: int, n_charts: int | None = None, texels: int = 0) -> str:
    """The unwrap method "auto" stands for on a mesh of `n_faces` faces
    whose projection gives `n_charts` charts (None: not charted yet), for a
    texture of `texels` texels (0: any size up to PROJECT_MAX_TEXELS)."""
    from .partition import MID_MESH_FACES

    if n_faces <= PROJECT_FACES:
        return "partitioned"
    if n_faces <= MID_MESH_FACES and texels > PROJECT_MAX_TEXELS:
        return "partitioned"
    if n_charts is not None and n_charts > PROJECT_MAX_CHARTS * n_faces:
        return "partitioned"
    return "project"

# Covered fraction below which the bake warns that the texture is mostly gutter.
POOR_COVERAGE = 0.25


def choose_uvs(mesh: MeshData, mode: str, width: int, height: int, margin: int, timeout: float,
               notes: list[str], *, method: str = "partitioned", jobs: int | None = None,
               progress: Callable[[int, int], None] | None = None,
               report: dict | None = None, charts_cache=None,
               texel_density: float | None = None, udim: bool = False) -> UVMesh:
    """Apply --uv auto|keep|unwrap.

    method: "auto", "partitioned", "whole" or "project" (see the module
    docstring); jobs: worker
    processes for the partitioned charting (default: the CPU count; the UVs
    do not depend on it); progress(pieces done, pieces) is called as pieces
    finish; report, if given, is filled with UVMesh.report; charts_cache (a
    cache.ChartsCache or None) keeps the partitioned unwrap's charts apart
    from their packing; texel_density (texels per unit, instead of width and
    height) makes the report's ``resolution`` the square side to bake at;
    with `udim` the density is kept and the charts spill into width x height
    UDIM tiles (``unwrap_udim``)."""
    global _LAST
    try:
        uvm = _choose_uvs(mesh, mode, width, height, margin, timeout, notes, method, jobs,
                          progress, charts_cache, texel_density, udim)
    finally:
        _LAST = None  # auto's charts served this unwrap: a big mesh is not kept after it
    if report is not None:
        report.update(uvm.report)
    return uvm


def _choose_uvs(mesh: MeshData, mode: str, width: int, height: int, margin: int,
                timeout: float, notes: list[str], method: str, jobs: int | None, progress,
                charts_cache, density: float | None, udim: bool = False) -> UVMesh:
    """choose_uvs without the report copy."""
    if mode == "keep":
        if mesh.uvs is None:
            raise BakeInputError(
                f"{mesh.source} has no UVs to keep: use --uv auto or --uv unwrap"
            )
        problem = uv_problem(mesh.uvs, mesh.faces, width, height)
        if problem and "overlap" not in problem:
            raise BakeInputError(f"--uv keep: {problem}; use --uv unwrap")
        if problem:
            notes.append(f"--uv keep: {problem}; overlapping texels go to the last triangle")
        return kept_uvs(mesh, density, udim, notes)
    if mode == "auto" and mesh.uvs is not None:
        problem = uv_problem(mesh.uvs, mesh.faces, width, height)
        if problem is None:
            return kept_uvs(mesh, density, udim, notes)
        notes.append(f"the file's UVs are not usable ({problem}); unwrapping with xatlas")
    if method not in METHODS:
        raise BakeInputError(f"unwrap method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "auto":
        texels = width * height
        if density is not None and not udim:  # the side the density asks for
            from .density import first_side, surface_area

            # (a density no side can hold is refused by the unwrap, after
            # the mesh's own checks)
            with contextlib.suppress(BakeInputError):
                texels = first_side(surface_area(mesh.positions, mesh.faces), density) ** 2
        method = auto_method(mesh.n_faces, texels=texels)
        if method == "project":  # (the charts are kept for the unwrap: _LAST)
            charts = projected(mesh, charts_cache, PROJECT_MAX_CHARTS * mesh.n_faces)[0]
            method = "partitioned" if charts is None else auto_method(
                mesh.n_faces, charts.n_charts, texels)
    check_outliers(mesh.positions, mesh.faces, mesh.source or "the mesh")
    if density is not None:
        if method == "whole":
            raise BakeInputError("--texel-density needs --unwrap-method auto, partitioned "
                                 "or project")
        if udim:
            return unwrap_udim(mesh, density, width, height, margin, timeout, notes, jobs=jobs,
                               progress=progress, charts_cache=charts_cache, method=method)
        return unwrap_at_density(mesh, density, margin, timeout, notes, jobs=jobs,
                                 progress=progress, charts_cache=charts_cache, method=method)
    if method == "whole":
        t0 = time.perf_counter()
        # the whole-mesh pack's cost grows with the texels too (31.6 s for
        # 9,216 faces at 16384^2)
        budget = min(timeout, unwrap_budget(mesh.n_faces, timeout) + 3e-7 * width * height)
        uvm = unwrap(mesh, width, height, margin, budget, notes)
        uvm.report = {"method": "whole", "pieces": 1, "charts": uvm.charts,
                      "seconds_charting": time.perf_counter() - t0, "seconds_packing": 0.0,
                      "texel_density": texel_density(uvm.uvs, uvm.faces, uvm.positions,
                                                     width, height)}
    else:
        uvm = unwrap_partitioned(mesh, width, height, margin, timeout, notes, jobs=jobs,
                                 progress=progress, charts_cache=charts_cache, method=method)
    return uvm


# Fallbacks tried in order when an unwrap crashes or times out.
# "jitter" perturbs the copy of the positions xatlas sees by that fraction of
# the mesh's extent (the bake keeps the real positions): xatlas-python 0.0.11
# segfaults in PackCharts on some very regular meshes, e.g.
# trimesh.creation.icosphere(subdivisions=6), and a jittered copy packs fine.
ATTEMPTS = (
    {},
    {"jitter": 1e-4},
    {"jitter": 1e-3, "block_align": True},
    {"jitter": 1e-3, "max_iterations": 4, "block_align": True},
)


def options_text(options: dict) -> str:
    shown = {k: v for k, v in options.items()
             if k not in ("width", "height", "padding", "budget")}
    return ", ".join(f"{k}={v}" for k, v in shown.items()) or "defaults"


def _run_worker(arrays: dict, options: dict, timeout: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="baker-unwrap-") as tmp:
        src, dst = os.path.join(tmp, "in.npz"), os.path.join(tmp, "out.npz")
        np.savez(src, **arrays, **{f"opt_{k}": v for k, v in options.items()})
        env = child_env()
        pkg_root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env["PYTHONPATH"] = pkg_root + os.pathsep + env.get("PYTHONPATH", "")
        proc = subprocess.run(
            [sys.executable, "-m", "baker.unwrap.worker", src, dst],
            capture_output=True,
            timeout=timeout,
            env=env,
        )
        if proc.returncode != 0:
            tail = proc.stderr.decode(errors="replace").strip().splitlines()[-1:] or [""]
            if proc.returncode < 0:
                try:
                    how = f"crashed ({signal.Signals(-proc.returncode).name})"
                except ValueError:
                    how = f"crashed (signal {-proc.returncode})"
            else:
                how = f"failed (exit status {proc.returncode}"
                how += f": {tail[0][:160]})" if tail[0] else ")"
            raise RuntimeError(f"xatlas {how} with options {options_text(options)}")
        with np.load(dst) as data:
            return {k: data[k] for k in data.files}


def _result_problem(result: dict, mesh: MeshData) -> str | None:
    """Why a worker's answer cannot be used (native code can return garbage
    without crashing), or None."""
    try:
        uvs = np.asarray(result["uvs"], np.float64)
        vmap = np.asarray(result["vmapping"])
        faces = np.asarray(result["faces"]).reshape(-1, 3)
        w, h = int(result["width"]), int(result["height"])
    except (KeyError, ValueError):
        return "returned an incomplete result"
    if w < 1 or h < 1 or uvs.ndim != 2 or uvs.shape != (vmap.shape[0], 2):
        return "returned an empty or malformed atlas"
    if not np.isfinite(uvs).all():
        return "returned non-finite UVs"
    if vmap.size == 0 or vmap.min() < 0 or vmap.max() >= mesh.positions.shape[0]:
        return "returned a vertex mapping out of range"
    if faces.shape[0] != mesh.faces.shape[0] or faces.min() < 0 or faces.max() >= vmap.shape[0]:
        return "returned faces that do not match the mesh"
    return None


def unwrap(mesh: MeshData, width: int, height: int, margin: int, timeout: float,
           notes: list[str]) -> UVMesh:
    """xatlas unwrap packed for a W x H texture with >= margin texels between charts."""
    # xatlas works in float32: centre the mesh in float64 first so an object
    # far from the origin keeps its precision (unwrapping is translation-free)
    lo, hi = mesh.positions.min(axis=0), mesh.positions.max(axis=0)
    arrays = {  # and near unit scale for xatlas' epsilons (the UVs come back normalized)
        "positions": (mesh.positions - (lo + hi) * 0.5) * xatlas_scale(float((hi - lo).max())),
        "faces": mesh.faces.astype(np.uint32),
        "normals": mesh.normals.astype(np.float32),
    }
    failures = []
    result = None
    timed_out = False
    for attempt in ATTEMPTS:  # (the worker itself stops refining near the budget)
        if timed_out:
            break  # the fallbacks are for crashes; none of them does less work
        options = {"padding": max(1, margin), "width": width, "height": height,
                   "budget": 0.8 * timeout, **attempt}
        try:
            result = _run_worker(arrays, options, timeout)
            problem = _result_problem(result, mesh)
            if problem is None:
                break
            failures.append(f"xatlas {problem} with options {options_text(attempt)}")
        except subprocess.TimeoutExpired:
            timed_out = True
            failures.append(f"xatlas timed out after {timeout:g} s with options "
                            f"{options_text(attempt)}")
        except RuntimeError as exc:
            failures.append(str(exc))
        result = None
    if result is None:
        raise BakeInputError(
            f"xatlas could not unwrap {mesh.source} ({'; '.join(failures)}); "
            "supply UVs and use --uv keep, or simplify the mesh"
        )
    if failures:
        notes.append(f"xatlas needed a fallback after: {'; '.join(failures)}")
    aw, ah = int(result["width"]), int(result["height"])
    # uniform scale down to fit W x H (square texels stay square)
    scale = min(width / aw, height / ah, 1.0)
    padding = float(result["padding"]) * scale
    if padding < margin:
        notes.append(
            f"the atlas does not fit {width}x{height} with {margin} texels between charts: "
            f"they are {padding:.1f} apart (raise --resolution or lower --margin)"
        )
    uv = result["uvs"].astype(np.float64)
    uvs = np.empty_like(uv)
    uvs[:, 0] = uv[:, 0] * aw * scale / width
    uvs[:, 1] = uv[:, 1] * ah * scale / height
    vmap = result["vmapping"].astype(np.int64)
    return UVMesh(
        positions=mesh.positions[vmap],
        normals=mesh.normals[vmap],
        uvs=np.clip(uvs, 0.0, 1.0),
        faces=result["faces"].astype(np.int64).reshape(-1, 3),
        vmapping=vmap,
        source="xatlas",
        charts=int(result["chart_count"]),
    )


def coverage_warning(utilization: float, charts: int, width: int, height: int,
                     margin: int) -> str | None:
    """The warning for an atlas that leaves most of the texture empty, with
    the fixes, or None."""
    if not utilization < POOR_COVERAGE:
        return None
    return (f"the {charts} charts cover only {100 * utilization:.1f} % of the {width}x{height} "
            f"texture (each keeps a {margin}-texel gutter): lower --margin, raise "
            "--resolution, or spill into UDIM tiles (--udim --texel-density T) for sharper bricks")


# A small mesh (partition.SMALL_MESH_FACES) whose pieces gave about one
# chart each is charted again as one piece, with xatlas' chart merging on
# (its default max_iterations=1; big meshes skip it, charts.CHART_OPTIONS).
# Not every small mesh is charted so: the merging gains a few points of
# coverage on some and loses more on others
# (measured: docs/unwrap.md, Measurements).
SMALL_MESH_OPTIONS = {"max_iterations": 1}
# ... up to this many faces: past them that charting costs 0.3-0.9 s (a
# 10,000-face capsule: 0.87 s, where Blender's whole process takes 1.5 s),
# and the mesh is charted by projection (0.05 s) instead: 6-7 % less
# density than the whole-mesh charting, 20 % more than the pieces'
# (measured: docs/unwrap.md, Measurements).
WHOLE_MESH_FACES = 5_000
# The charting of a crowded texture (see charts_for): the chart merging on.
CROWDED_OPTIONS = {"max_iterations": 1}
# xatlas charts whose texel density spreads wider than MAX_SPREAD (the 90th
# over the 10th area-weighted percentile of each face's UV area per unit of
# its area, density_spread's figure; Smart UV Project's is 1.37-1.47 on the
# bench's meshes) are charted again with xatlas' chart cost capped at
# SPREAD_OPTIONS' (its default 2.0 lets a chart stretch that far), and the
# charts that spread less are kept: a 3,796-face ball 1.41 -> 1.14 and a
# 5,856-face cow 1.36 -> 1.15, with more coverage at 2048^2 and 4096^2.
# Not for every mesh: the cap lowers others' coverage by up to 11 points at
# 1024^2 and raises a chair's anisotropy past 1.10 (measured: docs/unwrap.md,
# Measurements).
MAX_SPREAD = 1.30
SPREAD_OPTIONS = {"max_cost": 1.0}


def charts_spread(mesh: MeshData, charts) -> float:
    """density_spread of `charts` as any pack at one density lays them out
    (each chart's UV area is its 3D area: charts._normalized)."""
    from .quality import density_spread

    return density_spread(charts.uvs, charts.faces, mesh.positions[charts.vmapping], 1, 1)


def projected(mesh: MeshData, charts_cache=None, max_charts: float | None = None):
    """(charts by projection (project.project_charts), from `charts_cache`?):
    they depend on the geometry only, so one charting serves every texture.
    With `max_charts` (auto's look), (None, False) once the charting knows
    it would give more charts than that."""
    global _LAST
    from .charts import chart_key
    from .project import project_charts

    if _LAST is not None and _LAST[0] is mesh:  # auto's look, then the unwrap
        return _LAST[1], _LAST[2]
    key = None if charts_cache is None else chart_key(mesh, "project", None, 0)
    if key is not None:
        charts = charts_cache.load(key, mesh.n_faces, mesh.positions.shape[0])
        if charts is not None:
            return charts, True
    charts = project_charts(mesh, max_charts=max_charts)
    if charts is None:
        return None, False
    if key is not None:
        charts_cache.store(key, charts)
    _LAST = (mesh, charts, False)
    return charts, False


# The last mesh charted by ``projected`` and its answer: "auto" charts a
# mesh to choose, and the unwrap then uses those charts (held for one mesh).
_LAST: tuple | None = None


def charts_for(mesh: MeshData, width: int, height: int, margin: int, timeout: float,
               jobs: int | None, progress: Callable[[int, int], None] | None,
               charts_cache=None, crowding: bool = True, method: str = "partitioned"):
    """The mesh's charts for this texture, from `charts_cache` when it has
    them, else charted and stored there.  The piece size (``piece_faces``)
    depends on the resolution and margin only for small textures.  A mesh
    past SMALL_MESH_FACES and up to MID_MESH_FACES faces is charted once, as
    a crowded texture's charts are (below).  Past that, when the
    charts would crowd the texture (`crowding`, ``partition.gutter_share``
    over CROWDED_SHARE), the mesh is also charted into fewer, larger charts
    (xatlas' chart merging on, CROWDED_OPTIONS, and pieces of CROWDED_ROOM)
    and the set the skyline packs denser, each at the gutter the pack will
    give it (a set of too many charts gets a narrower one,
    ``pack.gutter_for``), is kept: fewer charts fill a crowded texture
    better on scans but not on every mesh, so the pack decides
    (measured: docs/unwrap.md, Measurements).  With method "project" the
    charts are by projection (``projected``), the same at every resolution.
    Returns (charts.Charts, whether they came from the cache)."""
    if method == "project":
        return projected(mesh, charts_cache)
    from .charts import PIECE_FACES
    from .layouts import skyline_pack
    from .pack import gutter_for
    from .partition import (
        CROWDED_ROOM,
        CROWDED_SHARE,
        MID_MESH_FACES,
        SMALL_MESH_FACES,
        gutter_share,
    )

    if crowding and SMALL_MESH_FACES < mesh.n_faces <= MID_MESH_FACES:
        # one charting, the one a crowded texture gets: on these meshes it
        # costs 1.0-1.35x the charting without the merging (not the 2x of a
        # large scan's pieces) and packs about as dense where the texture is
        # not crowded (0-3 % either way) and denser where it is, so the
        # charting the crowded rule added is saved
        # (measured: docs/unwrap.md, Measurements)
        size = piece_faces(mesh.n_faces, width, height, margin, PIECE_FACES, CROWDED_ROOM)
        return _charted(mesh, size, CROWDED_OPTIONS, timeout, jobs, progress, charts_cache)
    size = piece_faces(mesh.n_faces, width, height, margin, PIECE_FACES)
    charts, cached = _charted(mesh, size, None, timeout, jobs, progress, charts_cache)
    if (not crowding or mesh.n_faces <= SMALL_MESH_FACES
            or gutter_share(charts.n_charts, width, height, margin) <= CROWDED_SHARE):
        return charts, cached
    size = piece_faces(mesh.n_faces, width, height, margin, PIECE_FACES, CROWDED_ROOM)
    fewer, fewer_cached = _charted(mesh, size, CROWDED_OPTIONS, timeout, jobs, progress,
                                   charts_cache)
    spent = (0.0 if cached else charts.seconds) + (0.0 if fewer_cached else fewer.seconds)
    t0 = time.perf_counter()
    # each set at the gutter pack_charts will give it: narrower than the
    # margin for a set of too many charts (pack.gutter_for).  The winner
    # keeps its skyline search for pack_charts (Charts.skyline)
    def density(c) -> float:
        return skyline_pack(c, width, height, gutter_for(c.n_charts, width, height, margin))[1]

    # the same charts both ways (a mesh of parts the merging cannot join):
    # nothing to choose, and two searches of thousands of charts saved
    if not _same_charts(fewer, charts) and density(fewer) > density(charts):
        charts = fewer
    # the report's charting seconds: both chartings (a cached one took none)
    # and the choice between them
    charts.seconds = spent + time.perf_counter() - t0
    return charts, cached and fewer_cached


def _same_charts(a, b) -> bool:
    """Whether two chart sets of one mesh are the same charts, laid out the same."""
    return (a.n_charts == b.n_charts and np.array_equal(a.chart, b.chart)
            and np.array_equal(a.faces, b.faces) and np.array_equal(a.vmapping, b.vmapping)
            and np.array_equal(a.uvs, b.uvs))


def _charted(mesh: MeshData, size: int, options: dict | None, timeout: float,
             jobs: int | None, progress: Callable[[int, int], None] | None, charts_cache):
    """(charts of pieces of `size` faces with chart `options`, from the
    cache?): charts_cache's, else charted and stored."""
    from .charts import chart_key, chart_mesh
    from .partition import SMALL_MESH_FACES
    from .project import without_overlaps

    key = None if charts_cache is None else chart_key(mesh, "partitioned", options, size)
    if key is not None:
        charts = charts_cache.load(key, mesh.n_faces, mesh.positions.shape[0])
        if charts is not None:
            if progress is not None:
                progress(charts.pieces, charts.pieces)
            return charts, True
    charts = chart_mesh(mesh, jobs=jobs, timeout=timeout, progress=progress, piece_faces=size,
                        options=options)
    charted_as = (size, options)  # (piece faces, options) of the charts kept
    if (mesh.n_faces <= SMALL_MESH_FACES and 1 < charts.pieces
            and 2 * charts.n_charts < 3 * charts.pieces):
        # about one chart a piece: the cuts made the charts (bent strips
        # that cover far less than a whole-mesh unwrap).  As one piece with
        # the chart merging on, the charts cover nearly as much with the
        # whole-mesh unwrap's density spread; without the merging they cover
        # a little more but spread the density much wider
        # (measured: docs/unwrap.md, Measurements).  Past WHOLE_MESH_FACES
        # that charting costs more than the rest of the bake, and such a
        # smooth mesh is charted by projection instead
        if mesh.n_faces > WHOLE_MESH_FACES:
            by_projection = projected(mesh, None)[0]
            # (a copy: `projected` keeps its answer for the next call)
            charts = dataclasses.replace(by_projection,
                                         seconds=charts.seconds + by_projection.seconds)
        else:
            charted_as = (mesh.n_faces, SMALL_MESH_OPTIONS)
            charts = chart_mesh(mesh, jobs=jobs, timeout=timeout, progress=progress,
                                piece_faces=mesh.n_faces, options=SMALL_MESH_OPTIONS)
    spread = None if charts.method == "project" else charts_spread(mesh, charts)
    if spread is not None and spread > MAX_SPREAD:
        tighter = chart_mesh(mesh, jobs=jobs, timeout=timeout, progress=progress,
                             piece_faces=charted_as[0],
                             options={**(charted_as[1] or {}), **SPREAD_OPTIONS})
        seconds = charts.seconds + tighter.seconds
        if charts_spread(mesh, tighter) < spread:
            charts = tighter
        charts = dataclasses.replace(charts, seconds=seconds)
    if charts.method != "project":
        charts = without_overlaps(mesh, charts)  # xatlas' charts may overlap themselves
    if key is not None:
        charts_cache.store(key, charts)
    return charts, False


def unwrap_partitioned(mesh: MeshData, width: int, height: int, margin: int, timeout: float,
                       notes: list[str], *, jobs: int | None = None,
                       progress: Callable[[int, int], None] | None = None,
                       charts=None, charts_cache=None, method: str = "partitioned") -> UVMesh:
    """Chart pieces in parallel, pack every chart once (W x H, >= margin
    texels of gutter per chart).  `charts` (a charts.Charts, e.g. from a
    cache under charts.chart_key) skips the charting; so does a hit in
    `charts_cache` (a cache.ChartsCache: ``load(key, faces, vertices)``,
    ``store(key, charts)``), which a fresh charting is stored into.
    method "project" charts by projection and packs with the NumPy
    layouts only (``pack.pack_charts(xatlas=False)``).

    UVMesh.report: method, pieces, charts, packer ("xatlas", "skyline", "shelf"),
    utilization (chart area / texture area), texel_density (texels per
    modeling unit, area-weighted), seconds_charting, seconds_packing,
    fallbacks (list of str), warning (str or None)."""
    from .pack import pack_charts

    cached = charts is not None
    if charts is None:
        charts, cached = charts_for(mesh, width, height, margin, timeout, jobs, progress,
                                    charts_cache, method=method)
    packed = pack_charts(charts, width, height, margin, unwrap_budget(charts.n_charts, timeout),
                         xatlas=charts.method != "project")
    return packed_uvmesh(mesh, charts, packed, cached, width, height, margin, notes, method)


def packed_uvmesh(mesh: MeshData, charts, packed, cached: bool, width: int, height: int,
                  margin: int, notes: list[str], method: str = "partitioned") -> UVMesh:
    """The UVMesh of charts placed by a pack (pack.Packed), with its report
    (see unwrap_partitioned); the notes get the fallbacks and warnings."""
    from .pack import gutter_for

    notes += [f"xatlas needed a fallback after: {f}" for f in charts.fallbacks]
    notes += packed.notes
    # (the gutter the charts got: narrower than the margin when they were too many)
    warning = coverage_warning(packed.utilization, charts.n_charts, width, height,
                               gutter_for(charts.n_charts, width, height, margin))
    if warning:
        notes.append(warning)
    vmap = charts.vmapping
    uvm = UVMesh(positions=mesh.positions[vmap], normals=mesh.normals[vmap], uvs=packed.uvs,
                 faces=charts.faces, vmapping=vmap, source="xatlas", charts=charts.n_charts)
    uvm.report = {
        # (charts by projection, whichever method asked for them: _charted)
        "method": charts.method if charts.method == "project" else method,
        "pieces": charts.pieces, "charts": charts.n_charts,
        "packer": packed.packer, "utilization": packed.utilization,
        "texel_density": texel_density(uvm.uvs, uvm.faces, uvm.positions, width, height),
        "seconds_charting": 0.0 if cached else charts.seconds,
        "seconds_packing": packed.seconds, "charts_cached": cached,
        "fallbacks": list(charts.fallbacks), "warning": warning,
    }
    return uvm


def unwrap_at_density(mesh: MeshData, density: float, margin: int, timeout: float,
                      notes: list[str], *, jobs: int | None = None,
                      progress: Callable[[int, int], None] | None = None,
                      charts_cache=None, method: str = "partitioned") -> UVMesh:
    """The partitioned (or `method` "project") unwrap packed into the smallest square (side a
    multiple of density.SIDE_STEP) that gives every chart >= `density`
    texels per unit (baker/unwrap/density.py).  UVMesh.report adds ``resolution``
    [side, side] and ``texel_density_requested``; its ``texel_density`` is
    the density reached."""
    from .density import first_side, pack_at_density, surface_area

    side = first_side(surface_area(mesh.positions, mesh.faces), density)
    charts, cached = charts_for(mesh, side, side, margin, timeout, jobs, progress, charts_cache,
                                method=method)
    side, packed = pack_at_density(charts, density, margin, side,
                                   unwrap_budget(charts.n_charts, timeout),
                                   xatlas=charts.method != "project")
    uvm = packed_uvmesh(mesh, charts, packed, cached, side, side, margin, notes, method)
    uvm.report.update(resolution=[side, side], texel_density_requested=density)
    return uvm


def file_uvs_at_density(uvm: UVMesh, density: float) -> UVMesh:
    """File UVs kept under --texel-density: the square side (a multiple of
    density.SIDE_STEP, rounded up) at which they give `density` texels per
    unit on the area-weighted mean, in UVMesh.report."""
    from .density import check_side, round_side

    per_side = texel_density(uvm.uvs, uvm.faces, uvm.positions, 1, 1)
    check_side(density / max(per_side, 1e-300), density, "the file's UVs")
    side = round_side(density / per_side)
    uvm.report = {"resolution": [side, side], "texel_density_requested": density,
                  "texel_density": texel_density(uvm.uvs, uvm.faces, uvm.positions, side, side)}
    return uvm


def unwrap_udim(mesh: MeshData, density: float, width: int, height: int, margin: int,
                timeout: float, notes: list[str], *, jobs: int | None = None,
                progress: Callable[[int, int], None] | None = None,
                charts_cache=None, method: str = "partitioned") -> UVMesh:
    """The partitioned (or `method` "project") unwrap at exactly `density` texels per unit, charts
    in a skyline spilling into width x height UDIM tiles (layouts.pack_tiles,
    baker/unwrap/udim.py).  UVs are UDIM UVs: tile k at u in [k % 10, k % 10 + 1),
    v in [k // 10, k // 10 + 1).  UVMesh.report adds ``tiles`` (their UDIM
    numbers), ``resolution`` (the tile's) and ``texel_density_requested``.
    More than udim.MAX_TILES tiles are refused: up front from the surface
    area, else after the pack; so is a chart larger than a tile."""
    from .density import surface_area
    from .layouts import chart_sides, pack_tiles
    from .pack import Packed
    from .udim import check_area, check_tile_count, place_in_tiles, tile_number

    check_area(surface_area(mesh.positions, mesh.faces), density, width, height)
    # the charts spill into as many tiles as they need: no tile is crowded
    charts, cached = charts_for(mesh, width, height, margin, timeout, jobs, progress,
                                charts_cache, crowding=False, method=method)
    t0 = time.perf_counter()
    try:
        uvs, tile, n = pack_tiles(charts, density, width, height, margin)
    except ValueError as exc:
        raise BakeInputError(f"--udim: {exc}: raise --resolution or lower --texel-density"
                             ) from None
    check_tile_count(n, f"the {charts.n_charts} charts as packed at {density:g} texels per "
                     f"unit into {width}x{height} tiles")
    vtile = np.zeros(uvs.shape[0], np.int64)
    vtile[charts.faces.reshape(-1)] = np.repeat(tile[charts.chart], 3)
    area = chart_sides(charts)[1]  # (C,) each chart's, square modeling units
    filled = density ** 2 * float(area.sum()) / (n * width * height)
    packed = Packed(uvs=place_in_tiles(uvs, vtile), texels_per_unit=density,
                    utilization=filled, coarse=1, packs=0, packer="skyline",
                    seconds=time.perf_counter() - t0, notes=[])
    uvm = packed_uvmesh(mesh, charts, packed, cached, width, height, margin, mine := [],
                        method)
    notes += [m for m in mine if m != uvm.report["warning"]]
    # the density is the user's and the last tile is partly empty by
    # construction, so the coverage warning looks at the full tiles only:
    # there it means the gutters take most of each tile
    warning = tiles_warning(charts.n_charts, area, tile, n, density, width, height, margin)
    if warning:
        notes.append(warning)
    uvm.report.update(tiles=[tile_number(k) for k in range(n)], resolution=[width, height],
                      texel_density_requested=density, warning=warning)
    return uvm


def tiles_warning(n_charts: int, area: np.ndarray, tile: np.ndarray, n: int, density: float,
                  width: int, height: int, margin: int) -> str | None:
    """The warning for UDIM tiles that the charts' gutters mostly fill, with
    the fixes, or None: the charts' area on the full tiles (all but the
    last), at `density`, under POOR_COVERAGE of them.  area: (C,) float64
    each chart's area, square modeling units; tile: (C,) int64 its tile
    index (0-based); n tiles."""
    if n < 2:
        return None
    on_tile = np.bincount(tile, area, n)
    filled = density ** 2 * float(on_tile[:n - 1].sum()) / ((n - 1) * width * height)
    if not filled < POOR_COVERAGE:
        return None
    return (f"the {n_charts} charts cover only {100 * filled:.1f} % of the {n - 1} full "
            f"{width}x{height} UDIM tiles (each keeps a {margin}-texel gutter): lower --margin, "
            "or raise --texel-density for larger charts against the same gutters")
