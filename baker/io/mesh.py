"""Mesh intake with trimesh: flatten scenes, triangulate, repair, normals.

The lighting must use the normals the file provides (they carry the artist's
hard and soft edges), so meshes are loaded with ``process=False``: trimesh
then keeps the file's vertex order, its UV/normal seams and the normals it
read, instead of merging vertices and recomputing normals.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import BakeInputError
from .usd import USD_EXTS, is_usd, pxr_modules, read_usd_scene

SUPPORTED = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf", *USD_EXTS)


@dataclass
class MeshData:
    """A triangle mesh in modeling coordinates.

    positions: (V, 3) float64 modeling coordinates
    faces:     (F, 3) int64 vertex indices, counter-clockwise
    normals:   (V, 3) float64 unit vertex normals (the file's, or computed)
    uvs:       (V, 2) float64 texture coordinates (OBJ convention, v up), or None
    """

    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None = None
    normals_from_file: bool = False
    warnings: list[str] = field(default_factory=list)
    dropped_degenerate: int = 0
    source: str = ""
    # a USD scene's: (V,) int64 the part (read_usd's index) of each vertex,
    # the scene's nodes (usd.SceneNode) and its default prim, so a UV mesh
    # can be written object by object (None, [] and "" for other inputs)
    vertex_parts: np.ndarray | None = None
    scene: list = field(default_factory=list)
    default_prim: str = ""

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])


def _scene_parts(loaded):
    """Yield (Trimesh, (4, 4) transform) for every mesh instance of a scene."""
    import trimesh

    if isinstance(loaded, trimesh.Scene):
        for node in loaded.graph.nodes_geometry:
            transform, geom_name = loaded.graph[node]
            geom = loaded.geometry.get(geom_name)
            if isinstance(geom, trimesh.Trimesh):
                yield geom, np.asarray(transform, dtype=np.float64)
    elif isinstance(loaded, trimesh.Trimesh):
        yield loaded, np.eye(4)


GLTF_EXTS = (".glb", ".gltf")
FLAT_NOTE = ("the glTF file has primitives without normals; gave them flat (per-face) "
             "normals, as glTF 2.0 specifies")


def _part_arrays(geom, transform, flat: bool = False):
    """Arrays of one trimesh instance: positions, faces, normals (or None), uvs
    (or None), placed by its transform.  With `flat` (glTF: "when normals are
    not specified, client implementations MUST calculate flat normals") a part
    without normals gets its faces' normals, each face on its own vertices
    (merge_duplicates joins those of coplanar neighbours again)."""
    positions = np.asarray(geom.vertices, dtype=np.float64)
    faces = np.asarray(geom.faces, dtype=np.int64).reshape(-1, 3)
    normals = None
    # trimesh keeps the file's normals in its cache when process=False; asking
    # for geom.vertex_normals otherwise would silently compute smooth ones.
    if "vertex_normals" in geom._cache:
        n = np.asarray(geom._cache["vertex_normals"], dtype=np.float64)
        if n.shape == positions.shape:
            normals = n
    uvs = None
    visual = getattr(geom, "visual", None)
    uv = getattr(visual, "uv", None) if visual is not None else None
    if uv is not None:
        uv = np.asarray(uv, dtype=np.float64)
        if uv.shape == (positions.shape[0], 2):
            uvs = uv
    if flat and normals is None:
        positions, faces, normals, uvs = flat_normals(positions, faces, uvs)
    return _placed(positions, faces, normals, uvs, transform)


def flat_normals(positions: np.ndarray, faces: np.ndarray, uvs: np.ndarray | None):
    """(positions, faces, normals, uvs) with every face on its own three
    vertices, each carrying the face's unit normal (0 for a zero-area face,
    which build_mesh drops).  positions (V, 3) float64, faces (F, 3) int64,
    uvs (V, 2) float64 or None."""
    tri = positions[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    corners = faces.reshape(-1)
    return (positions[corners], np.arange(corners.size, dtype=np.int64).reshape(-1, 3),
            np.repeat(n, 3, axis=0), None if uvs is None else uvs[corners])


def _placed(positions: np.ndarray, faces: np.ndarray, normals: np.ndarray | None,
            uvs: np.ndarray | None, transform: np.ndarray):
    """The part's arrays in scene coordinates: positions (V, 3) and normals
    (V, 3) float64 through the (4, 4) float64 transform (column vectors),
    faces (F, 3) int64 reversed where it mirrors, so they stay counter-clockwise."""
    if not np.allclose(transform, np.eye(4)):
        positions = positions @ transform[:3, :3].T + transform[:3, 3]
        if normals is not None:
            normals = normals @ np.linalg.inv(transform[:3, :3])  # inverse transpose
        if np.linalg.det(transform[:3, :3]) < 0:
            faces = faces[:, ::-1]
    return positions, faces, normals, uvs


def check_mesh_path(path: str | os.PathLike) -> str:
    """The path as a str, if it names a readable, non-empty file of a
    supported format; else BakeInputError saying which of those it is not.
    (Checked before the geometry cache is consulted, so a bad input fails
    the same way with a warm cache as without.)"""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise BakeInputError(f"mesh file not found: {path}")
    if os.path.isdir(path):
        raise BakeInputError(f"mesh path is a directory, not a file: {path}")
    ext = os.path.splitext(path)[1].lower()
    if ext not in SUPPORTED:
        raise BakeInputError(
            f"unsupported mesh format {ext or '(no extension)'!r} for {path}: "
            f"use one of {', '.join(SUPPORTED)}"
        )
    if not os.access(path, os.R_OK):
        raise BakeInputError(f"mesh file is not readable: {path}")
    if os.path.getsize(path) == 0:
        raise BakeInputError(f"mesh file is empty: {path}")
    if is_usd(path):
        pxr_modules(f"reading {path}")  # usd-core is optional: say so before any work
    return path


# an OBJ face line naming fewer than three vertices (trimesh drops it silently)
_SHORT_FACE = re.compile(rb"[ \t]*f(?:[ \t]+\S+){0,2}[ \t]*")


def _check_obj_end(path: str) -> None:
    """Refuse an OBJ whose last line is a face naming fewer than three
    vertices: the file was cut off mid-face (a copy or an export that did not
    finish), and whatever followed is lost."""
    with open(path, "rb") as fh:
        fh.seek(0, os.SEEK_END)
        fh.seek(max(0, fh.tell() - 4096))
        tail = fh.read()
    last = tail.rstrip().rsplit(b"\n", 1)[-1].strip()
    if _SHORT_FACE.fullmatch(last):
        raise BakeInputError(
            f"cannot read mesh {path}: the file is cut off mid-face (its last line "
            f"{last.decode('utf-8', 'replace')[:40]!r} names fewer than 3 vertices); "
            "re-export or copy it again")


def _obj_face_note(path: str, loaded) -> list[str]:
    """A note when the OBJ's face lines outnumber the triangles read: lines
    naming fewer than three vertices, which the reader skips."""
    with open(path, "rb") as fh:
        data = fh.read()
    lines = data.count(b"\nf ") + data.count(b"\nf\t") + data.startswith((b"f ", b"f\t"))
    geoms = loaded.geometry.values() if hasattr(loaded, "geometry") else [loaded]
    triangles = sum(len(getattr(g, "faces", ())) for g in geoms)
    if triangles >= lines:
        return []
    return [f"{lines - triangles} face line(s) of {os.path.basename(path)} name fewer than "
            "3 vertices and were skipped: the mesh is baked without them"]


STL_HEADER, STL_FACET = 84, 50  # a binary STL: 80 bytes, a uint32 count, 50 a triangle


def _check_binary_stl(path: str) -> None:
    """Refuse a binary STL whose size disagrees with its triangle count (cut
    short, or padded) with the numbers; trimesh would read it as ASCII STL
    and report what that attempt met instead.  An ASCII STL ("solid ...")
    passes: its reader judges it."""
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        head = fh.read(STL_HEADER)
    if len(head) == STL_HEADER:
        count = int.from_bytes(head[80:84], "little")
        if size == STL_HEADER + STL_FACET * count:
            return
    if head.lstrip()[:5].lower() == b"solid":
        return
    if len(head) < STL_HEADER:
        raise BakeInputError(
            f"cannot read mesh {path}: {size} bytes, too short for a binary STL (an "
            f"{STL_HEADER}-byte header with the triangle count) and not ASCII STL; re-export it")
    whole = (size - STL_HEADER) // STL_FACET
    raise BakeInputError(
        f"cannot read mesh {path}: a binary STL cut short or padded: its header says {count:,} "
        f"triangles ({STL_HEADER + STL_FACET * count:,} bytes), the file has {size:,} bytes "
        f"({whole:,} whole triangles); re-export it")


def load_mesh(path: str | os.PathLike) -> MeshData:
    """Load a mesh file into a :class:`MeshData`; raises BakeInputError."""
    path = check_mesh_path(path)
    if is_usd(path):
        parts, scene, default = read_usd_scene(path)
        md = mesh_from_parts([_placed(*part) for part in parts], source=path,
                             what="visible Mesh prims with faces", track_parts=True)
        md.scene, md.default_prim = scene, default
        return md
    ext = os.path.splitext(path)[1].lower()
    if ext == ".stl":
        _check_binary_stl(path)
    if ext == ".obj":
        _check_obj_end(path)
    plain = _read_plain(path, ext)
    if plain is not None:
        return build_mesh(*plain, source=path)
    import trimesh

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(path, process=False)
    except BakeInputError:
        raise
    except IndexError:  # what trimesh raises for a face naming a missing vertex
        raise BakeInputError(
            f"cannot read mesh {path}: the file is corrupt, truncated or not "
            f"{ext[1:].upper()} (a face refers to a vertex the file does not have); re-export it"
        ) from None
    except Exception as exc:  # trimesh raises many kinds on garbage input
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else "unreadable"
        # a reader's missing optional module says nothing about the file
        why = "" if isinstance(exc, ImportError) else f" ({msg[:160]})"
        raise BakeInputError(
            f"cannot read mesh {path}: the file is corrupt, truncated or not {ext[1:].upper()}"
            f"{why}; re-export it"
        ) from None
    md = mesh_from_trimesh(loaded, source=path, flat=ext in GLTF_EXTS)
    if ext == ".obj":
        md.warnings[:0] = _obj_face_note(path, loaded)
    return md


def _read_plain(path: str, ext: str) -> tuple | None:
    """(positions, faces, normals or None, uvs or None) of a plain OBJ, a
    binary PLY or a binary STL, read without trimesh (baker/io/plain.py:
    the same arrays, in a fraction of the time, and no trimesh import); None
    for every other file."""
    from .plain import read_plain_obj, read_plain_ply, read_plain_stl

    try:
        if ext == ".obj":
            return read_plain_obj(path)
        if ext == ".ply":
            arrays = read_plain_ply(path)
            return None if arrays is None else (*arrays, None)
        if ext == ".stl":
            arrays = read_plain_stl(path)
            return None if arrays is None else (*arrays, None, None)
    except (OSError, ValueError, MemoryError):
        return None  # trimesh reads it again and says what is wrong
    return None


def mesh_from_trimesh(loaded, source: str = "<mesh>", flat: bool = False) -> MeshData:
    """Flatten a trimesh Trimesh or Scene into a validated :class:`MeshData`;
    `flat`: parts without normals get flat ones (glTF's rule), else the mesh
    gets smooth normals when a part lacks them."""
    import trimesh

    parts = list(_scene_parts(loaded))
    if not parts:
        if isinstance(loaded, trimesh.Scene) and not loaded.geometry:
            raise BakeInputError(
                f"{source} holds no mesh data (empty, garbage or an unsupported variant of "
                "the format): export it again with triangles"
            )
        raise BakeInputError(
            f"{source} holds no triangles (only points or lines): a bake needs faces"
        )
    md = mesh_from_parts([_part_arrays(g, t, flat) for g, t in parts], source=source)
    if flat and any("vertex_normals" not in g._cache for g, _ in parts):
        md.warnings.append(FLAT_NOTE)
    return md


def mesh_from_parts(arrays: list[tuple], source: str = "<mesh>",
                    what: str = "triangles (only points or lines)",
                    track_parts: bool = False) -> MeshData:
    """One validated :class:`MeshData` from a scene's parts, each (positions
    (V, 3) float64, faces (F, 3) int64, normals (V, 3) float64 or None, uvs
    (V, 2) float64 or None) in scene coordinates.  Normals and UVs are kept
    only if every part has them; `what` says what a scene without faces lacks.
    `track_parts`: MeshData.vertex_parts holds each vertex's part (its index
    in `arrays`), and vertices of different parts are never merged."""
    ids = [k for k, a in enumerate(arrays) if a[1].shape[0] > 0]
    arrays = [arrays[k] for k in ids]
    if not arrays:
        raise BakeInputError(f"{source} holds no {what}: a bake needs faces")
    positions, faces, normals, uvs = [], [], [], []
    offset = 0
    all_normals = all(a[2] is not None for a in arrays)
    all_uvs = all(a[3] is not None for a in arrays)
    parts = (np.concatenate([np.full(a[0].shape[0], k, np.int64)
                             for k, a in zip(ids, arrays, strict=True)])
             if track_parts else None)
    for p, f, n, uv in arrays:
        positions.append(p)
        faces.append(f + offset)
        offset += p.shape[0]
        normals.append(n if all_normals else None)
        uvs.append(uv if all_uvs else None)
    return build_mesh(
        np.concatenate(positions),
        np.concatenate(faces),
        np.concatenate(normals) if all_normals else None,
        np.concatenate(uvs) if all_uvs else None,
        source=source, vertex_parts=parts,
    )


def build_mesh(
    positions: np.ndarray,
    faces: np.ndarray,
    normals: np.ndarray | None = None,
    uvs: np.ndarray | None = None,
    source: str = "<mesh>",
    vertex_parts: np.ndarray | None = None,
) -> MeshData:
    """Validate and repair raw arrays into a :class:`MeshData`.

    positions (V, 3), faces (F, 3) int, normals (V, 3) or None, uvs (V, 2) or None.
    Non-finite positions and out-of-range indices are errors; zero-area faces
    are dropped (counted in ``dropped_degenerate``); missing or unusable normals
    are computed (area-weighted, smooth across vertices that share a position).
    """
    notes: list[str] = []
    positions, faces = _checked_arrays(positions, faces, source)
    had_normals = normals is not None
    if normals is not None and np.shape(normals) != positions.shape:
        notes.append("the file's normals do not match its vertices; computed smooth normals")
        normals = None
    if uvs is not None and np.shape(uvs) != (positions.shape[0], 2):
        notes.append("the file's UVs do not match its vertices; ignoring them")
        uvs = None
    positions, faces, normals, uvs, merged, vertex_parts = merge_parted(
        positions, faces, normals, uvs, vertex_parts)
    if merged:
        notes.append(f"merged {merged} duplicate vertices (same position, normal and UV)")
    faces, duplicates = drop_duplicate_faces(faces)
    if duplicates:
        notes.append(f"dropped {duplicates} exact duplicate triangles (the same vertices and "
                     "winding as an earlier one; Blender drops them on import too)")
    faces, cross, dropped = _drop_degenerate(positions, faces, source)
    if dropped:
        notes.append(f"dropped {dropped} degenerate (zero-area) triangles")
    normals, from_file = _usable_normals(positions, faces, cross, normals, notes)
    if normals is None:
        if not had_normals:
            notes.append("the mesh has no normals; computed smooth (area-weighted) normals")
        normals = smooth_normals(positions, faces, cross)
    if uvs is not None:
        uvs = np.asarray(uvs, dtype=np.float64)
        if (uvs.shape != (positions.shape[0], 2)
                or not np.all(np.isfinite(uvs[used_vertices(faces, positions.shape[0])]))):
            notes.append("the file's UVs are unusable (non-finite); ignoring them")
            uvs = None
    return MeshData(positions=positions, faces=faces, normals=normals, uvs=uvs,
                    normals_from_file=from_file, warnings=notes, dropped_degenerate=dropped,
                    source=source, vertex_parts=vertex_parts)


def _checked_arrays(positions, faces, source: str) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float64 positions and (F, 3) int64 faces, or BakeInputError for
    missing data, non-integer or out-of-range indices, non-finite used vertices."""
    positions = np.asarray(positions, dtype=np.float64)
    faces = np.asarray(faces)
    if positions.ndim != 2 or positions.shape[1] != 3 or positions.shape[0] == 0:
        raise BakeInputError(f"{source} has no vertices")
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.shape[0] == 0:
        raise BakeInputError(f"{source} has no triangles: a bake needs faces")
    if not np.issubdtype(faces.dtype, np.integer):
        raise BakeInputError(f"{source}: face indices are not integers")
    faces = faces.astype(np.int64)
    if faces.min() < 0 or faces.max() >= positions.shape[0]:
        raise BakeInputError(
            f"{source}: face indices out of range (0..{positions.shape[0] - 1}): "
            "the file is corrupt; re-export it"
        )
    used = used_vertices(faces, positions.shape[0])
    if not np.all(np.isfinite(positions[used])):
        bad = int((~np.isfinite(positions[used]).all(axis=1)).sum())
        raise BakeInputError(
            f"{source}: {bad} vertices have NaN or infinite coordinates; fix or remove them"
        )
    return positions, faces


