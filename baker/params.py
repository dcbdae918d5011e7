"""Bake parameters: one dataclass, parsed and validated once.

Defaults are the book's application values (OpenGL Shading Language §7.11);
see SPEC §2.  Every public entry point (CLI, ``baker.bake``, batch manifests)
goes through :func:`make_params`, so validation lives here only.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import BakeInputError

LIGHTING_MODES = ("vertex", "texel", "none")
UV_MODES = ("auto", "keep", "unwrap")
OUTPUTS = ("color", "mask", "light", "position", "normal")
# extra outputs with one channel per texel; the others have three (X, Y, Z)
SCALAR_OUTPUTS = ("mask", "light")
PRECISIONS = ("fp32", "fp64")
AA_MODES = ("none", "smooth", "analytic", "ssaa", "adaptive")  # parsed in parse_aa

# Bakes stream in row bands, so memory stays bounded at any size; beyond
# 32768^2 (1 G texels: hours on a CPU, and xatlas packs into a bitmap of that
# size) a bake is refused up front rather than left to fail half way.
MAX_TEXELS = 32768 * 32768
MAX_SIDE = 32768
# BrickSize bounds: beyond them position / BrickSize over- or underflows
# long before the pattern could mean anything (docs/numerical.md)
MIN_BRICK, MAX_BRICK = 1e-9, 1e9


def default_modelview() -> tuple[float, ...]:
    """translate(0, 0, -5), row-major."""
    return (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -5.0, 0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class BakeParams:
    """Everything that decides a bake's pixels (and a few output choices).

    Colours are display values (the book's framebuffer values); positions and
    sizes are in modeling units; ``light_position`` is in eye coordinates.
    """

    width: int = 1024
    height: int = 1024
    margin: int = 8
    lighting: str = "vertex"
    aa: str = "none"
    aa_samples: int = 1
    brick_color: tuple[float, float, float] = (1.0, 0.3, 0.2)
    mortar_color: tuple[float, float, float] = (0.85, 0.86, 0.84)
    brick_size: tuple[float, float] = (0.30, 0.15)
    brick_pct: tuple[float, float] = (0.90, 0.85)
    light_position: tuple[float, float, float] = (0.0, 0.0, 4.0)
    modelview: tuple[float, ...] = field(default_factory=default_modelview)
    specular: float = 0.3
    shininess: float = 16.0
    uv: str = "auto"
    outputs: tuple[str, ...] = ("color",)
    precision: str = "fp32"
    device: str | None = None
    # output encoding
    half: bool = True
    png16: bool = False
    alpha: bool = False
    raw: bool = False
    unwrap_timeout: float = 300.0

    @property
    def modelview_matrix(self) -> np.ndarray:
        """(4, 4) float64 model -> eye matrix."""
        return np.asarray(self.modelview, dtype=np.float64).reshape(4, 4)

    @property
    def normal_matrix(self) -> np.ndarray:
        """(3, 3) float64 inverse transpose of the modelview's upper 3x3."""
        return np.linalg.inv(self.modelview_matrix[:3, :3]).T

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (for EXR headers and --json)."""
        d = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def shading_key(self) -> dict[str, Any]:
        """The fields that change pixels (cache / batch keys)."""
        d = self.as_dict()
        d.pop("device", None)
        d.pop("unwrap_timeout", None)
        return d


def _floats(name: str, value: Any, n: int | None) -> tuple[float, ...]:
    if isinstance(value, str):
        parts = [p for p in value.replace(" ", ",").split(",") if p != ""]
    elif isinstance(value, int | float | np.floating | np.integer):
        parts = [value]
    else:
        try:
            parts = list(value)
        except TypeError:
            raise BakeInputError(f"{name} must be {n} numbers, got {value!r}") from None
    try:
        out = tuple(float(p) for p in parts)
    except (TypeError, ValueError):
        raise BakeInputError(
            f"{name} must be {n or 'some'} numbers separated by commas, got {value!r}"
        ) from None
    if n is not None and len(out) != n:
        raise BakeInputError(f"{name} must be {n} numbers separated by commas, got {len(out)}")
    if not all(math.isfinite(x) for x in out):
        raise BakeInputError(f"{name} must be finite numbers, got {value!r}")
    return out


def _choice(label: str, value: Any, allowed: tuple[str, ...]) -> str:
    """One of `allowed` (case-insensitive), else BakeInputError naming them."""
    text = str(value).lower()
    if text not in allowed:
        raise BakeInputError(f"unknown {label} {text!r}: use {', '.join(allowed)}")
    return text


def parse_resolution(value: Any) -> tuple[int, int]:
    """'N' or 'WxH' (or an int, or a pair) -> (W, H)."""
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        w = h = int(value)
    elif isinstance(value, tuple | list) and len(value) == 2:
        w, h = value
    else:
        text = str(value).strip().lower()
        try:
            if "x" in text:
                ws, hs = text.split("x", 1)
                w, h = int(ws), int(hs)
            else:
                w = h = int(text)
        except ValueError:
            raise BakeInputError(
                f"resolution must be N or WxH with whole numbers, e.g. 1024 or 2048x1024; "
                f"got {value!r}"
            ) from None
    try:
        w, h = int(w), int(h)
    except (TypeError, ValueError):
        raise BakeInputError(f"resolution must be whole numbers, got {value!r}") from None
    if w < 1 or h < 1:
        raise BakeInputError(f"resolution must be at least 1x1, got {w}x{h}")
    if w > MAX_SIDE or h > MAX_SIDE or w * h > MAX_TEXELS:
        raise BakeInputError(
            f"resolution {w}x{h} is too large: at most {MAX_SIDE} texels a side "
            f"and {MAX_TEXELS} texels in all"
        )
    return w, h


def parse_aa(value: str) -> tuple[str, int]:
    """'none' | 'smooth' | 'analytic' | 'ssaa:N' | 'adaptive:N' -> (mode, N)."""
    text = str(value).strip().lower()
    mode, _, n = text.partition(":")
    if mode in ("ssaa", "adaptive"):
        try:
            samples = int(n) if n else 4
        except ValueError:
            raise BakeInputError(f"--aa {mode}:N needs a whole number N, got {value!r}") from None
        if not 1 <= samples <= 64:
            raise BakeInputError(f"--aa {mode}:N needs 1 <= N <= 64, got {samples}")
        return mode, samples
    if n:
        raise BakeInputError(f"--aa {mode} takes no ':N', got {value!r}")
    if mode in ("none", "smooth", "analytic"):
        return mode, 1
    raise BakeInputError(
        f"unknown --aa {value!r}: use none, smooth, analytic, ssaa:N or adaptive:N"
    )


def make_params(**kwargs: Any) -> BakeParams:
    """Validate loose keyword values (strings from the CLI or a manifest, or
    Python values) into a :class:`BakeParams`.  Raises BakeInputError."""
    fields = {f.name for f in dataclasses.fields(BakeParams)}
    fields |= {"resolution", "float", "mesh_out"}
    unknown = set(kwargs) - fields
    if unknown:
        raise BakeInputError(f"unknown bake parameter(s): {', '.join(sorted(unknown))}")
    kw = {k: v for k, v in kwargs.items() if v is not None}
    out: dict[str, Any] = {}
    if "resolution" in kw:
        out["width"], out["height"] = parse_resolution(kw.pop("resolution"))
    for side in ("width", "height"):
        if side in kw:
            out[side] = parse_resolution(kw.pop(side))[0]
    if "margin" in kw:
        try:
            margin = int(kw.pop("margin"))
        except (TypeError, ValueError):
            raise BakeInputError("margin must be a whole number of texels") from None
        if not 0 <= margin <= 4096:
            raise BakeInputError(f"margin must be between 0 and 4096 texels, got {margin}")
        out["margin"] = margin
    if "lighting" in kw:
        out["lighting"] = _choice("lighting", kw.pop("lighting"), LIGHTING_MODES)
    if "aa" in kw:
        out["aa"], out["aa_samples"] = parse_aa(kw.pop("aa"))
        kw.pop("aa_samples", None)
    for name in ("brick_color", "mortar_color"):
        if name in kw:
            out[name] = _floats(name.replace("_", "-"), kw.pop(name), 3)
    for name in ("brick_size", "brick_pct"):
        if name in kw:
            out[name] = _floats(name.replace("_", "-"), kw.pop(name), 2)
    if "light_position" in kw:
        out["light_position"] = _floats("light-position", kw.pop("light_position"), 3)
    if "modelview" in kw:
        mv = kw.pop("modelview")
        if isinstance(mv, np.ndarray):
            mv = mv.reshape(-1).tolist()
        out["modelview"] = _floats("modelview", mv, 16)
    for name in ("specular", "shininess", "unwrap_timeout"):
        if name in kw:
            out[name] = _floats(name, kw.pop(name), 1)[0]
    if "uv" in kw:
        out["uv"] = _choice("--uv", kw.pop("uv"), UV_MODES)
    if "outputs" in kw:
        outs = kw.pop("outputs")
        if isinstance(outs, str):
            outs = [o.strip().lower() for o in outs.split(",") if o.strip()]
        outs = list(dict.fromkeys(outs))
        bad = [o for o in outs if o not in OUTPUTS]
        if bad:
            raise BakeInputError(
                f"unknown output(s) {', '.join(bad)}: choose from {', '.join(OUTPUTS)}"
            )
        if "color" not in outs:
            outs.insert(0, "color")
        out["outputs"] = tuple(outs)
    if "precision" in kw:
        out["precision"] = _choice("--precision", kw.pop("precision"), PRECISIONS)
    if "float" in kw:
        out["half"] = not bool(kw.pop("float"))
    kw.pop("mesh_out", None)
    for name in ("half", "png16", "alpha", "raw"):
        if name in kw:
            out[name] = bool(kw.pop(name))
    if "device" in kw:
        out["device"] = str(kw.pop("device"))
    if kw:  # width/height handled above; anything left is a programming error
        raise BakeInputError(f"unknown bake parameter(s): {', '.join(sorted(kw))}")
    params = BakeParams(**out)
    validate(params)
    return params


def validate(p: BakeParams) -> None:
    """Checks that need several fields, or that make_params cannot skip."""
    for name in ("brick_color", "mortar_color"):
        c = getattr(p, name)
        if len(c) != 3 or not all(math.isfinite(x) for x in c):
            raise BakeInputError(f"{name.replace('_', '-')} must be three finite numbers")
        if any(x < 0 for x in c):
            raise BakeInputError(f"{name.replace('_', '-')} must not be negative, got {c}")
    if any(not (s > 0) for s in p.brick_size):
        raise BakeInputError(f"brick-size must be two numbers > 0, got {p.brick_size}")
    if any(not (MIN_BRICK <= s <= MAX_BRICK) for s in p.brick_size):
        raise BakeInputError(
            f"brick-size must be between {MIN_BRICK:g} and {MAX_BRICK:g} modeling units, "
            f"got {p.brick_size}"
        )
    if any(not (0.0 <= s <= 1.0) for s in p.brick_pct):
        raise BakeInputError(f"brick-pct must be two fractions in [0, 1], got {p.brick_pct}")
    if not 0.0 <= p.specular <= 1.0:
        raise BakeInputError(f"specular must be in [0, 1], got {p.specular}")
    if not 0.0 <= p.shininess <= 4096:
        raise BakeInputError(f"shininess must be in [0, 4096], got {p.shininess}")
    if not p.unwrap_timeout > 0:
        raise BakeInputError("unwrap timeout must be > 0 seconds")
    m = p.modelview_matrix
    if not np.all(np.isfinite(m)):
        raise BakeInputError("modelview must be 16 finite numbers")
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise BakeInputError(
            f"modelview's last row must be 0,0,0,1 (an affine model->eye matrix), "
            f"got {tuple(float(x) for x in m[3])}"
        )
    upper = m[:3, :3]
    scale = max(np.abs(upper).max(), 1e-300)
    det = np.linalg.det(upper / scale)
    if not np.isfinite(det) or abs(det) < 1e-12:
        raise BakeInputError(
            "modelview's upper 3x3 is singular: the normal matrix (its inverse transpose) "
            "does not exist"
        )
