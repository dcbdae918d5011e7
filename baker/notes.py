"""The notes a bake prints besides its outputs: a pattern too fine for the
texture, and a texture mostly unlit.  Each asks the pattern (baker/patterns/)
what it needs to know of it, never a pattern's parameters."""

from __future__ import annotations

import numpy as np

from .params import BakeParams, default_modelview
from .pattern_coords import pattern_transform
from .patterns import pattern_of

# A feature of the pattern (the brick's row) spanning fewer texels than this
# cannot be seen in the texture: --aa none aliases it into noise, --aa
# analytic averages it into one colour (docs/performance.md measures a case).
MIN_ROW_TEXELS = 2.0


def too_fine_note(params: BakeParams, uvmesh) -> str | None:
    """The note for a pattern too fine for the texture to show, with the
    fixes, or None.  params: fitted (--bricks-across folded into the
    pattern scale); uvmesh: as baked (UDIM UVs in tile units).  The pattern
    says how small its features are (its ``feature_size``) and what to call
    them (its optional ``FEATURE`` and ``SIZE_FLAGS``)."""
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
    pattern = pattern_of(params)
    row = pattern.feature_size(params) / scale  # modeling units
    texels = density * row
    if texels >= MIN_ROW_TEXELS:
        return None
    feature = getattr(pattern, "FEATURE", "the pattern's finest feature")
    flags = ", ".join(("--pattern-scale", *getattr(pattern, "SIZE_FLAGS", ())))
    return (f"{feature} spans {texels:.2g} texels ({row:.3g} units at {density:.3g} texels "
            "per unit): too fine for the texture to show; --bricks-across N sizes the bricks "
            f"to the object (or {flags}), or raise --resolution")


def too_coarse_note(params: BakeParams, positions: np.ndarray) -> str | None:
    """The twin of too_fine_note: the note for a pattern whose cell (the
    pattern's optional ``cell_size``: a brick's length) is larger than the
    whole object, which then wears one blotch of brick or mortar, or None.
    params: fitted; positions: (V, 3) float64 of the baked mesh."""
    pattern = pattern_of(params)
    cell_size = getattr(pattern, "cell_size", None)
    if cell_size is None or len(positions) == 0:
        return None
    m = pattern_transform(params)
    mc = positions @ m[:3, :3].T  # pattern coordinates (the translation moves no extent)
    extent = float(np.max(mc.max(axis=0) - mc.min(axis=0)))
    cell = cell_size(params)
    if not extent > 0 or extent >= cell:
        return None
    feature = getattr(pattern, "CELL", "one cell of the pattern")
    flags = ", ".join(("--pattern-scale", *getattr(pattern, "SIZE_FLAGS", ())))
    return (f"{feature} ({cell:.3g} pattern units) is larger than the whole object "
            f"({extent:.3g} across): it wears one blotch of the pattern; --bricks-across N "
            f"sizes the bricks to the object (or {flags})")


# A closed object lit by the book's point light always has about half its
# surface facing away (a little over half of its covered texels: measured in
# docs/performance.md): the unlit note is for more than this.
UNLIT_SHARE = 0.6


class UnlitCount:
    """Counts covered texels that get no light at all, for one note when they
    are most of the texture (over UNLIT_SHARE): the book's light sits at eye
    (0, 0, 4), and on many real meshes most surfaces face away from it and
    come out black."""

    def __init__(self, params: BakeParams, positions: np.ndarray | None = None):
        """positions: (V, 3) float64 of the baked mesh, or None."""
        # black means "no light" only when no colour of the pattern is black
        self.active = (params.lighting != "none"
                       and pattern_of(params).albedo_range(params)[0] > 0)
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
