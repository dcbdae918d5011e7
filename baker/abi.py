"""The host <-> kernel contract: every constant both sides use, in one place.

Every program build gets :data:`BUILD_DEFINES` as ``-D`` options
(baker/device.py); the kernels keep no copies of their own and refuse to
build without them (``#error`` guards in kernels/baker.h and kernels/raster.cl).
The mode tables here are also the one list of valid ``--lighting`` and
``--aa`` names (baker/params.py validates against them).
"""

from __future__ import annotations

from .texel import SUBPIXEL

# --lighting name -> the kernels' LIGHTING code; the first is the default
LIGHTING_MODES = {"vertex": 1, "texel": 2, "none": 0}
# --aa name -> the kernels' AA_MODE code; the first is the default
AA_MODES = {"none": 0, "smooth": 1, "analytic": 2, "ssaa": 3, "adaptive": 4}
# the AA modes that take samples per axis (``ssaa:N``), and N when not given
AA_SAMPLED = ("ssaa", "adaptive")
AA_DEFAULT_SAMPLES = 4

# The per-triangle setup record (baker/shade.py triangle_setup), in units of
# `real`: (name, components).  Offsets follow from the order.
TRI_FIELDS = (
    ("Q0", 3),      # local modeling position at the anchor texel centre
    ("QI", 3),      # d position / d texel column (texel footprint edge)
    ("QJ", 3),      # d position / d texel row, +j = +v = up
    ("E0", 3),      # eye-space position at the anchor texel centre
    ("EI", 3),
    ("EJ", 3),
    ("B1", 3),      # b1 = c0 + c1*di + c2*dj
    ("B2", 3),      # b2 = c0 + c1*di + c2*dj
    ("EN", 9),      # eye-space vertex normals n0, n1, n2
    ("VI", 3),      # per-vertex light intensity (vertex lighting)
    ("ORIGIN", 3),  # pattern cell origin, added back for the position output
    ("MN", 9),      # modeling-space vertex normals n0, n1, n2
    ("P0", 3),      # pattern coordinates at the anchor texel centre, less a
    ("PI", 3),      # whole-period pattern origin; d/d texel column and row
    ("PJ", 3),      # (= Q0, QI, QJ when the pattern transform is the identity)
)
TRI_OFFSETS = {}
_offset = 0
for _name, _n in TRI_FIELDS:
    TRI_OFFSETS[_name] = _offset
    _offset += _n
TRI_STRIDE = _offset
del _name, _n, _offset


def _build_defines() -> dict[str, int]:
    d = {"SUBPIXEL": SUBPIXEL, "TRI_STRIDE": TRI_STRIDE}
    d.update({f"T_{k}": v for k, v in TRI_OFFSETS.items()})
    d.update({f"LIGHTING_{k.upper()}": v for k, v in LIGHTING_MODES.items()})
    d.update({f"AA_{k.upper()}": v for k, v in AA_MODES.items()})
    return d


BUILD_DEFINES = _build_defines()
