"""A user's pattern from an OpenCL file (``--pattern PATH.cl``): its header
read without running it, its parameters checked, its source kept by content.

The contract a file follows is docs/patterns.md.  In short: the file's first
``/* ... */`` comment holds ``@`` lines,

    @dim 2                                     2 or 3: the coordinates it reads
    @param NAME TYPE DEFAULT [LO, HI] help     TYPE float | vec2 | vec3 | colour
    @feature EXPR                              its feature size (pattern units)
    @period EXPR, EXPR, EXPR                   whole periods in x, y, z (0: none)

and its functions are those of kernels/shade.cl's pattern contract
(baker/patterns/__init__.py): either ``pattern_colour`` (a colour at a
point), or ``pattern_point`` + ``pattern_albedo`` (a weight and its two
colours), with ``pattern_may_cross``, ``pattern_analytic`` and
``pattern_smooth`` where the file has them.  EXPR is arithmetic (+ - * /,
numbers, min, max, abs, sqrt) of the parameters, a component as ``NAME.x``.

A loaded file is a :class:`FilePattern`, held by (path, digest): two
versions of one file are two patterns, and a bake compiles the text read
when its parameters were made, never the file as it is later.  This module
never imports OpenCL.
"""

from __future__ import annotations

import ast
import hashlib
import math
import os
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import BakeInputError
from . import _pulse, _pulse3

TYPES = {"float": 1, "vec2": 2, "vec3": 3, "colour": 3, "color": 3}
DIGEST_CHARS = 16  # of the SHA-256 of the file's bytes: keys, -D option, names
# functions of the contract a file may define (found by their definitions)
FUNCTIONS = ("colour", "point", "albedo", "smooth", "analytic", "may_cross")
_DEFINED = re.compile(r"\bpattern_(" + "|".join(FUNCTIONS) + r")\s*\([^;{}]*\)\s*\{")
_PARAM = re.compile(r"@param\s+([A-Za-z_]\w*)\s+(\w+)\s+(\S+)\s*(?:\[([^\]]*)\])?\s*(.*)$")
_NAME = re.compile(r"[a-z][a-z0-9_]*")
# P_<NAME> and the words a parameter's name may not take (kernel and key words)
_RESERVED = {"count", "pattern", "param"}


@dataclass(frozen=True)
class UserParam:
    """One ``@param`` of a file: name, type, default (float or tuple), range."""

    name: str
    type: str
    default: Any
    lo: float
    hi: float
    help: str
    line: int

    @property
    def slots(self) -> int:
        return TYPES[self.type]

    def parse(self, value: Any, where: str) -> Any:
        """A loose value (text "0.2" / "1,0,0", a number, a sequence) -> float
        or tuple of floats, checked against the type and range; raises
        BakeInputError naming the parameter."""
        n = self.slots
        if isinstance(value, str):
            parts = [p for p in value.replace(" ", ",").split(",") if p]
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            parts = [value]
        elif isinstance(value, (list, tuple, np.ndarray)):
            parts = list(np.ravel(value))
        else:
            raise BakeInputError(f"{where}: parameter {self.name} ({self.type}) takes "
                                 f"{_what(n)}, got {value!r}")
        try:
            nums = tuple(float(p) for p in parts)
        except (TypeError, ValueError):
            raise BakeInputError(f"{where}: parameter {self.name} ({self.type}) takes "
                                 f"{_what(n)}, got {value!r}") from None
        if len(nums) != n or not all(math.isfinite(x) for x in nums):
            raise BakeInputError(f"{where}: parameter {self.name} ({self.type}) takes "
                                 f"{_what(n)}, got {value!r}")
        bad = [x for x in nums if not self.lo <= x <= self.hi]
        if bad:
            raise BakeInputError(f"{where}: parameter {self.name} must be in "
                                 f"[{self.lo:g}, {self.hi:g}], got {_text(value)}")
        return nums[0] if n == 1 else nums

    def describe(self) -> str:
        default = _text(self.default)
        return (f"  {self.name:<16} {self.type:<7} default {default:<14} "
                f"range [{self.lo:g}, {self.hi:g}]  {self.help}")


def _what(n: int) -> str:
    return "one finite number" if n == 1 else f"{n} finite numbers, e.g. " + ",".join(["0.5"] * n)


