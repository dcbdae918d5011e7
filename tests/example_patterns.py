"""The pattern files of examples/patterns/ as the conformance suite takes
them: each .cl loaded as a user's pattern is (baker/patterns/_file.py), with
its NumPy twin (the .py beside it) attached."""

from __future__ import annotations

import importlib.util
import os

from baker.patterns import PATTERNS
from baker.patterns._file import load

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FOLDER = os.path.join(ROOT, "examples", "patterns")
NAMES = sorted(f[:-3] for f in os.listdir(FOLDER) if f.endswith(".cl"))
PREFIX = "examples/"  # the suite's name of an example: examples/hex


def path(name: str) -> str:
    return os.path.join(FOLDER, name + ".cl")


def twin(name: str):
    spec = importlib.util.spec_from_file_location(f"example_twin_{name}",
                                                  os.path.join(FOLDER, name + ".py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def value(name: str) -> str:
    """The ``pattern`` value of a suite name: an example's path, else the name."""
    return path(name[len(PREFIX):]) if name.startswith(PREFIX) else name


def get(name: str):
    """The pattern of a suite name, an example with its twin attached."""
    if not name.startswith(PREFIX):
        return PATTERNS[name]
    short = name[len(PREFIX):]
    pattern = load(path(short))
    if getattr(pattern, "twin", None) is None:
        pattern.attach_twin(twin(short))
    return pattern


def suite_names() -> list[str]:
    return sorted(PATTERNS) + [PREFIX + n for n in NAMES]
