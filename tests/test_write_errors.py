"""A write the system refuses (no space left, a file-size limit, a quota, an
I/O error): the bake stops with exit status 5 and one line naming the file
and the cause, its temporary files removed, earlier files untouched; in a
batch the job fails with that line and the batch goes on.

The refusal is real here: a file-size limit (RLIMIT_FSIZE, as `ulimit -f`
sets; Python ignores SIGXFSZ, so writes past it fail with EFBIG) on a
subprocess, since a test cannot count on mounting a small file system."""

from __future__ import annotations

import errno
import glob
import json
import os
import resource
import subprocess
import sys

import numpy as np
import pytest
from test_batch import make_manifest
from test_cache import write_grid_obj

from baker.errors import BakeInternalError, BakeWriteError
from baker.io.files import as_write_error, write_error

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TORUS = os.path.join(ROOT, "meshes", "torus.obj")  # its OBJ is ~1 MB
PLANE = os.path.join(ROOT, "meshes", "plane.obj")  # ~10 kB
# bytes a file may grow to under the limit (PoCL's compiler writes files of
# about a megabyte as it builds a kernel: they stay within it)
LIMIT = 2 << 20
# a hang (the encoder thread waiting on OpenEXR after a failed write) must
# fail the test rather than stall the suite; a bake stops well within this
HANG = 120


def _limited(limit: int):
    def preexec():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.getrlimit(
            resource.RLIMIT_FSIZE)[1]))
    return preexec


def run_bake(args, limit=None, cwd=None):
    """`bake ARGS` in a fresh interpreter (under a file-size limit if given)."""
    return subprocess.run([sys.executable, "-m", "baker.cli", *args], capture_output=True,
                          text=True, timeout=HANG, cwd=cwd,
                          preexec_fn=None if limit is None else _limited(limit))


def temps(folder) -> list[str]:
    return [p for p in glob.glob(os.path.join(folder, "**", ".*"), recursive=True)
            if ".tmp-" in p or ".baker-probe-" in p]


@pytest.fixture
def warm(tmp_path):
    """A bake unlimited first, so the kernels are built and cached (their
    binaries exceed the limit)."""
    def bake(*args):
        r = run_bake([*args, "--no-cache", "--quiet"], cwd=tmp_path)
        assert r.returncode == 0, r.stderr
    return bake


@pytest.mark.parametrize("ext,size", [(".exr", ["--resolution", "2048", "--float"]),
                                      pytest.param(".tif", ["--resolution", "4096", "--16bit"],
                                                   marks=pytest.mark.slow),
                                      pytest.param(".png", ["--resolution", "4096", "--16bit"],
                                                   marks=pytest.mark.slow)])
def test_a_texture_past_the_file_size_limit_stops_with_exit_5(tmp_path, warm, ext, size):
    out = tmp_path / "out"
    warm(TORUS, "--out", str(tmp_path / f"warm{ext}"), "--resolution", "64",
         *size[2:], "--no-mesh-out")
    os.makedirs(out)
    (out / f"t{ext}").write_bytes(b"earlier")  # an earlier bake's file
    r = run_bake([TORUS, "--out", str(out / f"t{ext}"), *size, "--no-mesh-out",
                  "--no-cache"], limit=LIMIT, cwd=tmp_path)
    assert r.returncode == 5, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(out / f"t{ext}") in lines[0] and "EFBIG" in lines[0], lines[0]
    assert "internal error" not in lines[0] and "Traceback" not in r.stderr
    assert (out / f"t{ext}").read_bytes() == b"earlier"
    assert temps(tmp_path) == []


def test_a_uv_mesh_past_the_file_size_limit_names_the_mesh(tmp_path, warm):
    out = tmp_path / "out"
    grid = write_grid_obj(tmp_path / "grid.obj", n=150)  # its UV mesh: ~4.5 MB
    warm(grid, "--out", str(tmp_path / "warm.png"), "--resolution", "64", "--uv", "keep",
         "--no-mesh-out")
    os.makedirs(out)
    (out / "t.obj").write_text("earlier")
    r = run_bake([grid, "--out", str(out / "t.png"), "--resolution", "64", "--uv", "keep",
                  "--no-cache"], limit=LIMIT, cwd=tmp_path)
    assert r.returncode == 5, r.stderr
    assert str(out / "t.obj") in r.stderr and "EFBIG" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert (out / "t.obj").read_text() == "earlier"
    assert not (out / "t.png").exists()  # the texture is not committed without its mesh
    assert temps(tmp_path) == []


