"""Bake parameters: one table, from which everything else is derived.

Each parameter is one :class:`~baker.param_table.Param` in :data:`TABLE`:
the core ones below, and each pattern's own (baker/patterns/).  From it come
the :class:`BakeParams` fields, :func:`make_params` (parsing and validation),
the CLI flags and their help (:func:`add_bake_arguments`), the manifest keys
(:data:`MANIFEST_KEYS`, :data:`MANIFEST_ALIASES`), the output key that job
keys and EXR headers hold (:meth:`BakeParams.output_key`) and the kernels'
argument vectors (:data:`LIGHT_PARAMS`, the patterns' ``PARAMS``).

Defaults are the book's application values (OpenGL Shading Language §7.11);
see docs/conventions.md ("The brick", "The light").  Every public entry
point (CLI, ``baker.bake``, batch manifests) goes through :func:`make_params`,
so validation lives in the table only.
"""

from __future__ import annotations

import argparse
import contextlib
import contextvars
import functools
import math
import os
import re
from collections.abc import Iterator
from typing import Any

import numpy as np

from .abi import AA_DEFAULT_SAMPLES, AA_MODES, AA_SAMPLED, LIGHTING_MODES
from .errors import BakeInputError
from .param_table import Param, ParamTable, choice, flag, floats, number, parse_choice
from .patterns import DEFAULT as DEFAULT_PATTERN
from .patterns import PATTERNS, load_entry_points, on_register, param_owners, pattern_params
from .patterns import resolve as resolve_pattern
from .patterns._file import is_file_value

UV_MODES = ("auto", "keep", "unwrap")
# how the mesh is unwrapped (docs/unwrap.md): auto picks partitioned or
# project by the face count; partitioned charts pieces with xatlas in
# parallel then packs every chart at once; whole is one xatlas run; project
# charts by projection (NumPy) and packs boxes
UNWRAP_METHODS = ("auto", "partitioned", "whole", "project")
OUTPUTS = ("color", "mask", "light", "position", "normal")
# extra outputs with one channel per texel; the others have three (X, Y, Z)
SCALAR_OUTPUTS = ("mask", "light")
PRECISIONS = ("fp32", "fp64")

# Bakes stream in row bands, so memory stays bounded at any size; beyond
# 32768^2 (1 G texels: hours on a CPU, and xatlas packs into a bitmap of that
# size) a bake is refused up front rather than left to fail half way.
MAX_TEXELS = 32768 * 32768
MAX_SIDE = 32768
MAX_MARGIN = 4096
# make_params keywords accepted and ignored (bake() takes mesh_out itself)
IGNORED_KEYWORDS = frozenset({"mesh_out"})


def default_modelview() -> tuple[float, ...]:
    """translate(0, 0, -5), row-major."""
    return (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -5.0, 0.0, 0.0, 0.0, 1.0)


# ------------------------------------------------------------- parsers ---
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


def _side(value: Any) -> int:
    return parse_resolution(value)[0]


def _or_list(words: list[str]) -> str:
    return ", ".join(words[:-1]) + " or " + words[-1]


AA_SPELLINGS = [m + (":N" if m in AA_SAMPLED else "") for m in AA_MODES]


def parse_aa(value: str) -> tuple[str, int]:
    """'none' | 'smooth' | 'analytic' | 'ssaa:N' | 'adaptive:N' -> (mode, N)."""
    text = str(value).strip().lower()
    mode, _, n = text.partition(":")
    if mode in AA_SAMPLED:
        try:
            samples = int(n) if n else AA_DEFAULT_SAMPLES
        except ValueError:
            raise BakeInputError(f"--aa {mode}:N needs a whole number N, got {value!r}") from None
        if not 1 <= samples <= 64:
            raise BakeInputError(f"--aa {mode}:N needs 1 <= N <= 64, got {samples}")
        return mode, samples
    if n:
        raise BakeInputError(f"--aa {mode} takes no ':N', got {value!r}")
    if mode in AA_MODES:
        return mode, 1
    raise BakeInputError(f"unknown --aa {value!r}: use {_or_list(AA_SPELLINGS)}")


# PNG's zlib level by default: 1, as Blender writes its PNGs (its 15 %
# compression), with unfiltered rows; libpng's own default, level 6 with a
# filter chosen per row, took 0.30 s of a 1.65 s cold 1024^2 bake of a
# minified brick (5x level 1's write, for a file 3 % smaller there, a third
# smaller on the smooth lit torus: measured, docs/performance.md)
PNG_COMPRESSION = 1


