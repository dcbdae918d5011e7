"""The machinery of the parameter table: a :class:`Param` per bake parameter,
and everything derived from a table of them.

The entries themselves live in ``baker/params.py`` (the core ones) and in
the pattern modules (``baker/patterns/*.py``, their own); this module knows
no parameter.  From one tuple of entries a :class:`ParamTable` derives the
dataclass fields, keyword parsing and validation, the CLI flags with their
help, the manifest keys, the output key (what changes the output files) and
the kernels' argument vectors.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from .errors import BakeInputError

# one number or a comma list of them ("-2,0,4", "1e-3,", ".5")
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_NUMBERS = re.compile(rf"{_NUMBER}(?:,{_NUMBER})*,?")
_NO_KEYWORDS: Mapping[str, Callable[[Any], Any]] = MappingProxyType({})


@dataclasses.dataclass(frozen=True)
class Param:
    """One bake parameter, declared once.

    name:     make_params keyword, manifest key, argparse dest and (unless
              ``fields`` says otherwise) the BakeParams field.
    default:  the parsed default: one field's value, or a tuple of values
              when the parameter sets several ``fields``.
    parse:    loose value (CLI string, manifest value, Python value) -> the
              field value (a tuple for several fields); raises BakeInputError.
    help:     CLI help, without the default (``(default X)`` is appended).
    type:     annotation of the field (a tuple of them for several fields).
    fields:   the BakeParams fields it sets; () means just ``name``.
    flags:    CLI flags; None derives ``--name-with-dashes``; () = no flag.
    metavar, nargs: argparse's, for vector flags (``nargs="+"``: the values
              are joined with "," so "1,2,3" and "1 2 3" parse alike).
    switch:   a CLI flag without a value (store_true).
    default_text: how the help shows the default, when the value's own
              formatting would not say it well.
    output:   changes the output files (so it is in output keys and headers).
    vector:   how many numbers it adds to its owner's kernel argument vector
              (0: none; the owner is the shade kernel's lighting vector for
              core parameters, the pattern's vector for a pattern's).
    check:    range checks on the parsed value, run once every value is parsed.
    keywords: further make_params keywords that set one of its fields alone
              (e.g. ``width``), each with its parser; applied after the rest.
    keyed_at_default: False leaves it out of output keys while it holds its
              default (for parameters added after headers and keys existed:
              those stay what earlier versions wrote).
    """

    name: str
    default: Any
    parse: Callable[[Any], Any]
    help: str
    type: Any = Any
    fields: tuple[str, ...] = ()
    flags: tuple[str, ...] | None = None
    metavar: str | None = None
    nargs: str | None = None
    switch: bool = False
    default_text: str | None = None
    output: bool = True
    vector: int = 0
    check: Callable[[Any], None] | None = None
    keywords: Mapping[str, Callable[[Any], Any]] = dataclasses.field(
        default_factory=lambda: _NO_KEYWORDS)
    keyed_at_default: bool = True

    @property
    def field_names(self) -> tuple[str, ...]:
        return self.fields or (self.name,)

    def field_values(self, value: Any) -> tuple:
        """The parsed value as one value per field."""
        return tuple(value) if len(self.field_names) > 1 else (value,)

    @property
    def cli_flags(self) -> tuple[str, ...]:
        return ("--" + self.name.replace("_", "-"),) if self.flags is None else self.flags

    def shown_default(self) -> str:
        """The default as the help states it: "1,0.3,0.2", "16", "off"."""
        if self.default_text is not None:
            return self.default_text
        if isinstance(self.default, bool):
            return "on" if self.default else "off"
        if isinstance(self.default, tuple):
            return ",".join(_number_text(x) for x in self.default)
        return _number_text(self.default)


def _number_text(x: Any) -> str:
    return format(x, "g") if isinstance(x, float) else str(x)


# ------------------------------------------------------------- parsers ---
def parse_floats(label: str, n: int | tuple[int, ...] | None, value: Any) -> tuple[float, ...]:
    """n finite numbers from "1,2,3", "1 2 3", a number or a sequence; n may
    be a tuple of the counts allowed (e.g. (2, 3))."""
    counts = (n,) if isinstance(n, int) else n
    what = " or ".join(str(k) for k in counts) if counts else "some"
    if isinstance(value, str):
        parts = [p for p in value.replace(" ", ",").split(",") if p != ""]
    elif isinstance(value, int | float | np.floating | np.integer):
        parts = [value]
    else:
        if isinstance(value, np.ndarray):
            value = value.reshape(-1).tolist()
        try:
            parts = list(value)
        except TypeError:
            raise BakeInputError(f"{label} must be {what} numbers, got {value!r}") from None
    try:
        out = tuple(float(p) for p in parts)
    except (TypeError, ValueError):
        raise BakeInputError(
            f"{label} must be {what} numbers separated by commas, got {value!r}"
        ) from None
    if counts is not None and len(out) not in counts:
        raise BakeInputError(f"{label} must be {what} numbers separated by commas, "
                             f"got {len(out)}")
    if not all(math.isfinite(x) for x in out):
        raise BakeInputError(f"{label} must be finite numbers, got {value!r}")
    return out


def floats(label: str, n: int | tuple[int, ...]) -> Callable[[Any], tuple[float, ...]]:
    """Parser of n finite numbers (n: a count or the counts allowed); errors name `label`."""
    return functools.partial(parse_floats, label, n)


def _one_float(label: str, value: Any) -> float:
    return parse_floats(label, 1, value)[0]


def number(label: str) -> Callable[[Any], float]:
    """Parser of one finite number."""
    return functools.partial(_one_float, label)


def parse_choice(label: str, allowed: Iterable[str], value: Any) -> str:
    """One of `allowed` (case-insensitive), else BakeInputError naming them."""
    allowed = tuple(allowed)
    text = str(value).lower()
    if text not in allowed:
        raise BakeInputError(f"unknown {label} {text!r}: use {', '.join(allowed)}")
    return text


def choice(label: str, allowed: Iterable[str]) -> Callable[[Any], str]:
    """Parser of one of `allowed`."""
    return functools.partial(parse_choice, label, tuple(allowed))


def did_you_mean(names: list[str], known) -> str:
    """'; did you mean X?' for the first of `names` close to a `known` one
    (difflib), else ''."""
    import difflib

    for name in names:
        close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.75)
        if close:
            return f"; did you mean {close[0]}?"
    return ""


def flag(value: Any) -> bool:
    """Parser of an on/off value."""
    return bool(value)


# --------------------------------------------------------------- table ---
class ParamTable:
    """A tuple of Params and what derives from it.

    owners: parameter name -> the patterns that use it; a parameter not in
    it is core (used by every bake).
    """

    def __init__(self, params: Sequence[Param], owners: Mapping[str, frozenset] | None = None):
        self.params = tuple(params)
        self.owners = dict(owners or {})
        seen: dict[str, str] = {}
        for p in self.params:
            names = (p.name, *p.field_names, *p.keywords,
                     *(_flag_key(f) for f in p.cli_flags))
            for key in dict.fromkeys(names):
                if seen.setdefault(key, p.name) != p.name:
                    raise ValueError(f"parameter {p.name!r}: {key!r} is also {seen[key]!r}'s")
        self.by_name = {p.name: p for p in self.params}

    # -- the dataclass
    def dataclass_fields(self) -> list[tuple[str, Any, Any]]:
        """[(field, annotation, dataclasses.field)] in table order."""
        out = []
        for p in self.params:
            types = p.type if len(p.field_names) > 1 else (p.type,)
            for name, typ, default in zip(p.field_names, types, p.field_values(p.default),
                                          strict=True):
                out.append((name, typ, dataclasses.field(default=default)))
        return out

    def make_dataclass(self, name: str, base: type, module: str) -> type:
        """A frozen dataclass with one field per table field, methods from `base`."""
        cls = dataclasses.make_dataclass(name, self.dataclass_fields(), bases=(base,),
                                         frozen=True)
        cls.__module__ = module  # so it pickles by name (make_dataclass's module= is 3.12+)
        cls.__doc__ = base.__doc__
        return cls

    # -- keywords
    def keywords(self) -> frozenset[str]:
        """Every keyword make_params accepts."""
        return frozenset(k for p in self.params for k in (p.name, *p.keywords))

    def parse(self, kwargs: Mapping[str, Any]) -> dict[str, Any]:
        """Loose keyword values (None = not given) -> {field: parsed value}."""
        unknown = set(kwargs) - self.keywords()
        if unknown:
            raise BakeInputError(f"unknown bake parameter(s): {', '.join(sorted(unknown))}"
                                 + did_you_mean(sorted(unknown), self.keywords()))
        given = {k: v for k, v in kwargs.items() if v is not None}
        out: dict[str, Any] = {}
        for p in self.params:
            if p.name in given:
                out.update(zip(p.field_names, p.field_values(p.parse(given[p.name])),
                               strict=True))
        for p in self.params:  # single-field keywords override the whole parameter
            for key, parse in p.keywords.items():
                if key in given:
                    out[key] = parse(given[key])
        return out

    def check(self, obj: Any) -> None:
        """Run every parameter's range checks on obj's fields, in table order."""
        for p in self.params:
            if p.check is not None:
                values = tuple(getattr(obj, f) for f in p.field_names)
                p.check(values if len(values) > 1 else values[0])

    # -- the command line
    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """One flag per parameter that has one; help ends "(default X)".

        Every flag defaults to None (not given), so make_params applies the
        table's default: it is written in this table and nowhere else."""
        for p in self.params:
            if not p.cli_flags:
                continue
            help_text = f"{p.help} (default {p.shown_default()})"
            if p.switch:
                parser.add_argument(*p.cli_flags, dest=p.name, action="store_true",
                                    default=None, help=help_text)
            else:
                parser.add_argument(*p.cli_flags, dest=p.name, default=None, nargs=p.nargs,
                                    metavar=p.metavar, help=help_text)

    def join_vector_values(self, argv: list[str]) -> list[str]:
        """argv with each vector flag and the numbers after it made one
        ``--flag=n,n,n`` token. argparse reads "-2,0,4" (and "-1e-3") after a
        flag as another option, so negative numbers need the "=" form; this
        gives it to both the comma form and the separate-numbers form."""
        vectors = {f for p in self.params if p.nargs == "+" for f in p.cli_flags}
        out: list[str] = []
        i = 0
        while i < len(argv):
            tok = argv[i]
            i += 1
            if tok not in vectors:
                out.append(tok)
                continue
            values = []
            while i < len(argv) and _NUMBERS.fullmatch(argv[i]):
                values.append(argv[i])
                i += 1
            out.append(f"{tok}={','.join(values)}" if values else tok)
        return out

    def keywords_from_namespace(self, ns: argparse.Namespace) -> dict[str, Any]:
        """Parsed CLI flags -> make_params keywords (flags not given: left out)."""
        out = {}
        for p in self.params:
            value = getattr(ns, p.name, None) if p.cli_flags else None
            if value is None:
                continue
            out[p.name] = ",".join(value) if isinstance(value, list) else value
        return out

    # -- manifests
    def manifest_keys(self) -> frozenset[str]:
        """Manifest option names: the parameter names."""
        return frozenset(p.name for p in self.params)

    def manifest_aliases(self) -> dict[str, str]:
        """Flag spellings that differ from the name ("16bit" -> "png16")."""
        return {_flag_key(f): p.name for p in self.params for f in p.cli_flags
                if _flag_key(f) != p.name}

    # -- keys
    def output_key(self, obj: Any, pattern: str) -> dict[str, Any]:
        """{field: JSON-able value} of every parameter that changes the output
        of a bake with `pattern`: core ones and that pattern's own."""
        key: dict[str, Any] = {}
        for p in self.params:
            owners = self.owners.get(p.name)
            if not p.output or (owners is not None and pattern not in owners):
                continue
            values = tuple(getattr(obj, f) for f in p.field_names)
            if not p.keyed_at_default and values == p.field_values(p.default):
                continue
            for f, v in zip(p.field_names, values, strict=True):
                key[f] = list(v) if isinstance(v, tuple) else v
        return key


def _flag_key(flag_text: str) -> str:
    return flag_text.lstrip("-").replace("-", "_")


# ------------------------------------------------------ kernel vectors ---
def vector_layout(params: Iterable[Param], prefix: str) -> dict[str, int]:
    """-D defines for an argument vector: ``PREFIX<NAME>`` = offset of each
    vector parameter, in order, and ``PREFIX COUNT`` = its length."""
    out, offset = {}, 0
    for p in params:
        if p.vector:
            out[f"{prefix}{p.name.upper()}"] = offset
            offset += p.vector
    out[f"{prefix}COUNT"] = offset
    return out


def pack_vector(obj: Any, params: Iterable[Param]) -> np.ndarray:
    """(COUNT,) float64: the vector parameters' values in vector_layout's order
    (at least one element: OpenCL has no empty buffer)."""
    slots = [p for p in params if p.vector]
    parts = [np.ravel(np.asarray(getattr(obj, p.name), np.float64)) for p in slots]
    for p, part in zip(slots, parts, strict=True):
        if part.size != p.vector:
            raise ValueError(f"{p.name}: {part.size} numbers for a vector slot of {p.vector}")
    return np.concatenate(parts) if parts else np.zeros(1)
