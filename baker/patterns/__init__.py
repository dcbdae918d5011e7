"""Patterns: what a bake paints, one module each, chosen by name (``pattern``).

A pattern is one module plus one OpenCL source (docs/architecture.md, "Adding a pattern").
Every module of this package (not starting with "_") is registered when the
package is imported, its source a file of kernels/; a module elsewhere (a
plug-in, the tests' checker) is registered by :func:`register`, its source
beside it.  Registered, a pattern is baked by name and tested by
tests/test_pattern_conformance.py.  A module provides:

``NAME``, ``SOURCE``
    its name (the ``pattern`` value, a lower-case identifier) and its
    source's file name.
``PARAMS``
    its Params (baker/param_table.py).  They join the global table: flags,
    manifest keys, BakeParams fields, and the output key of bakes with this
    pattern.  Its ``vector`` parameters, in order, are the pattern's kernel
    argument vector, with ``-DP_<NAME>`` offsets.  Patterns may share a
    parameter by importing one another's Param (the same object); a pattern
    registered after baker.params is imported may use only Params the table
    already has (BakeParams' fields are fixed by then).
``VECTOR`` (optional, default ``PARAMS``)
    the Params of its kernel argument vector, when their slots differ from
    the table entries' (brick3d shares the brick's BrickSize with 3 slots).
``resolve(params)`` (optional, default: unchanged)
    the params with the pattern's own values completed and checked, e.g.
    brick3d's third BrickSize component; raises BakeInputError.  make_params
    applies it before the table's range checks.
``defines(params)``
    further -D options for its source (a pulse-train pattern's include
    ``_pulse.defines2()`` or ``_pulse3.defines3()``).
``period(params)``
    (3,) float64 whole periods in modeling x, y, z (0: none): baker/shade.py
    moves each triangle's coordinates by whole periods so the kernel works on
    small numbers.
``pattern_space(x, params)``
    (N, 3) pattern coordinates (modeling coordinates after the optional
    pattern transform, baker/pattern_coords.py) of positions or footprint
    edges -> (N, k) pattern space, a linear map.
``point(q, params)``, ``smooth(c, a, b, params)``, ``analytic(...)``,
``may_cross(...)`` -> (N,) bool, ``albedo(w, params)`` -> (N, 3)
    the NumPy twin of the source's functions (below), in pattern space.
``feature_size(params)`` -> float
    the smallest feature a texture must resolve to show the pattern, in
    pattern-coordinate units (the too-fine note compares it with the texel
    density).
``albedo_range(params)`` -> (float, float)
    darkest and brightest of the albedo's brightest channel over the
    pattern's colours (the unlit note: black texels mean "no light" only
    when no colour of the pattern is black).
``exact(c, a, b, params)``
    ground truth: the exact box filter of the pattern's weight over each
    footprint (baker/reference/truth.py), sharing no code with the twin.
``cell_size(params)`` -> float (optional)
    the largest extent of one cell (a brick's length), in pattern-coordinate
    units: the too-coarse note says when the object is smaller than one.
``moment(c, a, b, params)`` (optional) -> (N, 4)
    the twin of ``pattern_moment``: the first and second moments (integrals
    of s, t, s^2 and t^2) of the part of the footprint's (s, t) square where
    the weight is 1,
    which lit ``--aa analytic`` bakes need to filter albedo x light; a
    pattern without it (and without ``pattern_moment``) is lit with M = 0.
``analytic_moment(c, a, b, params)`` (optional) -> ((N,), (N, 4))
    the twin of ``pattern_analytic_moment``: ``analytic``'s weight and
    ``moment``'s moments from one clipping (the lit filter's crossing
    texels take it where the source has it: one pass, not two).
``FEATURE``, ``SIZE_FLAGS``, ``VECTOR_POINT`` (optional)
    the too-fine note's words for its feature and the flags that size it
    (baker/notes.py); True when the source has the vector path's
    ``pattern_point_v`` (kernels/shade.cl, baker/shade.py shade_width).

Its OpenCL source defines, for kernels/shade.cl (which includes it by
``-DPATTERN_SOURCE``), with mc, qi, qj the texel centre and footprint edges
in pattern coordinates (3D: the footprint is the parallelogram mc + s qi +
t qj, s, t in [-1/2, 1/2], on a plane of any orientation) and P the
pattern's vector::

    real  pattern_point(real3 mc, __constant real *P);     /* weight in [0, 1] */
    real  pattern_smooth(real3 mc, real3 qi, real3 qj, __constant real *P);
    real  pattern_analytic(real3 mc, real3 qi, real3 qj, __constant real *P);
    int   pattern_may_cross(real3 mc, real3 qi, real3 qj, __constant real *P);
    real3 pattern_albedo(real w, __constant real *P);
    /* optional, with #define PATTERN_MOMENT 1: the moments above */
    real4 pattern_moment(real3 mc, real3 qi, real3 qj, __constant real *P);
    /* optional, with #define PATTERN_ANALYTIC_MOMENT 1: pattern_analytic's
     * weight, and the moments into *moment, from one clipping */
    real  pattern_analytic_moment(real3 mc, real3 qi, real3 qj, __constant real *P,
                                  real4 *moment);

The filters come from headers of kernels/ (included by name), functions of the
footprint in pattern space and of the pulse train's fractions ``pct`` and
row shift (``shift`` on odd rows, 0 on even ones), never of P:
kernels/pulse2.h for 2D pulse trains (``pulse2_point``, ``pulse2_box``,
``pulse2_analytic``, ``pulse2_smooth``, ``pulse2_may_cross``, and
``pulse2_point_v`` / ``pulse2_may_cross_v`` for the vector path),
kernels/pulse3.h for 3D ones (``pulse3_*``), kernels/pulse.h the 1D
blocks beneath them and ``mix_colours`` (a two-colour albedo).  Their NumPy
twins (``pulse2_X`` is ``X2``) are in _pulse.py (``point2``, ``box2``,
``analytic2``, ``smooth2``, ``may_cross2``) and _pulse3.py (``point3`` ...).

This package never imports OpenCL (the reference and the ground truth use it).
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import re
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np

from ..param_table import Param, pack_vector, vector_layout

DEFAULT = "brick"
REQUIRED = ("NAME", "SOURCE", "PARAMS", "defines", "period", "pattern_space", "point",
            "smooth", "analytic", "may_cross", "albedo", "exact", "feature_size",
            "albedo_range")
VECTOR_PREFIX = "P_"


def check_pattern(module: Any) -> None:
    """Raise TypeError unless `module` provides the pattern contract."""
    missing = [name for name in REQUIRED if not hasattr(module, name)]
    if missing:
        raise TypeError(f"pattern {module!r} lacks {', '.join(missing)}")


def discover() -> dict[str, ModuleType]:
    """{NAME: module} of every pattern module in this package, by module name."""
    found: dict[str, ModuleType] = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        check_pattern(module)
        found[module.NAME] = module
    return found


PATTERNS = discover()
# called with a pattern register() is about to add, before it is added (may
# refuse it by raising): baker/params.py's table admits it there
_REGISTER_HOOKS: list[Callable[[Any], None]] = []


def is_package_pattern(module: Any) -> bool:
    """Whether `module` is one of this package's own pattern modules."""
    return getattr(module, "__name__", "").startswith(__name__ + ".")