def parse_png_compression(value: Any) -> int:
    try:
        level = int(value)
    except (TypeError, ValueError):
        raise BakeInputError(f"--png-compression must be a whole number 0-9, got {value!r}") \
            from None
    if not 0 <= level <= 9:
        raise BakeInputError(f"--png-compression must be between 0 and 9, got {level}")
    return level


def parse_jobs(value: Any) -> int:
    try:
        jobs = int(value)
    except (TypeError, ValueError):
        raise BakeInputError(f"unwrap jobs must be a whole number, got {value!r}") from None
    if not 1 <= jobs <= 256:
        raise BakeInputError(f"unwrap jobs must be between 1 and 256, got {jobs}")
    return jobs


def parse_margin(value: Any) -> int:
    try:
        margin = int(value)
    except (TypeError, ValueError):
        raise BakeInputError("margin must be a whole number of texels") from None
    if not 0 <= margin <= MAX_MARGIN:
        raise BakeInputError(f"margin must be between 0 and {MAX_MARGIN} texels, got {margin}")
    return margin


def parse_outputs(value: Any) -> tuple[str, ...]:
    """'mask,light' or a list -> outputs, colour first, each once."""
    outs = value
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
    return tuple(outs)


def _not_half(value: Any) -> bool:
    return not bool(value)


# -------------------------------------------------------------- checks ---
def _check_range(label: str, lo: float, hi: float, value: float) -> None:
    if not lo <= value <= hi:
        raise BakeInputError(f"{label} must be in [{lo:g}, {hi:g}], got {value}")


def _check_timeout(value: float) -> None:
    if not value > 0:
        raise BakeInputError("unwrap timeout must be > 0 seconds")


def _check_modelview(value: tuple[float, ...]) -> None:
    m = np.asarray(value, dtype=np.float64).reshape(4, 4)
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


def _check_pattern_matrix(value: tuple[float, ...]) -> None:
    m = np.asarray(value, dtype=np.float64).reshape(4, 4)
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise BakeInputError(
            f"pattern-matrix's last row must be 0,0,0,1 (an affine modeling->pattern matrix), "
            f"got {tuple(float(x) for x in m[3])}"
        )


def _check_positive(label: str, lo: float, hi: float):
    def check(value: float | None) -> None:
        if value is not None and not lo <= value <= hi:
            raise BakeInputError(f"{label} must be in [{lo:g}, {hi:g}], got {value}")
    return check


def _optional_number(label: str):
    parse = number(label)
    return lambda value: None if value is None else parse(value)


FRAMES = ("modelview", "auto")


