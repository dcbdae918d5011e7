"""Kernel programs are built from self-contained text (device.program_source).

PoCL looks an include up in the process' working directory before any -I
folder, so a user's own baker.h or brick.cl beside their mesh used to be
compiled into the baker's kernels (a segfaulting build, seen from /tmp).
"""

import os
import re
import subprocess
import sys

import pytest

from baker.device import kernel_source, program_source

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KERNEL_FILES = ("baker.h", "builtins.h", "edge.h", "pulse.h", "pulse2.h", "pulse3.h", "brick.cl",
                "brick3d.cl", "shade.cl",
                "raster.cl", "preview.cl", "gutter.cl", "encode.cl", "fill.cl")


def test_program_source_inlines_every_include_with_line_markers():
    src = program_source("shade.cl", {"PATTERN_SOURCE": "brick.cl"})
    assert not re.search(r"^\s*#\s*include", src, re.MULTILINE)
    for name in ("baker.h", "pulse.h", "brick.cl"):
        assert f'#line 1 "{name}"' in src
    # the first line of brick.cl's own text follows its marker
    first = kernel_source("brick.cl").splitlines()[0]
    assert f'#line 1 "brick.cl"\n{first}' in src
    # and shade.cl resumes at the line after its include of the pattern
    lines = kernel_source("shade.cl").splitlines()
    at = next(i for i, t in enumerate(lines) if "BAKER_ANGLE(PATTERN_SOURCE)" in t)
    assert f'#line {at + 2} "shade.cl"\n{lines[at + 1]}' in src


def test_an_include_whose_define_is_missing_is_an_error_only_where_taken():
    src = program_source("preview.cl", {})
    assert '#error "build with -DPATTERN_SOURCE"' in src


@pytest.mark.slow
def test_bake_ignores_kernel_named_files_in_the_working_directory(tmp_path):
    cwd = tmp_path / "work"
    cwd.mkdir()
    for name in KERNEL_FILES:
        (cwd / name).write_text('#error "the user\'s file was compiled"\n')
    env = {**os.environ, "BAKER_CACHE_DIR": str(tmp_path / "cache"),
           "POCL_CACHE_DIR": str(tmp_path / "pocl"), "PYTHONPATH": ROOT}
    out = tmp_path / "t.png"
    proc = subprocess.run([sys.executable, "-m", "baker.cli",
                           os.path.join(ROOT, "meshes", "torus.obj"), "--out", str(out),
                           "--resolution", "64", "--no-cache", "--quiet"],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert out.stat().st_size > 0
