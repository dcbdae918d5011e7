"""--texel-density: the resolution that gives every chart T texels per
modeling unit.

The texture is square, its side a multiple of SIDE_STEP (4: block-compressed
formats need it), the smallest such side, found by a few packs, at which the
pack reaches at least T texels per unit.  The density reached is therefore
>= T, by at most about one step's worth (docs/unwrap.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import BakeInputError
from .charts import Charts
from .pack import Packed, pack_charts

SIDE_STEP = 4
MAX_SIDE = 32768
# Packs tried while searching for the side (each re-packs every chart).
DENSITY_PACKS = 8
# The covered fraction assumed for the first guess (the partitioned unwrap
# covers 50-60 % of the texture on meshes with few charts).
FIRST_GUESS_FILL = 0.5


def round_side(side: float) -> int:
    """`side` rounded up to a multiple of SIDE_STEP (at least SIDE_STEP)."""
    return max(SIDE_STEP, SIDE_STEP * math.ceil(side / SIDE_STEP - 1e-9))


def surface_area(positions: np.ndarray, faces: np.ndarray) -> float:
    """Total triangle area; positions (V, 3) float64, faces (F, 3) int64."""
    p = positions[faces]
    return float(0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]),
                                      axis=1).sum())


def check_side(side: float, density: float, why: str) -> None:
    """Refuse a side past MAX_SIDE (exit 2), with the numbers."""
    if side > MAX_SIDE:
        raise BakeInputError(
            f"--texel-density {density:g} needs {math.ceil(side)} texels a side ({why}); "
            f"at most {MAX_SIDE}: lower --texel-density")


def first_side(area: float, density: float) -> int:
    """The first guess of the side for `area` square units at `density`
    texels per unit; refuses a density that cannot fit even with every
    texel covered (before any charting)."""
    check_side(density * math.sqrt(area), density,
               f"{area:.4g} square units with every texel covered")
    return round_side(density * math.sqrt(area / FIRST_GUESS_FILL))


def pack_at_density(charts: Charts, density: float, margin: int, side: int,
                    timeout: float, xatlas: bool = True) -> tuple[int, Packed]:
    """The smallest side found (a multiple of SIDE_STEP, searched from
    `side`) whose pack reaches >= `density` texels per unit, and that pack.

    The pack's density grows about linearly with the side, so each try goes
    to side * density / reached, rounded up; a try that falls short grows by
    at least one step.  `xatlas`: whether xatlas' pack competes
    (``pack.pack_charts``).  Deterministic: the tries depend on the charts only."""
    best: tuple[int, Packed] | None = None
    short = 0  # the largest side known to fall short
    tries = 0
    # past DENSITY_PACKS tries only while nothing fits: each such try grows
    # the side, and check_side ends the search at MAX_SIDE
    while best is None or tries < DENSITY_PACKS:
        check_side(side, density, f"the {charts.n_charts} charts as packed")
        packed = pack_charts(charts, side, side, margin, timeout, xatlas=xatlas)
        tries += 1
        guess = round_side(side * density / max(packed.texels_per_unit, 1e-12))
        if packed.texels_per_unit >= density:
            best = (side, packed)
            side = max(short + SIDE_STEP, min(guess, side - SIDE_STEP))
        else:
            short = side
            side = max(guess, side + SIDE_STEP)
        if best is not None and (side >= best[0] or side <= short):
            break
    return best