def _text(value: Any) -> str:
    if isinstance(value, (tuple, list)):
        return ",".join(format(float(x), "g") for x in value)
    if isinstance(value, float):
        return format(value, "g")
    return str(value)


# ------------------------------------------------------------- sources ---
# (path, digest) -> the text read: what program_source compiles
_SOURCES: dict[tuple[str, str], str] = {}
_LOADED: dict[tuple[str, str], FilePattern] = {}


def source_text(path: str, digest: str) -> str | None:
    """The text of `path` as it was read with `digest` (None: never read)."""
    return _SOURCES.get((path, digest))


def is_file_value(value: Any) -> bool:
    """Whether a ``pattern`` value names a file (ends in .cl) rather than a
    registered pattern."""
    return isinstance(value, (str, os.PathLike)) and os.fspath(value).lower().endswith(".cl")


def load(path: str | os.PathLike, digest: str | None = None) -> FilePattern:
    """The pattern of the file at `path` (absolute), read now, or with
    `digest` the version read before (read again if this process has not:
    then it must still be that version)."""
    path = os.path.abspath(os.fspath(path))
    if digest is not None and (path, digest) in _LOADED:
        return _LOADED[(path, digest)]
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise BakeInputError(f"--pattern {path}: no such file") from None
    except OSError as exc:
        raise BakeInputError(f"--pattern {path}: cannot read it ({exc.strerror})") from None
    got = hashlib.sha256(data).hexdigest()[:DIGEST_CHARS]
    if digest is not None and got != digest:
        raise BakeInputError(f"--pattern {path} changed since its parameters were made "
                             f"(content {got}, not {digest}): make them again")
    if (path, got) in _LOADED:
        return _LOADED[(path, got)]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise BakeInputError(f"--pattern {path}: not UTF-8 text") from None
    if re.search(r"[\s\"'\\]", path):
        raise BakeInputError(f"--pattern {path!r}: the path has a space, quote or backslash, "
                             "which an OpenCL build option cannot carry; move or rename it")
    pattern = FilePattern(path, got, text)
    _SOURCES[(path, got)] = text
    _LOADED[(path, got)] = pattern
    return pattern


# --------------------------------------------------------- expressions ---
_FUNCS = {"min": min, "max": max, "abs": abs, "sqrt": math.sqrt}
_COMPONENT = {"x": 0, "y": 1, "z": 2, "r": 0, "g": 1, "b": 2}


def _eval(node: ast.AST, env: dict[str, Any]) -> Any:
    if isinstance(node, ast.Expression):
        return _eval(node.body, env)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return float(node.value)
    if isinstance(node, ast.Name):
        if node.id not in env:
            raise ValueError(f"unknown name {node.id!r} (the @param names: "
                             f"{', '.join(env) or 'none'})")
        return env[node.id]
    if isinstance(node, ast.Attribute) and node.attr in _COMPONENT:
        value = _eval(node.value, env)
        if not isinstance(value, tuple) or _COMPONENT[node.attr] >= len(value):
            raise ValueError(f"{ast.unparse(node)}: no such component")
        return value[_COMPONENT[node.attr]]
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _scalar(_eval(node.operand, env), node)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub, ast.Mult,
                                                            ast.Div)):
        a, b = _scalar(_eval(node.left, env), node), _scalar(_eval(node.right, env), node)
        if isinstance(node.op, ast.Add):
            return a + b
        if isinstance(node.op, ast.Sub):
            return a - b
        if isinstance(node.op, ast.Mult):
            return a * b
        return a / b if b != 0 else math.inf
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
            and node.func.id in _FUNCS and not node.keywords):
        args = [_scalar(_eval(a, env), node) for a in node.args]
        return float(_FUNCS[node.func.id](*args))
    raise ValueError(f"{ast.unparse(node)!r} is not arithmetic of the parameters")


def _scalar(v: Any, node: ast.AST) -> float:
    if isinstance(v, tuple):
        raise ValueError(f"{ast.unparse(node)}: a vector where a number is needed "
                         "(take a component, e.g. size.x)")
    return v


def _compile_expr(text: str, what: str) -> ast.Expression:
    try:
        return ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise ValueError(f"{what} {text.strip()!r} is not an expression") from None


