"""The package's import structure, read from the source (nothing is imported).

Every ``import`` and ``from ... import`` counts, at module level or inside a
function: a function-level import hides a cycle from Python's import
machinery, not from a reader.
"""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "baker"

# the pipeline's stages and the modules they use: none may reach the CLI or batch
STAGES = ("baker.io.mesh", "baker.unwrap", "baker.raster", "baker.shade", "baker.gutter",
          "baker.fill", "baker.texel", "baker.io.textures", "baker.io.mesh_writers",
          "baker.colour", "baker.io.files", "baker.paths", "baker.device", "baker.params",
          "baker.cache", "baker.bake", "baker.bands", "baker.notes")
CLI_LAYER = ("baker.cli", "baker.batch")


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _imports(name: str) -> tuple[set[str], set[str]]:
    """(modules of the package, top-level external names) that `name` imports."""
    internal, external = set(), set()
    tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "baker":
                    internal.add(_longest_module(alias.name))
                else:
                    external.add(alias.name.split(".")[0])
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                here = name.split(".") if _is_package(name) else name.split(".")[:-1]
                base_parts = here[: len(here) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base.split(".")[0] != "baker":
                if base != "__future__":
                    external.add(base.split(".")[0])
                continue
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                internal.add(sub if sub in MODULES else _longest_module(base))
    return internal, external


def _longest_module(dotted: str) -> str:
    parts = dotted.split(".")
    while ".".join(parts) not in MODULES:
        parts.pop()
        assert parts, f"import of an unknown module {dotted}"
    return ".".join(parts)


GRAPH = {m: _imports(m)[0] - {m} for m in MODULES}
EXTERNAL = {m: _imports(m)[1] for m in MODULES}


def _reach(name: str) -> set[str]:
    seen, todo = set(), [name]
    while todo:
        for dep in GRAPH[todo.pop()]:
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return seen


def test_the_graph_sees_function_level_imports():
    assert "OpenImageIO" in EXTERNAL["baker.io.textures"]  # imported inside functions only
    assert "pyopencl" in EXTERNAL["baker.device"]
    assert "baker.cache.entry" in GRAPH["baker.cache.lookup"]


def test_no_import_cycles():
    try:
        tuple(graphlib.TopologicalSorter(GRAPH).static_order())
    except graphlib.CycleError as exc:
        pytest.fail(f"import cycle: {' -> '.join(exc.args[1])}")


@pytest.mark.parametrize("stage", STAGES)
def test_stages_never_import_the_cli_or_batch(stage):
    assert stage in MODULES, f"{stage} moved: update STAGES"
    bad = {m for m in _reach(stage) | {stage} if m.startswith(CLI_LAYER)}
    assert not bad, f"{stage} imports {sorted(bad)}"


def test_only_the_cli_uses_batch_and_nothing_imports_the_cli():
    for m in MODULES:
        if m.startswith(CLI_LAYER):
            continue
        assert "baker.cli" not in GRAPH[m], m
        assert not {d for d in GRAPH[m] if d.startswith("baker.batch")}, m


REFERENCES = sorted(m for m in MODULES if m.startswith("baker.reference"))


def test_the_reference_folder_holds_the_twins():
    assert {"baker.reference.kernels", "baker.reference.truth", "baker.reference.book",
            "baker.reference.gutter", "baker.reference.preview"} <= set(REFERENCES)


@pytest.mark.parametrize("name", REFERENCES)
def test_numpy_twins_never_import_opencl(name):
    for m in _reach(name) | {name}:
        assert "pyopencl" not in EXTERNAL[m], f"{name} reaches pyopencl through {m}"
        assert m != "baker.device", f"{name} reaches the OpenCL device module"