def _drop_degenerate(positions: np.ndarray, faces: np.ndarray, source: str):
    """Faces without zero-area ones, their (F', 3) float64 edge cross products
    (twice the area-weighted normals), and how many were dropped."""
    tri = positions[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    scale = max(float(np.abs(positions).max()), 1e-300)  # (only used vertices remain)
    # zero area up to rounding of the coordinates (relative to the mesh's extent)
    degenerate = ~(area2 > (scale * 1e-15) ** 2 * 4) | (faces[:, 0] == faces[:, 1])
    degenerate |= (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    dropped = int(degenerate.sum())
    if dropped == faces.shape[0]:
        raise BakeInputError(f"{source}: every face is degenerate (zero area): nothing to bake")
    if dropped:
        return faces[~degenerate], cross[~degenerate], dropped
    return faces, cross, 0


def _usable_normals(positions, faces, cross, normals, notes: list[str]):
    """The file's normals unit length, bad ones replaced by smooth normals;
    (None, False) when none is usable. Returns (normals or None, from_file)."""
    if normals is None:
        return None, False
    normals = np.asarray(normals, dtype=np.float64)
    length = np.linalg.norm(normals, axis=1)
    bad = ~np.isfinite(length) | (length < 1e-12)
    bad_used = np.zeros(positions.shape[0], bool)
    bad_used[faces.reshape(-1)] = True
    bad &= bad_used
    if bad.all():
        notes.append("the file's normals are all zero or invalid; computed smooth normals")
        return None, False
    with np.errstate(invalid="ignore", divide="ignore"):
        normals = normals / length[:, None]
    if bad.any():
        smooth = smooth_normals(positions, faces, cross)
        normals[bad] = smooth[bad]
        notes.append(f"{int(bad.sum())} zero or non-finite normals replaced by smooth normals")
    normals[~np.isfinite(normals).all(axis=1)] = (0.0, 0.0, 1.0)
    return normals, True


def drop_duplicate_faces(faces: np.ndarray) -> tuple[np.ndarray, int]:
    """Faces (F, 3) int64 without exact repeats (the same vertices in the same
    cyclic order, i.e. the same triangle with the same winding) of an earlier
    face, first occurrences kept in file order; and how many were dropped.
    A reversed copy is a back face of a double-sided model and is kept."""
    start = np.argmin(faces, axis=1)
    key = np.take_along_axis(faces, (start[:, None] + np.arange(3)) % 3, axis=1)
    first = _first_of_rows(key)
    if first.size == faces.shape[0]:
        return faces, 0
    return faces[np.sort(first)], int(faces.shape[0] - first.size)


def merge_duplicates(positions, faces, normals=None, uvs=None):
    """Merge vertices that are exact duplicates (same position, and the same
    normal and UV where those exist) and drop vertices no face uses.

    Returns (positions, faces, normals, uvs, merged) where merged counts the
    duplicates removed.  Vertices that share a position but differ in normal
    or UV are seams and stay split."""
    return merge_parted(positions, faces, normals, uvs)[:5]


def merge_parted(positions, faces, normals=None, uvs=None, parts=None):
    """merge_duplicates, vertices of different `parts` ((V,) int64 or None)
    never merged; returns its five values and the parts of the vertices kept."""
    used = used_vertices(faces, positions.shape[0])
    cols = [positions[used]]
    if normals is not None:
        cols.append(np.asarray(normals, np.float64)[used])
    if uvs is not None:
        cols.append(np.asarray(uvs, np.float64)[used])
    if parts is not None:
        cols.append(np.asarray(parts, np.float64)[used, None])
    key = np.concatenate(cols, axis=1)
    # NaN never equals NaN: give non-finite attributes one canonical value
    key = np.where(np.isfinite(key), key, np.inf)
    first, inverse = _groups_of_rows(key)
    merged = int(used.size - first.size)
    if merged == 0 and used.size == positions.shape[0]:
        return positions, faces, normals, uvs, 0, parts
    keep = used[np.sort(first)]  # representatives in file order
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    remap = np.full(positions.shape[0], -1, np.int64)
    remap[used] = rank[inverse.reshape(-1)]
    faces = remap[faces]
    positions = positions[keep]
    normals = None if normals is None else np.asarray(normals, np.float64)[keep]
    uvs = None if uvs is None else np.asarray(uvs, np.float64)[keep]
    parts = None if parts is None else np.asarray(parts, np.int64)[keep]
    return positions, faces, normals, uvs, merged, parts


def smooth_normals(
    positions: np.ndarray, faces: np.ndarray, face_cross: np.ndarray | None = None
) -> np.ndarray:
    """(V, 3) float64 area-weighted vertex normals, smooth across vertices that
    share a position (so UV seams do not become lighting seams)."""
    if face_cross is None:
        tri = positions[faces]
        face_cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    # weld by exact position so split vertices (UV seams) share one normal
    weld = _groups_of_rows(positions)[1]
    # one bincount per axis over the corners in the order np.add.at took
    # them (corner 0 of every face, then 1, then 2): the same sums, bit for bit
    corners = weld[faces.T.reshape(-1)]
    groups = int(weld.max()) + 1
    acc = np.stack([np.bincount(corners, np.tile(face_cross[:, k], 3), groups)
                    for k in range(3)], axis=1)
    n = acc[weld]
    length = np.linalg.norm(n, axis=1)
    out = np.zeros_like(n)
    ok = length > 0
    out[ok] = n[ok] / length[ok, None]
    out[~ok] = (0.0, 0.0, 1.0)  # isolated vertex: any unit vector, never NaN
    return out


def used_vertices(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(U,) int64 the vertices some face uses, ascending: np.unique(faces)
    for indices in 0 .. n_vertices - 1, by a mask instead of a sort."""
    mask = np.zeros(n_vertices, bool)
    mask[faces.reshape(-1)] = True
    return np.flatnonzero(mask)


def _first_of_rows(key: np.ndarray) -> np.ndarray:
    """np.unique(key, axis=0, return_index=True)[1] of (N, 3) int64 rows of
    non-negative indices: each distinct row's first index, in the rows'
    lexicographic order.  Rows whose entries fit in 21 bits are packed into
    one int64 (the same order), a sort of N numbers instead of N rows."""
    if key.shape[0] and key.min() >= 0 and key.max() < (1 << 21):
        code = (key[:, 0] << 42) | (key[:, 1] << 21) | key[:, 2]
        return np.unique(code, return_index=True)[1]
    return np.unique(key, axis=0, return_index=True)[1]


def _groups_of_rows(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first, inverse) of np.unique(key, axis=0, return_index=True,
    return_inverse=True) up to the numbering of the groups: the same rows
    grouped together (float equality, so -0.0 is 0.0), numbered in the order
    of their first rows, `first` (ascending) the index of each group's first
    row.  key: (N, K) float64.

    Rows are hashed to one uint64 each; distinct hashes are distinct rows,
    so when every hash is distinct (the usual case) no row repeats, and a
    grouping by hash is checked row by row before it is trusted.  Anything
    else (NaN, a collision) takes np.unique's sort of the rows."""
    n = key.shape[0]
    if n == 0 or not np.isfinite(key).all():
        return _unique_rows(key)
    bits = np.ascontiguousarray(key + 0.0).view(np.uint64)  # + 0.0: -0.0 -> 0.0
    h = np.zeros(n, np.uint64)
    for k in range(bits.shape[1]):
        h = (h ^ bits[:, k]) * np.uint64(0x9E3779B97F4A7C15)
        h ^= h >> np.uint64(29)
    order = np.argsort(h, kind="stable")
    hs = h[order]
    if not (hs[1:] == hs[:-1]).any():
        return np.arange(n), np.arange(n)
    start = np.concatenate([[True], hs[1:] != hs[:-1]])
    label = np.empty(n, np.int64)
    label[order] = np.cumsum(start) - 1
    first = order[start]  # (stable: the first row of each hash)
    if not (key[first[label]] == key).all():
        return _unique_rows(key)  # a hash collision
    return _by_first(first, label)


def _unique_rows(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return _by_first(first, inverse.reshape(-1))


def _by_first(first: np.ndarray, label: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Groups renumbered in the order of their first rows: (first ascending,
    each row's new group number)."""
    rank = np.empty(first.size, np.int64)
    by_first = np.argsort(first, kind="stable")
    rank[by_first] = np.arange(first.size)
    return first[by_first], rank[label]
