"""Where a written UV mesh's vertices sit: the offset that keeps float32
positions exact far from the origin, and the change of frame to glTF's
Y up in metres.  NumPy only (the writers of baker/io/mesh_writers.py and
baker/io/usd.py share it)."""

from __future__ import annotations

import numpy as np

# A mesh whose vertices lie farther from the origin than this many times its
# extent keeps them relative to its centre, the offset in its node (glTF) or
# xform (USD, double): float32 positions then keep 2^-24 of the extent, not
# of the distance (an object 1.87 across at 1e6 lost up to 0.06 units)
FAR = 16.0


def placement(positions: np.ndarray) -> np.ndarray | None:
    """(3,) float64 the offset to move (V, 3) float64 positions by before
    they are stored as float32 (their box's centre), or None when they
    are near enough to the origin to be stored as they are."""
    if positions.shape[0] == 0:
        return None
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    extent = float((hi - lo).max())
    if float(np.abs(positions).max()) <= FAR * extent:
        return None
    return 0.5 * (lo + hi)


# Z up to glTF's Y up: (x, y, z) -> (x, z, -y), a rotation (the winding is kept)
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def gltf_frame(units) -> tuple[np.ndarray, float]:
    """(rotation (3, 3), scale) taking coordinates in `units` (a
    usd.SceneUnits: up_axis, meters_per_unit) to glTF's (Y up, metres):
    rotate, then scale by metersPerUnit."""
    rotation = Z_UP_TO_Y_UP if units.up_axis.upper() == "Z" else np.eye(3)
    return rotation, float(units.meters_per_unit)


def to_gltf(positions: np.ndarray, normals: np.ndarray, units) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float64 positions and normals in `units` -> glTF's frame (the
    same arrays when `units` are glTF's already)."""
    rotation, scale = gltf_frame(units)
    if scale == 1.0 and rotation is not Z_UP_TO_Y_UP:
        return positions, normals
    return (positions @ rotation.T) * scale, normals @ rotation.T


def coordinates_report(mesh_out: str, units, positions: np.ndarray) -> tuple[dict, str | None]:
    """What the UV mesh `mesh_out`'s coordinates mean, for --json, and a
    warning for an OBJ that keeps a stage's frame: ({"up_axis",
    "meters_per_unit", "converted_from" (glTF from another frame), "offset"
    (the node's or xform's translation, far from the origin), "kept" (an OBJ,
    which declares neither)}, warning or None).  units: the source's
    (usd.SceneUnits); positions: (V, 3) float64 as baked."""
    import os

    ext = os.path.splitext(mesh_out)[1].lower()
    gltf = units.up_axis.upper() == "Y" and units.meters_per_unit == 1.0
    report: dict = {"up_axis": units.up_axis, "meters_per_unit": units.meters_per_unit}
    warning = None
    if ext == ".glb":
        report = {"up_axis": "Y", "meters_per_unit": 1.0}
        if not gltf:
            report["converted_from"] = {"up_axis": units.up_axis,
                                        "meters_per_unit": units.meters_per_unit}
            positions = to_gltf(positions, positions, units)[0]
    elif ext == ".obj":
        report["kept"] = "OBJ declares no units or up axis: the source's coordinates are kept"
        if not gltf:
            warning = (f"{os.path.basename(mesh_out)} keeps the source's coordinates "
                       f"({units.up_axis} up, {units.meters_per_unit:g} m per unit): OBJ "
                       "declares neither, so import it with that up axis and scale (a .glb "
                       "is converted to Y up in metres, a USD layer declares them)")
    offset = None if ext == ".obj" else placement(positions)
    if offset is not None:
        report["offset"] = [float(v) for v in offset]
    return report, warning


def object_names(paths: list[str]) -> dict[str, str]:
    """A name per prim path for the objects a UV mesh writes: the prim's
    own name where no other prim of `paths` has it, else its path without
    the leading "/" (two meshes named "geo" become "World/crate/geo" and
    "World/shelf/geo")."""
    names = [p.rsplit("/", 1)[-1] for p in paths]
    return {p: (n if names.count(n) == 1 else p.lstrip("/"))
            for p, n in zip(paths, names, strict=True)}


def object_arrays(positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray,
                  faces: np.ndarray, world: np.ndarray):
    """One object's UV mesh in its own space: (positions, normals, uvs,
    faces) of the faces given (F, 3) int64 into the whole UV mesh's (V, 3)
    float64 world positions and normals and (V, 2) uvs, its vertices
    compacted and taken back through the (4, 4) float64 world transform
    (column vectors): positions by its inverse, normals by its transpose
    (renormalized), the winding reversed back where it mirrors."""
    used, local = np.unique(faces, return_inverse=True)
    local = local.reshape(-1, 3).astype(np.int64)
    p, n = positions[used], normals[used]
    if not np.array_equal(world, np.eye(4)):
        inv = np.linalg.inv(world)
        p = p @ inv[:3, :3].T + inv[:3, 3]
        n = n @ world[:3, :3]
        length = np.linalg.norm(n, axis=1, keepdims=True)
        n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        if np.linalg.det(world[:3, :3]) < 0:
            local = local[:, ::-1]
    return p, n, uvs[used], local
