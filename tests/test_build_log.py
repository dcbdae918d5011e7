"""Quiet by default: a cold kernel build says nothing on stderr (no pyopencl
CompilerWarning, no compiler lines); `--verbose` shows the build log and the
`--json` report keeps it (`build_log`), for `bake` and `bake batch`.

The cold builds run in fresh processes with empty PoCL and pyopencl caches
(a warm build loads a binary and has nothing to say)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from test_batch import make_manifest
from test_cache import write_grid_obj

from baker.device import build_log, quiet_compiler

NOISE = ("CompilerWarning", "compiler output", "generated.")


def cold_env(tmp_path, name):
    """Environment for a process that must build every kernel from source."""
    env = dict(os.environ)
    env.update(POCL_CACHE_DIR=str(tmp_path / f"pocl-{name}"),
               BAKER_CACHE_DIR=str(tmp_path / f"cache-{name}"))
    env.pop("PYOPENCL_COMPILER_OUTPUT", None)
    return env


def bake_cli(args, env):
    return subprocess.run([sys.executable, "-m", "baker.cli", *args], env=env,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    folder = tmp_path_factory.mktemp("grid")
    write_grid_obj(folder / "g.obj", n=3)
    return folder


def test_cold_bake_is_quiet_and_json_keeps_the_log(tmp_path, grid):
    """No --verbose: stderr holds only the bake's own lines; the report's
    build_log has what the compiler said, per program."""
    run = bake_cli([str(grid / "g.obj"), "--out", str(tmp_path / "t.png"), "--resolution", "32",
                    "--uv", "keep", "--no-cache", "--json"], cold_env(tmp_path, "a"))
    assert run.returncode == 0, run.stderr
    assert not any(n in run.stderr for n in NOISE), run.stderr
    assert "build log" not in run.stderr
    report = json.loads(run.stdout)
    assert report["kernel_build_seconds"] > 0  # it was a cold build
    logs = report["build_log"]
    if not logs:
        pytest.skip("this OpenCL compiler said nothing while building (nothing to keep)")
    assert all(set(e) == {"program", "log"} and e["log"].strip() for e in logs)
    assert all(e["program"].endswith(".cl") for e in logs)


@pytest.mark.slow
def test_cold_batch_verbose_shows_the_log(tmp_path, grid):
    """bake batch --verbose --json: each baked job's record keeps its build
    log (built in a worker process), stderr shows it, and no warning."""
    os.makedirs(tmp_path / "m")
    write_grid_obj(tmp_path / "m" / "g.obj", n=3)
    manifest = make_manifest(str(tmp_path), [{"mesh": "m/g.obj", "out": "out/a.png"}])
    run = bake_cli(["batch", manifest, "--json", "--verbose"], cold_env(tmp_path, "b"))
    assert run.returncode == 0, run.stderr
    assert not any(n in run.stderr for n in NOISE), run.stderr
    job = json.loads(run.stdout)["jobs"][0]
    assert job["status"] == "baked"
    if not job["build_log"]:
        pytest.skip("this OpenCL compiler said nothing while building (nothing to show)")
    for entry in job["build_log"]:
        assert f"bake: build log of {entry['program']} (job {job['out']}):" in run.stderr
        assert entry["log"] in run.stderr


def test_cold_bake_verbose_shows_the_log(tmp_path, grid):
    """bake --verbose --quiet: the build log on stderr, each program's whole."""
    run = bake_cli([str(grid / "g.obj"), "--out", str(tmp_path / "t.png"), "--resolution", "32",
                    "--uv", "keep", "--no-cache", "--verbose", "--quiet", "--json"],
                   cold_env(tmp_path, "c"))
    assert run.returncode == 0, run.stderr
    logs = json.loads(run.stdout)["build_log"]
    if not logs:
        pytest.skip("this OpenCL compiler said nothing while building (nothing to show)")
    for entry in logs:
        assert f"bake: build log of {entry['program']}:\n{entry['log']}" in run.stderr
    assert "CompilerWarning" not in run.stderr


def test_quiet_compiler_drops_only_clang_counts(capfd):
    """What lands on fd 2 during a build comes back after it, less clang's
    "N warnings generated." lines (the diagnostics are in the build log)."""
    with quiet_compiler():
        os.write(2, b"6 warnings generated.\nanother thread's line\n")
        os.write(2, b"1 warning and 2 errors generated.\n2 errors generated.\n")
        sys.stderr.write("python's own\n")
    err = capfd.readouterr().err
    assert sorted(err.splitlines()) == ["another thread's line", "python's own"]


def test_build_log_marks_a_callers_builds():
    """build_log(len(build_log())) is empty now: a caller sees only the
    builds after its mark (how a bake reports its own)."""
    mark = len(build_log())
    assert build_log(mark) == []
    assert build_log() == build_log(0)


def test_a_bad_mesh_is_reported_while_its_kernels_build(tmp_path):
    """A cold bake builds its kernels on a thread while it loads (the build
    spools the process' stderr): a mesh that fails to load must still say so
    in one line and exit 2, not exit with the line left in the spool."""
    bad = tmp_path / "inf.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv inf 1 0\nf 1 2 3\n")
    run = bake_cli([str(bad), "--out", str(tmp_path / "t.png"), "--no-cache"],
                   cold_env(tmp_path, "bad"))
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [
        f"bake: error: {bad}: 1 vertices have NaN or infinite coordinates; fix or remove them"]
    assert not (tmp_path / "t.png").exists()