def _positive_density(value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise BakeInputError(f"--texel-density must be a positive number, got {value}")


# --------------------------------------------------------------- table ---
def _in(label: str, lo: float, hi: float):
    return lambda value: _check_range(label, lo, hi, value)


_LEAD = (
    Param("resolution", (1024, 1024), parse_resolution, "N or WxH texels", type=(int, int),
          fields=("width", "height"), default_text="1024",
          keywords={"width": _side, "height": _side}),
    # after the table's first parameters: keyed only when given, so the keys
    # and headers of bakes without it stay what they were
    Param("texel_density", None, _optional_number("texel-density"),
          "texels per modeling unit, instead of --resolution: the square side follows "
          "from the packed charts, rounded up to a multiple of 4", type=float | None,
          metavar="T", default_text="none", keyed_at_default=False,
          check=_positive_density),
    # keyed only when on, so bakes without it keep their keys and headers
    Param("udim", False, flag, "spill charts that do not fit one --resolution tile into "
          "UDIM tiles 1001, 1002, ... (<stem>.<tile>.<ext>; with --texel-density)",
          type=bool, switch=True, keyed_at_default=False),
    # keyed only when on, so bakes without it keep their keys and headers
    Param("flatten", False, flag, "write a USD scene's UV mesh as one mesh in world space "
          "(default: each source mesh as its own object, with its name, parent and "
          "transform)", type=bool, switch=True, keyed_at_default=False),
    Param("margin", 8, parse_margin, "gutter width in texels", type=int),
    Param("lighting", next(iter(LIGHTING_MODES)), choice("lighting", LIGHTING_MODES),
          " | ".join(LIGHTING_MODES) + "; vertex is the book's", type=str),
    Param("aa", (next(iter(AA_MODES)), 1), parse_aa, " | ".join(AA_SPELLINGS),
          type=(str, int), fields=("aa", "aa_samples"), default_text=next(iter(AA_MODES))),
)
_TAIL = (
    Param("light_position", (0.0, 0.0, 4.0), floats("light-position", 3),
          "X,Y,Z eye coordinates", type=tuple[float, float, float], metavar="N", nargs="+",
          vector=3),
    Param("modelview", default_modelview(), floats("modelview", 16), "16 numbers, row-major",
          type=tuple[float, ...], metavar="N", nargs="+", default_text="translate(0,0,-5)",
          check=_check_modelview),
    Param("frame", FRAMES[0], choice("--frame", FRAMES),
          "modelview: --modelview as given | auto: the object's bounding sphere at the "
          "origin scaled to radius 1, then translate(0,0,-5)", type=str, metavar="MODE",
          keyed_at_default=False),
    Param("specular", 0.3, number("specular"), "SpecularContribution in [0,1]", type=float,
          vector=1, check=_in("specular", 0.0, 1.0)),
    Param("shininess", 16.0, number("shininess"), "specular exponent", type=float, vector=1,
          check=_in("shininess", 0.0, 4096)),
    Param("uv", UV_MODES[0], choice("--uv", UV_MODES),
          " | ".join(UV_MODES) + "; auto keeps usable file UVs, else unwraps", type=str),
    Param("outputs", ("color",), parse_outputs, "comma list of " + ",".join(OUTPUTS),
          type=tuple[str, ...]),
    Param("precision", PRECISIONS[0], choice("--precision", PRECISIONS),
          " | ".join(PRECISIONS), type=str),
    Param("device", None, str, "OpenCL device: P:D indices or a name substring",
          type=str | None, default_text="first GPU, else first device that builds a program",
          output=False),
    Param("float", True, _not_half, "EXR: 32-bit float", type=bool, fields=("half",),
          switch=True, default_text="half", keywords={"half": flag}),
    Param("png16", False, flag, "PNG/TIFF: 16 bits", type=bool, flags=("--16bit",),
          switch=True, default_text="8"),
    Param("alpha", False, flag, "PNG/TIFF: store coverage as alpha (Blender multiplies by it)",
          type=bool, switch=True),
    Param("png_compression", PNG_COMPRESSION, parse_png_compression,
          "PNG: zlib level 0-9; up to 3 the rows are left unfiltered (fastest), from 4 "
          "libpng filters each row too (smaller files on smooth light, slower)", type=int,
          metavar="LEVEL", output=False),
    Param("raw", False, flag, "EXR: store display values instead of scene-linear", type=bool,
          switch=True),
    Param("unwrap_timeout", 300.0, number("unwrap_timeout"), "seconds the unwrap may take",
          type=float, flags=(), output=False, check=_check_timeout),
    # the UVs depend on the method (so it keys outputs and the cache), never
    # on the number of worker processes
    Param("unwrap_method", UNWRAP_METHODS[0], choice("--unwrap-method", UNWRAP_METHODS),
          " | ".join(UNWRAP_METHODS) + "; auto: project past 10,000 faces (but partitioned "
          "for meshes of many small facets, and for meshes of at most 50,000 faces on "
          "textures past 2048x2048), else partitioned; partitioned charts pieces with xatlas "
          "in parallel, then packs every chart at once; project charts by projection "
          "(docs/unwrap.md)", type=str,
          keyed_at_default=False),
    Param("unwrap_jobs", None, parse_jobs, "worker processes charting the pieces",
          type=int | None, default_text="the CPUs it may use", output=False),
)


# Pattern coordinates (baker/pattern_coords.py): added after the first
# release, so absent from keys and headers at their defaults.
_COORDS = (
    Param("pattern_scale", 1.0, number("pattern-scale"),
          "S: pattern coordinates = S * (pattern-matrix . modeling)", type=float,
          metavar="S", check=_check_positive("pattern-scale", 1e-9, 1e9),
          keyed_at_default=False),
    Param("pattern_matrix", tuple(float(v) for v in np.eye(4).reshape(-1)),
          floats("pattern-matrix", 16), "16 numbers, row-major, affine: modeling -> pattern "
          "coordinates (lighting untouched)", type=tuple[float, ...], metavar="N", nargs="+",
          default_text="identity", check=_check_pattern_matrix, keyed_at_default=False),
    Param("bricks_across", None, _optional_number("bricks-across"),
          "N: scale the pattern so the object's largest extent spans N bricks "
          "(BrickSize scaled, proportions kept)", type=float | None, metavar="N",
          default_text="off", check=_check_positive("bricks-across", 1e-6, 1e9),
          keyed_at_default=False),
)


def parse_pattern(names, value: Any) -> str:
    """A registered pattern's name (the entry points' too, loaded on the
    first name not yet known), or a user's OpenCL file: a path ending in
    .cl, made absolute (docs/patterns.md)."""
    if is_file_value(value):
        return os.path.abspath(os.fspath(value))
    if str(value).lower() not in names:
        load_entry_points()
    return parse_choice("--pattern", names, value)


def parse_param_values(value: Any) -> tuple[tuple[str, Any], ...]:
    """--param values: "NAME=VALUE" texts (a list of them, or one), a
    {name: value} mapping or (name, value) pairs -> (name, value) pairs, as
    given (the pattern file checks them: FilePattern.parse_values)."""
    if isinstance(value, dict):
        items = list(value.items())
    else:
        if isinstance(value, str):
            value = [value]
        items = []
        for item in value:
            if isinstance(item, str):
                name, eq, text = item.partition("=")
                if not eq or not name.strip():
                    raise BakeInputError(f"--param takes NAME=VALUE, e.g. --param width=0.2; "
                                         f"got {item!r}")
                items.append((name.strip(), text.strip()))
            elif isinstance(item, tuple | list) and len(item) == 2:
                items.append((str(item[0]), item[1]))
            else:
                raise BakeInputError(f"--param takes NAME=VALUE, got {item!r}")
    names = [k for k, _ in items]
    dup = sorted({k for k in names if names.count(k) > 1})
    if dup:
        raise BakeInputError(f"--param {dup[0]} is given twice")
    return tuple((str(k), tuple(v) if isinstance(v, list) else v) for k, v in items)


def pattern_param(patterns: dict[str, Any]) -> Param:
    """The ``pattern`` choice among the registered patterns (the registry's
    names as they are when a value is parsed, so a pattern registered later
    is accepted; the help lists those of `patterns` now), or a .cl file.
    Added after the first release, so it is absent from keys and headers at
    its default."""
    return Param("pattern", DEFAULT_PATTERN, functools.partial(parse_pattern, patterns.keys()),
                 " | ".join(patterns) + " | PATH.cl (a pattern file of your own: "
                 "docs/patterns.md; --help-pattern lists its parameters)", type=str,
                 metavar="NAME", keyed_at_default=False)


# A pattern file's parameters and its content (baker/patterns/_file.py):
# keyed only when a file pattern is baked.
_FILE_PATTERN = (
    Param("param", (), parse_param_values, "NAME=VALUE: a parameter of a --pattern FILE.cl",
          type=tuple, flags=(), keyed_at_default=False),
    Param("pattern_digest", None, str, "the content of a --pattern FILE.cl (SHA-256, "
          "16 hex digits), set when its parameters are made", type=str | None, flags=(),
          keyed_at_default=False),
)


def build_table(patterns: dict[str, Any]) -> ParamTable:
    """The table for a pattern registry: the core parameters, with the
    patterns' own after --aa (so the help lists them there)."""
    return ParamTable(_LEAD + (pattern_param(patterns),) + _FILE_PATTERN
                      + pattern_params(patterns) + _COORDS + _TAIL,
                      owners=param_owners(patterns))


TABLE = build_table(PATTERNS)


def _admit_pattern(pattern: Any) -> None:
    """Table side of patterns.register() once TABLE is built: BakeParams'
    fields are fixed, so a late pattern may use only Params the table holds
    (the same objects); it joins their owners (its output keys hold them)."""
    foreign = [p.name for p in pattern.PARAMS
               if TABLE.by_name.get(p.name) is not p or p.name not in TABLE.owners]
    if foreign:
        raise ValueError(
            f"pattern {pattern.NAME!r}: parameter(s) {', '.join(foreign)} are not pattern "
            "parameters of the table; a pattern registered after baker.params is imported "
            "may use only those already declared (e.g. baker.patterns.brick.BRICK_COLOR)")
    for p in pattern.PARAMS:
        TABLE.owners[p.name] = TABLE.owners[p.name] | {pattern.NAME}


on_register(_admit_pattern)
# the shade kernel's lighting vector (kernels/baker.h light_intensity, -DL_<NAME>)
LIGHT_PARAMS = tuple(p for p in TABLE.params if p.vector and p.name not in TABLE.owners)
# (a pattern file's digest is read from the file, never given)
MANIFEST_KEYS = TABLE.manifest_keys() - {"pattern_digest"}
MANIFEST_ALIASES = TABLE.manifest_aliases()


class _BakeParamsMethods:
    """Everything that decides a bake's pixels (and a few output choices).

    Colours are display values (the book's framebuffer values); positions and
    sizes are in modeling units; ``light_position`` is in eye coordinates.
    One field per table field (baker/params.py TABLE), validated by make_params.
    """

    @property
    def modelview_matrix(self) -> np.ndarray:
        """(4, 4) float64 model -> eye matrix."""
        return np.asarray(self.modelview, dtype=np.float64).reshape(4, 4)

    @property
    def normal_matrix(self) -> np.ndarray:
        """(3, 3) float64 inverse transpose of the modelview's upper 3x3."""
        return np.linalg.inv(self.modelview_matrix[:3, :3]).T

    def as_dict(self) -> dict[str, Any]:
        """Every field, JSON-able (tuples as lists)."""
        return {name: list(v) if isinstance(v, tuple) else v
                for name, v in ((n, getattr(self, n)) for n, _, _ in TABLE.dataclass_fields())}

    def output_key(self) -> dict[str, Any]:
        """The fields that change the output files, JSON-able: what batch job
        keys hash and EXR headers record.  Never the device.  A pattern
        file is keyed by its name and content, not by where it lies, its
        parameters as a mapping."""
        key = TABLE.output_key(self, self.pattern)
        if is_file_value(self.pattern):
            key["pattern"] = os.path.basename(self.pattern)
            key["param"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.param}
        return key


BakeParams = TABLE.make_dataclass("BakeParams", _BakeParamsMethods, __name__)


# Messages name the command line's flags (``--aa``); called from Python (the
# API, a manifest's keys), the same messages name the keyword parameters
# instead (``aa``).  The CLI says which words it wants (cli_words).
_CLI_WORDS: contextvars.ContextVar[bool] = contextvars.ContextVar("baker_cli_words",
                                                                  default=False)
# bake()'s own keywords beside the table's (the CLI's --out, --mesh-out ...)
API_KEYWORDS = {"--out": "out", "--mesh-out": "mesh_out", "--no-mesh-out": 'mesh_out=""',
                "--cache-dir": "cache_dir", "--no-cache": "cache=False", "--param": "param"}
_FLAG = re.compile(r"--[a-z0-9][a-z0-9-]*")


@contextlib.contextmanager
def cli_words() -> Iterator[None]:
    """Within it, errors keep naming CLI flags (the command line's words)."""
    token = _CLI_WORDS.set(True)
    try:
        yield
    finally:
        _CLI_WORDS.reset(token)


def api_error(exc: BakeInputError) -> BakeInputError:
    """`exc` in the words of its caller: unchanged under cli_words(), else
    with each CLI flag named as its keyword parameter (``unknown --aa 'foo'``
    -> ``unknown aa 'foo'``; a switch as ``name=value``)."""
    if _CLI_WORDS.get():
        return exc
    names = dict(API_KEYWORDS)
    for p in TABLE.params:
        for f in p.cli_flags:
            names[f] = f"{p.name}={not p.default}" if p.switch else p.name
    text = _FLAG.sub(lambda m: names.get(m.group(0), m.group(0)), str(exc))
    return exc if text == str(exc) else BakeInputError(text)


def make_params(**kwargs: Any) -> BakeParams:
    """Validate loose keyword values (strings from the CLI or a manifest, or
    Python values) into a :class:`BakeParams`.  Raises BakeInputError, naming
    keyword parameters (CLI flags under cli_words())."""
    try:
        return _make_params(kwargs)
    except BakeInputError as exc:
        error = api_error(exc)
        if error is exc:
            raise
        raise error from None


def _make_params(kwargs: dict[str, Any]) -> BakeParams:
    if (kwargs.get("texel_density") is not None and {"resolution", "width", "height"} & set(kwargs)
            and not flag(kwargs.get("udim", False))):
        # with --udim the resolution is the tile's; without, the density decides it
        raise BakeInputError("give --resolution or --texel-density, not both (the density "
                             "decides the resolution; with --udim --resolution is the tile's)")
    values = TABLE.parse({k: v for k, v in kwargs.items() if k not in IGNORED_KEYWORDS})
    params = resolve_pattern(BakeParams(**values))
    validate(params)
    return params


def validate(p: BakeParams) -> None:
    """Every parameter's range checks (the table's ``check``s), in table order,
    then the checks across parameters."""
    TABLE.check(p)
    if p.frame == "auto" and tuple(p.modelview) != default_modelview():
        raise BakeInputError("--frame auto computes the modelview: give --modelview or "
                             "--frame auto, not both")


def add_bake_arguments(parser: argparse.ArgumentParser) -> None:
    """Add every bake parameter's flag to `parser`, help stating its default."""
    TABLE.add_arguments(parser)


def keywords_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """make_params keywords of the flags given on a command line."""
    return TABLE.keywords_from_namespace(args)


def join_vector_values(argv: list[str]) -> list[str]:
    """argv with every vector flag's numbers in one ``--flag=a,b,c`` token, so
    negative values work in both forms (``--light-position -2,0,4`` and
    ``--light-position -2 0 4``)."""
    return TABLE.join_vector_values(argv)
