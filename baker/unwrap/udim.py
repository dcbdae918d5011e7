"""--udim: charts that do not fit one tile spill into UDIM tiles.

A UDIM tile number is 1001 + u_index + 10 * v_index (10 tiles per row); tile
k (0-based, in the order the packer fills them) lies at u in [k % 10, k % 10
+ 1), v in [k // 10, k // 10 + 1).  Each tile is its own texture
``<stem>.<tile>.<ext>`` (extra outputs ``<stem>_<name>.<tile>.<ext>``), and
the UV mesh names the pattern ``<stem>.<UDIM>.<ext>``, which Blender opens
as a tiled image.  The bake runs its per-tile pipeline once per tile over
that tile's faces, UVs shifted back into [0, 1] (baker/bake.py shade_tiles).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

import numpy as np

from ..errors import BakeInputError

FIRST_TILE = 1001
TILES_PER_ROW = 10
MAX_TILES = 100
PATTERN = "<UDIM>"


def tile_number(k: int) -> int:
    """UDIM number of the k-th tile (0-based)."""
    return FIRST_TILE + k % TILES_PER_ROW + TILES_PER_ROW * (k // TILES_PER_ROW)


def tile_offset(k: int) -> tuple[int, int]:
    """(u, v) of the k-th tile's lower-left corner in UV space."""
    return k % TILES_PER_ROW, k // TILES_PER_ROW


def tile_path(path: str, tile: int | str) -> str:
    """``<stem>.<tile><ext>`` for texture `path` (tile a number or PATTERN)."""
    stem, ext = os.path.splitext(path)
    return f"{stem}.{tile}{ext}"


def tile_pattern(path: str) -> str | None:
    """``<stem>.<UDIM><ext>`` for tile file ``<stem>.<tile><ext>`` (what
    tile_path made it from), or None if `path` names no tile."""
    rest, ext = os.path.splitext(path)
    stem, tile = os.path.splitext(rest)
    return tile_path(stem + ext, PATTERN) if re.fullmatch(r"\.\d{4}", tile) else None


def tile_sibling(path: str, suffix: str, ext: str | None = None) -> str:
    """The extra output `suffix` of tile file ``<stem>.<tile><ext>``:
    ``<stem>_<suffix>.<tile><ext>``, so each extra output is a tile set too."""
    rest, e = os.path.splitext(path)
    stem, tile = os.path.splitext(rest)
    return f"{stem}_{suffix}{tile}{ext or e}"


def tile_regex(pattern: str) -> re.Pattern:
    """A regex matching the files of `pattern` (a path holding PATTERN):
    PATTERN stands for any 4-digit tile number."""
    head, _, tail = pattern.partition(PATTERN)
    return re.compile(re.escape(head) + r"\d{4}" + re.escape(tail))


def check_tile_count(tiles: int, why: str) -> None:
    """Refuse (exit 2) more than MAX_TILES tiles, with the numbers."""
    if tiles > MAX_TILES:
        raise BakeInputError(f"--udim needs {tiles} tiles ({why}); at most {MAX_TILES}: "
                             "lower --texel-density or raise --resolution")


def check_area(area: float, density: float, width: int, height: int) -> None:
    """Refuse up front (before any charting) a density whose texels, every
    one covered, already fill more than MAX_TILES tiles."""
    tiles = math.ceil(density * density * area / (width * height))
    check_tile_count(tiles, f"{area:.4g} square units at {density:g} texels per unit with "
                     f"every texel of the {width}x{height} tiles covered")


def place_in_tiles(uvs: np.ndarray, vtile: np.ndarray) -> np.ndarray:
    """(N, 2) float64 UDIM UVs: `uvs` (N, 2) float64 in [0, 1) of each
    vertex's tile moved to that tile; vtile (N,) int64 tile index (0-based)."""
    off = np.stack([vtile % TILES_PER_ROW, vtile // TILES_PER_ROW], axis=1)
    return uvs + off


def face_tiles(uvs: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) int64 tile index (0-based) of each face, from its UV centroid;
    uvs (V, 2) float64 UDIM UVs, faces (F, 3) int64."""
    c = np.floor(uvs[faces].mean(axis=1)).astype(np.int64)
    return c[:, 0] + TILES_PER_ROW * c[:, 1]


@dataclass
class Tile:
    """One tile's part of the UV mesh, ready for the per-tile pipeline.

    index: 0-based; number: UDIM number; uvmesh: an unwrap.UVMesh of the
    tile's faces only (vertices compacted), UVs shifted into [0, 1];
    faces: (f,) int64 the tile's face indices in the whole mesh."""

    index: int
    number: int
    uvmesh: object
    faces: np.ndarray


def split_tiles(uvmesh) -> list[Tile]:
    """The tiles `uvmesh` (UDIM UVs) covers, in tile order; the mesh's own
    dataclass is copied so the per-tile pipeline sees an ordinary UV mesh."""
    import dataclasses

    ft = face_tiles(uvmesh.uvs, uvmesh.faces)
    out = []
    for k in np.unique(ft).tolist():
        fsel = np.flatnonzero(ft == k)
        verts, local = np.unique(uvmesh.faces[fsel], return_inverse=True)
        u0, v0 = tile_offset(k)
        sub = dataclasses.replace(
            uvmesh, positions=uvmesh.positions[verts], normals=uvmesh.normals[verts],
            uvs=np.clip(uvmesh.uvs[verts] - (u0, v0), 0.0, 1.0),
            faces=local.reshape(-1, 3).astype(np.int64), vmapping=uvmesh.vmapping[verts],
            report={})
        out.append(Tile(k, tile_number(k), sub, fsel))
    return out