def source_path(pattern: Any) -> str:
    """What -DPATTERN_SOURCE names: ``SOURCE`` itself for this package's
    patterns and modules without a file (a file of kernels/), else the
    absolute path of ``SOURCE`` beside the pattern's module
    (baker/device.py program_source reads either)."""
    if is_package_pattern(pattern) or not getattr(pattern, "__file__", None):
        return pattern.SOURCE
    return os.path.join(os.path.dirname(os.path.abspath(pattern.__file__)), pattern.SOURCE)


def register(module: Any) -> None:
    """Register a pattern module that lives outside this package (a plug-in,
    a test's pattern): afterwards ``pattern=NAME`` bakes with it.

    Refused (nothing registered) with ValueError when its name is taken or
    not a lower-case identifier, its OpenCL source is missing or its path
    would not survive a -D option, or its parameters clash with the
    registered patterns' or the table's; TypeError when it lacks part of
    the contract.  A pattern registered after baker.params is imported may
    use only parameters the table already has (e.g. the brick's Params);
    before, its own join the table like a package pattern's."""
    check_pattern(module)
    name = module.NAME
    if not isinstance(name, str) or not re.fullmatch(r"[a-z][a-z0-9_]*", name):
        raise ValueError(f"pattern NAME {name!r}: a lower-case identifier, e.g. 'checker'")
    if name in PATTERNS:
        raise ValueError(f"pattern {name!r} is already registered "
                         f"({getattr(PATTERNS[name], '__name__', PATTERNS[name])})")
    path = source_path(module)
    if not os.path.isfile(path):
        raise ValueError(f"pattern {name!r}: its OpenCL source {path} does not exist "
                         "(SOURCE is looked up beside the module)")
    if re.search(r"[\s\"'\\]", path):
        raise ValueError(f"pattern {name!r}: its source path {path!r} has a space, quote or "
                         "backslash, which a -D build option cannot carry")
    pattern_params({**PATTERNS, name: module})  # raises on a clash of parameter names
    for hook in _REGISTER_HOOKS:
        hook(module)
    PATTERNS[name] = module