def test_json_reports_the_write_error_with_its_exit_status(tmp_path, warm):
    warm(PLANE, "--out", str(tmp_path / "warm.exr"), "--resolution", "64", "--float",
         "--no-mesh-out")
    r = run_bake([PLANE, "--out", str(tmp_path / "t.exr"), "--resolution", "2048", "--float",
                  "--no-mesh-out", "--no-cache", "--json"], limit=LIMIT, cwd=tmp_path)
    assert r.returncode == 5, r.stderr
    doc = json.loads(r.stdout)
    assert doc["exit"] == 5 and "t.exr" in doc["error"]


@pytest.mark.slow
def test_a_batch_job_past_the_limit_fails_with_the_line_and_the_batch_goes_on(tmp_path):
    # (the warm-up writes a UV mesh of the torus beside it; the batch's are apart)
    os.makedirs(tmp_path / "out")
    manifest = make_manifest(tmp_path, [
        {"mesh": TORUS, "out": "out/big.exr", "resolution": 2048, "float": True,
         "no_mesh_out": True},
        {"mesh": PLANE, "out": "out/small.png", "resolution": 64},
    ], defaults={"uv": "auto"})
    for mesh, ext in ((TORUS, ".exr"), (PLANE, ".png")):
        warm = run_bake([mesh, "--out", str(tmp_path / f"warm{ext}"), "--resolution", "64",
                         "--no-cache", "--quiet"])
        assert warm.returncode == 0, warm.stderr
    r = subprocess.run([sys.executable, "-m", "baker.cli", "batch", manifest, "--json",
                        "--no-cache"], capture_output=True, text=True, timeout=HANG,
                       preexec_fn=_limited(LIMIT))
    assert r.returncode == 3, r.stderr
    jobs = {os.path.basename(j["out"]): j for j in json.loads(r.stdout)["jobs"]}
    assert jobs["small.png"]["status"] == "baked", jobs
    assert jobs["big.exr"]["status"] == "failed"
    assert jobs["big.exr"]["error"].startswith("cannot write "), jobs["big.exr"]["error"]
    assert "big.exr" in jobs["big.exr"]["error"] and "EFBIG" in jobs["big.exr"]["error"]
    assert not (tmp_path / "out" / "big.exr").exists()
    assert temps(tmp_path / "out") == []


class _RefusingOutput:
    """An OpenImageIO output whose first write fails, as on a full disk."""

    def __init__(self):
        self.writes = 0

    def write_scanlines(self, *args):
        self.writes += 1
        return False

    def geterror(self):
        return "File output failed."

    def close(self):
        return True


def test_no_row_reaches_the_writer_after_a_failed_write(tmp_path):
    # OpenEXR never returns from a write after a failed one: the rows queued
    # behind the failure must not be handed to it (the bake hung there)
    from baker.io.textures import _ImageFile

    f = _ImageFile(str(tmp_path / "t.exr"), 16, 64, ["R", "G", "B", "A"], "half", {})
    f.out.close()
    f.out = fake = _RefusingOutput()
    rows = np.zeros((16, 16, 4), np.float16)
    with pytest.raises(BakeInternalError):
        for r0 in range(0, 64, 16):
            f.write_rows(r0, rows, wait=False)
        f.close()
    assert fake.writes == 1


@pytest.mark.parametrize("code,words", [(errno.ENOSPC, "no space left"),
                                        (errno.EFBIG, "file too large"),
                                        (errno.EDQUOT, "quota"),
                                        (errno.EIO, "input/output error")])
def test_each_refusal_is_a_write_error_naming_file_and_cause(code, words):
    exc = as_write_error(OSError(code, os.strerror(code)), "/x/t.obj")
    assert isinstance(exc, BakeWriteError)
    assert str(exc).startswith("cannot write /x/t.obj: ") and words in str(exc)
    assert errno.errorcode[code] in str(exc)


def test_other_errors_are_not_write_errors():
    assert as_write_error(OSError(errno.EBADF, "bad"), "/x/t.obj") is None
    assert as_write_error(ValueError("no"), "/x/t.obj") is None
    assert "the system refused" in str(write_error("/x/t.exr", None))


def test_an_injected_full_disk_while_writing_the_obj_exits_5(tmp_path, monkeypatch, capsys):
    from baker.cli import main
    from baker.io import mesh_writers

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(mesh_writers, "mtl_text", full)
    (tmp_path / "t.obj").write_text("earlier")
    code = main([PLANE, "--out", str(tmp_path / "t.png"), "--resolution", "32",
                 "--no-cache"])
    err = capsys.readouterr().err
    assert code == 5, err
    assert f"cannot write {tmp_path / 't.obj'}: no space left" in err
    assert (tmp_path / "t.obj").read_text() == "earlier"
    assert not (tmp_path / "t.png").exists() and temps(tmp_path) == []