# --------------------------------------------------------------- header ---
def _strip_comments(text: str) -> str:
    """The source without comments (line numbers kept)."""
    def blank(match: re.Match) -> str:
        return re.sub(r"[^\n]", " ", match.group(0))

    return re.sub(r"/\*.*?\*/|//[^\n]*", blank, text, flags=re.DOTALL)


class FilePattern:
    """A pattern read from a user's OpenCL file: the registry's contract
    (baker/patterns/__init__.py) for bakes; no NumPy twin of its own (a twin
    is attached by whoever has one: the conformance suite's examples)."""

    USER_FILE = True

    def __init__(self, path: str, digest: str, text: str):
        self.path, self.digest, self.text = path, digest, text
        self.NAME = f"file_{digest}"
        self.SOURCE = path
        self.PARAMS: tuple = ()
        self.FEATURE = f"a feature of {os.path.basename(path)}"
        self.SIZE_FLAGS = ("--param",)
        self.dim = 2
        self.user_params: tuple[UserParam, ...] = ()
        self._feature: ast.Expression | None = None
        self._period: tuple[ast.Expression, ...] = ()
        self._parse_header()
        body = _strip_comments(text)
        self.has = frozenset(m.group(1) for m in _DEFINED.finditer(body))
        self.colour_form = "colour" in self.has
        if not self.colour_form and not {"point", "albedo"} <= self.has:
            raise BakeInputError(
                f"{path}: defines neither pattern_colour(real3 p, __constant real *P) nor "
                "pattern_point(...) with pattern_albedo(...) (docs/patterns.md, the contract)")
        self.VECTOR_POINT = (not self.colour_form and bool(
            re.search(r"^[ \t]*#[ \t]*define[ \t]+PATTERN_POINT_V\b", body, re.MULTILINE)))
        self.period(self.defaults())  # the expressions work at the defaults
        self.feature_size(self.defaults())

    # -- the header
    def _where(self, line: int) -> str:
        return f"{self.path}:{line}"

    def _parse_header(self) -> None:
        m = re.match(r"\s*/\*(.*?)\*/", self.text, re.DOTALL)
        if not m:
            raise BakeInputError(f"{self.path}:1: the file must open with its header comment "
                                 "/* @dim ... @param ... @feature ... */ (docs/patterns.md)")
        first = self.text.count("\n", 0, m.start(1)) + 1
        params: list[UserParam] = []
        feature = None
        for k, raw in enumerate(m.group(1).split("\n")):
            line = raw.strip().lstrip("*").strip()
            n = first + k
            if not line.startswith("@"):
                continue
            word = line.split(None, 1)[0]
            rest = line[len(word):].strip()
            try:
                if word == "@param":
                    params.append(self._parse_param(line, n))
                elif word == "@dim":
                    if rest not in ("2", "3"):
                        raise ValueError(f"@dim is 2 or 3, got {rest!r}")
                    self.dim = int(rest)
                elif word == "@feature":
                    feature = _compile_expr(rest, "@feature")
                elif word == "@period":
                    parts = [p for p in rest.split(",")]
                    if len(parts) != 3:
                        raise ValueError(f"@period takes three expressions (x, y, z; 0: none), "
                                         f"got {rest!r}")
                    self._period = tuple(_compile_expr(p, "@period") for p in parts)
                elif word != "@pattern":
                    raise ValueError(f"unknown header line {word} (use @pattern, @dim, @param, "
                                     "@feature, @period)")
            except ValueError as exc:
                raise BakeInputError(f"{self._where(n)}: {exc}") from None
        names = [p.name for p in params]
        dup = sorted({x for x in names if names.count(x) > 1})
        if dup:
            raise BakeInputError(f"{self.path}: parameter {dup[0]} is declared twice")
        if feature is None:
            raise BakeInputError(f"{self.path}: the header needs @feature EXPR, the size of the "
                                 "pattern's feature in pattern units (what --bricks-across "
                                 "counts)")
        self.user_params = tuple(params)
        self._feature = feature

    def _parse_param(self, line: str, n: int) -> UserParam:
        m = _PARAM.match(line)
        if not m:
            raise ValueError("@param NAME TYPE DEFAULT [LO, HI] help, e.g. "
                             "@param width float 0.1 [0.001, 100] stripe width")
        name, typ, default, rng, help_text = m.groups()
        if not _NAME.fullmatch(name) or name in _RESERVED:
            raise ValueError(f"parameter name {name!r}: a lower-case identifier "
                             f"(not {', '.join(sorted(_RESERVED))})")
        if typ not in TYPES:
            raise ValueError(f"parameter {name}: type {typ!r} is not float, vec2, vec3 or colour")
        typ = "colour" if typ == "color" else typ
        lo, hi = (0.0, 1.0) if typ == "colour" else (-math.inf, math.inf)
        if rng is not None:
            try:
                lo, hi = (float(x) for x in rng.split(","))
            except ValueError:
                raise ValueError(f"parameter {name}: range [{rng}] is not [LO, HI]") from None
            if not lo <= hi:
                raise ValueError(f"parameter {name}: range [{rng}] is empty")
        p = UserParam(name, typ, None, lo, hi, help_text.strip(), n)
        try:
            value = p.parse(default, f"{self._where(n)}")
        except BakeInputError as exc:
            raise ValueError(f"default: {str(exc).split(': ', 1)[1]}") from None
        return UserParam(name, typ, value, lo, hi, help_text.strip(), n)

    # -- parameters
    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self.user_params}

    def values(self, params: Any) -> dict[str, Any]:
        """{name: value} of a BakeParams (its ``param`` pairs)."""
        given = dict(getattr(params, "param", ()) or ())
        return {p.name: given.get(p.name, p.default) for p in self.user_params}

    def parse_values(self, given: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
        """--param values -> every declared parameter's value, in header
        order; an unknown name or a bad value is refused naming it."""
        known = {p.name: p for p in self.user_params}
        unknown = [k for k in given if k not in known]
        if unknown:
            listed = ", ".join(known) or "none"
            raise BakeInputError(f"--param {unknown[0]}: {os.path.basename(self.path)} declares "
                                 f"no such parameter (it has: {listed})")
        where = f"--pattern {os.path.basename(self.path)}"
        return tuple((p.name, p.parse(given[p.name], where) if p.name in given else p.default)
                     for p in self.user_params)

    def resolve(self, params: Any) -> Any:
        import dataclasses

        if params.aa in ("analytic", "smooth") and params.aa not in self.has:
            raise BakeInputError(
                f"--aa {params.aa}: {os.path.basename(self.path)} has no pattern_{params.aa}() "
                "(write it from the pulse-train helpers of kernels/pulse2.h, docs/patterns.md); "
                f"use --aa ssaa:N or adaptive:N, which work for any pattern")
        return dataclasses.replace(params, param=self.parse_values(dict(params.param or ())))

    def help_text(self) -> str:
        """What --help-pattern prints."""
        lines = [f"pattern {self.path} ({self.dim}D, "
                 f"{'colour' if self.colour_form else 'weight + albedo'} form)",
                 "aa: none, ssaa:N, " + ("adaptive:N" if "may_cross" in self.has
                                         else "adaptive:N (as ssaa:N: no pattern_may_cross)")
                 + "".join(f", {m}" for m in ("analytic", "smooth") if m in self.has),
                 "parameters (--param NAME=VALUE):" if self.user_params else "no parameters"]
        lines += [p.describe() for p in self.user_params]
        return "\n".join(lines)

    # -- the contract
    def defines(self, params: Any) -> dict[str, object]:
        d: dict[str, object] = {"PATTERN_DIGEST": self.digest, **_pulse.defines2(),
                                **_pulse3.defines3()}
        offset = 0
        for p in self.user_params:
            d[f"P_{p.name.upper()}"] = offset
            offset += p.slots
        d["P_COUNT"] = offset
        if self.colour_form:
            d["PATTERN_COLOUR"] = True
        if "may_cross" not in self.has:
            d["PATTERN_NO_MAY_CROSS"] = True
        return d

    def vector(self, params: Any) -> np.ndarray:
        values = self.values(params)
        parts = [np.ravel(np.asarray(values[p.name], np.float64)) for p in self.user_params]
        return np.concatenate(parts) if parts else np.zeros(1)

    def _env(self, params: Any) -> dict[str, Any]:
        return self.values(params) if not isinstance(params, dict) else params

    def period(self, params: Any) -> np.ndarray:
        if not self._period:
            return np.zeros(3)
        env = self._env(params)
        try:
            out = np.array([_eval(e, env) for e in self._period], np.float64)
        except ValueError as exc:
            raise BakeInputError(f"{self.path}: @period: {exc}") from None
        if not np.all(np.isfinite(out)) or (out < 0).any():
            raise BakeInputError(f"{self.path}: @period is {out.tolist()} at these parameters: "
                                 "three finite numbers >= 0 (0: no period on that axis)")
        return out

    def feature_size(self, params: Any) -> float:
        try:
            f = float(_eval(self._feature, self._env(params)))
        except ValueError as exc:
            raise BakeInputError(f"{self.path}: @feature: {exc}") from None
        if not (math.isfinite(f) and f > 0):
            raise BakeInputError(f"{self.path}: @feature is {f} at these parameters: a "
                                 "positive size in pattern units")
        return f

    def across(self, params: Any) -> float:
        """What --bricks-across counts: the feature size."""
        return self.feature_size(params)

    def albedo_range(self, params: Any) -> tuple[float, float]:
        return (0.0, 1.0)  # unknown: black may be one of its colours (no unlit note)

    def pattern_space(self, x: np.ndarray, params: Any) -> np.ndarray:
        """The pattern reads pattern coordinates themselves (its @dim of them)."""
        return np.asarray(x, np.float64)[:, :self.dim]

    def _no_twin(self, *args: Any) -> np.ndarray:
        raise NotImplementedError(f"{self.path}: no NumPy twin attached")

    point = smooth = analytic = may_cross = albedo = exact = colour = _no_twin

    def attach_twin(self, twin: Any) -> FilePattern:
        """Give this pattern the NumPy twin of its source (a module with the
        contract's functions, ``colour(q, values)`` for the colour form):
        the conformance suite's examples.  The twin's functions take the
        parameter values (a dict) where the contract takes params."""
        for name in ("point", "smooth", "analytic", "may_cross", "albedo", "exact", "colour",
                     "moment", "analytic_moment"):
            fn = getattr(twin, name, None)
            if fn is not None:
                setattr(self, name, _with_values(self, fn))
        if "may_cross" not in self.has:  # as shade.cl's stub: every footprint may cross
            self.may_cross = lambda c, a, b, params: np.ones(len(c), bool)
        if getattr(twin, "exact", None) is None and not self.colour_form:
            self.exact = self._sampled_weight  # no closed form: the twin sampled densely
        self.twin = twin
        return self

    def twin_path(self) -> str:
        """Where its NumPy twin lies by convention: <stem>.py beside the file."""
        return os.path.splitext(self.path)[0] + ".py"

    def load_twin(self) -> FilePattern:
        """Attach the twin at twin_path() (bake bench's ground truth needs
        one); BakeInputError when there is none."""
        if getattr(self, "twin", None) is not None:
            return self
        import importlib.util

        path = self.twin_path()
        if not os.path.isfile(path):
            raise BakeInputError(f"bake bench --patterns {os.path.basename(self.path)}: the "
                                 f"ground truth needs its NumPy twin {path} (docs/patterns.md)")
        spec = importlib.util.spec_from_file_location(f"pattern_twin_{self.digest}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return self.attach_twin(module)

    # the twin's mean over a footprint by TRUTH_SAMPLES^2 stratum centres: the
    # ground truth of a pattern file without a closed-form integral
    TRUTH_SAMPLES = 16

    def _strata(self, c, a, b):
        n = self.TRUTH_SAMPLES
        g = (np.arange(n) + 0.5) / n - 0.5
        for t in g:
            for s in g:
                yield c + s * a + t * b

    def _sampled_weight(self, c, a, b, params):
        total = np.zeros(len(c))
        for q in self._strata(c, a, b):
            total += self.point(q, params)
        return total / self.TRUTH_SAMPLES ** 2

    def mean_colour(self, c, a, b, params):
        """A colour-form pattern's mean colour over footprints (N, 3): its
        twin at TRUTH_SAMPLES^2 stratum centres (bake bench's ground truth)."""
        total = np.zeros((len(c), 3))
        for q in self._strata(c, a, b):
            total += self.colour(q, params)
        return total / self.TRUTH_SAMPLES ** 2


def _with_values(pattern: FilePattern, fn):
    def call(*args):
        *arrays, params = args
        return fn(*arrays, pattern.values(params))
    call.__name__ = getattr(fn, "__name__", "twin")
    return call