def on_register(hook: Callable[[Any], None]) -> None:
    """Call `hook(module)` for every pattern register() adds from now on,
    before it is added (an exception refuses it)."""
    _REGISTER_HOOKS.append(hook)


def get_pattern(name: str) -> Any:
    """The registered pattern module called `name`."""
    return PATTERNS[name]


ENTRY_POINT_GROUP = "brick_baker.patterns"
_ENTRY_POINTS_LOADED = False


def load_entry_points() -> list[str]:
    """Register the patterns that installed packages declare in the entry
    point group ``brick_baker.patterns`` (each names a pattern module; once
    a process).  Returns the names registered now.  A broken entry point is
    the user's error: BakeInputError naming it."""
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return []
    _ENTRY_POINTS_LOADED = True
    from importlib.metadata import entry_points

    from ..errors import BakeInputError

    added = []
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            module = ep.load()
            if getattr(module, "NAME", None) in PATTERNS and PATTERNS[module.NAME] is module:
                continue
            register(module)
        except Exception as exc:  # noqa: BLE001 - a plug-in's fault, said as such
            raise BakeInputError(f"entry point {ep.name} = {ep.value} ({ENTRY_POINT_GROUP}): "
                                 f"{type(exc).__name__}: {exc}") from None
        added.append(module.NAME)
    return added


def is_file_pattern(params: Any) -> bool:
    """Whether params bake a user's OpenCL file (``pattern`` a .cl path)."""
    from ._file import is_file_value

    return is_file_value(params.pattern)


def pattern_of(params: Any) -> Any:
    """The pattern params bake: a registered module, or the FilePattern of
    a .cl file at the version params were made with (baker/patterns/_file.py)."""
    if is_file_pattern(params):
        from ._file import load

        return load(params.pattern, getattr(params, "pattern_digest", None))
    return PATTERNS[params.pattern]


def pattern_params(patterns: dict[str, Any] | None = None) -> tuple[Param, ...]:
    """Every pattern's Params, each once (first use first)."""
    seen: dict[str, Param] = {}
    for module in (PATTERNS if patterns is None else patterns).values():
        for p in module.PARAMS:
            if seen.setdefault(p.name, p) is not p:
                raise ValueError(f"two patterns declare different parameters {p.name!r}")
    return tuple(seen.values())


def param_owners(patterns: dict[str, Any] | None = None) -> dict[str, frozenset[str]]:
    """Parameter name -> the patterns that use it."""
    owners: dict[str, set[str]] = {}
    for name, module in (PATTERNS if patterns is None else patterns).items():
        for p in module.PARAMS:
            owners.setdefault(p.name, set()).add(name)
    return {k: frozenset(v) for k, v in owners.items()}


def vector_params(pattern: Any) -> tuple[Param, ...]:
    """The Params of the pattern's kernel vector (``VECTOR``, else ``PARAMS``)."""
    return tuple(getattr(pattern, "VECTOR", pattern.PARAMS))


def resolve(params: Any) -> Any:
    """params with its pattern's own values completed and checked (the
    pattern's optional ``resolve``)."""
    import dataclasses

    from ..errors import BakeInputError

    if is_file_pattern(params):
        from ._file import load

        pattern = load(params.pattern, params.pattern_digest)
        if params.pattern_digest is None:
            params = dataclasses.replace(params, pattern_digest=pattern.digest)
        return pattern.resolve(params)
    if params.param:
        raise BakeInputError(f"--param {params.param[0][0]}: --param sets a parameter of a "
                             f"--pattern FILE.cl; --pattern {params.pattern} takes its own flags")
    hook = getattr(pattern_of(params), "resolve", None)
    return params if hook is None else hook(params)


def kernel_defines(pattern: Any, params: Any) -> dict[str, object]:
    """-D options that put `pattern` into kernels/shade.cl: its source, its
    vector's offsets and its own defines."""
    if getattr(pattern, "USER_FILE", False):
        return {"PATTERN_SOURCE": pattern.path, **pattern.defines(params)}
    return {"PATTERN_SOURCE": source_path(pattern),
            **vector_layout(vector_params(pattern), VECTOR_PREFIX), **pattern.defines(params)}


def kernel_vector(pattern: Any, params: Any) -> np.ndarray:
    """(P_COUNT,) float64: the pattern's argument vector for these params."""
    if getattr(pattern, "USER_FILE", False):
        return pattern.vector(params)
    return pack_vector(params, vector_params(pattern))
