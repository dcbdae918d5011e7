"""`bake bench`: a tiny sweep through the real CLI writes the three files,
with rows that hold what the issue asks for and errors that make sense."""

import csv
import json
import os

import pytest
from PIL import Image

from baker.cli import main


def test_tiny_bench_writes_json_csv_png(tmp_path):
    out = tmp_path / "bench"
    rc = main(["bench", "--out", str(out), "--meshes", "plane-rotated,plane",
               "--resolutions", "48", "--methods", "none,analytic,ssaa:2,adaptive:2",
               "--lighting", "none,vertex", "--runs", "2", "--light-samples", "2", "--quiet",
               "--patterns", "brick,brick3d"])
    assert rc == 0
    doc = json.loads((out / "bench.json").read_text())
    rows = doc["rows"]
    assert len(rows) == 2 * 4 * 2 * 2
    by3 = {(r["method"], r["mesh"], r["lighting"]): r["error"] for r in rows
           if r["pattern"] == "brick3d"}
    assert by3[("analytic", "plane-rotated", "none")]["max"] < 0.5  # exact in 3D too
    assert by3[("adaptive:2", "plane", "vertex")] == by3[("ssaa:2", "plane", "vertex")]
    assert "analytic" in doc["pareto"]["rmse"]["brick3d, none"]
    rows = [r for r in rows if r["pattern"] == "brick"]
    for r in rows:
        assert set(r["seconds"]) == {"load", "unwrap", "raster", "shade", "gutter", "write"}
        assert r["seconds_total"] > 0 and r["kernel_build_seconds"] >= 0
        assert set(r["error"]) == {"max", "p99_9", "rmse"}
        assert r["texels"] > 500 and r["resolution"] == 48 and r["runs"] == 2
        assert r["error"]["max"] >= r["error"]["p99_9"] >= 0
    by = {(r["method"], r["mesh"], r["lighting"]): r["error"] for r in rows}
    for mesh in ("plane", "plane-rotated"):
        for lt in ("none", "vertex"):
            assert by[("analytic", mesh, lt)]["rmse"] < 0.2 * by[("none", mesh, lt)]["rmse"]
            assert by[("adaptive:2", mesh, lt)] == by[("ssaa:2", mesh, lt)]
    # the unlit truth is exact and so is analytic: well under a code value
    assert by[("analytic", "plane-rotated", "none")]["max"] < 0.5
    assert "analytic" in doc["pareto"]["rmse"]["none"]
    with open(out / "bench.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 2 * len(rows) and {"brick", "brick3d"} == {t["pattern"] for t in table}
    assert {"method", "mesh", "resolution", "seconds_shade", "seconds_total",
            "kernel_build_seconds", "error_max", "error_p99_9", "error_rmse"} <= set(table[0])
    with Image.open(out / "bench.png") as img:
        assert img.format == "PNG" and img.size[0] > 400 and img.size[1] > 300


def test_bench_bad_arguments_exit_2(tmp_path, capsys):
    assert main(["bench", "--out", str(tmp_path), "--meshes", "teapot"]) == 2
    assert "teapot" in capsys.readouterr().err
    assert main(["bench", "--out", str(tmp_path), "--methods", "ssaa:x"]) == 2


@pytest.mark.slow  # 12 s: three patterns swept, each against its twin (CI runs the tiny bench)
def test_bench_puts_pattern_files_on_the_plot_against_their_twins(tmp_path):
    """A pattern file is a row like a built-in, its error against its NumPy
    twin's truth: the closed-form integral for stripes (analytic exact, well
    under a code value), the twin sampled densely for the planks (colour
    form: analytic skipped, adaptive as ssaa, both far below none)."""
    import os

    ex = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples",
                      "patterns")
    out = tmp_path / "bench"
    rc = main(["bench", "--out", str(out), "--meshes", "plane-rotated", "--resolutions", "48",
               "--methods", "none,analytic,ssaa:4,adaptive:4", "--lighting", "none,vertex",
               "--runs", "1", "--light-samples", "2", "--quiet", "--patterns",
               f"{ex}/stripes.cl,{ex}/planks.cl"])
    assert rc == 0
    doc = json.loads((out / "bench.json").read_text())
    by = {(os.path.basename(r["pattern"]), r["method"], r["lighting"]): r["error"]
          for r in doc["rows"]}
    assert by[("stripes.cl", "analytic", "none")]["max"] < 0.5
    assert by[("stripes.cl", "analytic", "vertex")]["rmse"] < 0.2 * by[("stripes.cl", "none",
                                                                        "vertex")]["rmse"]
    assert ("planks.cl", "analytic", "none") not in by
    for lt in ("none", "vertex"):
        # the colour form's constant texels: one colour, not the mean of 16 equal ones
        # (float32 rounding of that mean: 1e-3 code values)
        ad, ss = by[("planks.cl", "adaptive:4", lt)], by[("planks.cl", "ssaa:4", lt)]
        assert all(abs(ad[k] - ss[k]) < 1e-3 for k in ss)
        assert by[("planks.cl", "ssaa:4", lt)]["rmse"] < 0.5 * by[("planks.cl", "none",
                                                                   lt)]["rmse"]
    assert "stripes.cl, none" in doc["pareto"]["rmse"]


def test_compile_package_writes_the_bytecode_an_install_has(tmp_path, monkeypatch):
    # the benches' whole processes import baker as an installed copy does:
    # every module's bytecode is there before they are timed, whatever
    # PYTHONDONTWRITEBYTECODE says (compileall writes it regardless)
    import importlib.util
    import sys

    import baker
    import baker.bench as bench

    monkeypatch.setattr(sys, "pycache_prefix", str(tmp_path))  # written here, not in the tree
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    assert bench.compile_package()
    root = os.path.dirname(baker.__file__)
    for name in ("cli.py", "bake.py", os.path.join("unwrap", "project.py")):
        assert os.path.isfile(importlib.util.cache_from_source(os.path.join(root, name)))
