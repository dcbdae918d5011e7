"""Atomic writes, temporary names and the writers' extension rules."""

import os
import subprocess
import sys

import pytest

from baker.errors import BakeInputError
from baker.io.files import Transaction, atomic_write, sweep_dead_temps, temp_path
from baker.io.mesh_writers import mesh_format
from baker.io.textures import texture_format


def test_temp_path_is_hidden_beside_its_file_and_keeps_the_extension(tmp_path):
    final = str(tmp_path / "wall.exr")
    tmp = temp_path(final)
    assert os.path.dirname(tmp) == str(tmp_path)
    name = os.path.basename(tmp)
    assert name.startswith(".wall.tmp-") and name.endswith(".exr")
    assert f"-{os.getpid()}-" in name
    assert temp_path(final) != tmp


def test_atomic_write_replaces_whole_or_leaves_the_old_file(tmp_path):
    path = tmp_path / "a.json"
    atomic_write(path, "old")
    atomic_write(path, b"new")
    assert path.read_text() == "new"

    def fails(tmp):
        with open(tmp, "w") as fh:
            fh.write("half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        atomic_write(path, fails)
    assert path.read_text() == "new"
    assert os.listdir(tmp_path) == ["a.json"]


def test_transaction_commits_in_order_or_aborts(tmp_path):
    with pytest.raises(RuntimeError), Transaction() as txn:
        for name in ("x.png", "y.obj"):
            with open(txn.stage(str(tmp_path / name)), "w") as fh:
                fh.write(name)
        raise RuntimeError
    assert os.listdir(tmp_path) == []
    with Transaction() as txn:
        with open(txn.stage(str(tmp_path / "x.png")), "w") as fh:
            fh.write("x")
    assert os.listdir(tmp_path) == ["x.png"]


def test_sweep_removes_only_what_dead_writers_left(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    names = {f".a.tmp-{dead.pid}-00000000.png": False,
             f".a.tmp-{os.getpid()}-00000000.png": True,
             f".b.tmp-{dead.pid}-00000000.png": True,   # not matched by the stem glob
             "a.png": True}
    for n in names:
        (tmp_path / n).write_text("x")
    assert sweep_dead_temps(tmp_path, "a") == 1
    assert {n: (tmp_path / n).exists() for n in names} == names
    assert sweep_dead_temps(tmp_path) == 1  # every stem
    assert not (tmp_path / f".b.tmp-{dead.pid}-00000000.png").exists()


def test_extension_rules_live_with_the_writers():
    tx = texture_format("t.TX")
    assert tx.layered and tx.mipmapped and tx.writer_ext == ".tif" and "TIFF" in tx.description
    exr = texture_format("t.exr")
    assert exr.layered and not exr.mipmapped and exr.compression(True) == "zip"
    for ext in (".png", ".tif", ".tiff"):
        assert not texture_format("t" + ext).layered
    glb, obj = mesh_format("m.glb"), mesh_format("m.obj")
    assert glb.embeds_texture and glb.outputs("m.glb") == ["m.glb"]
    assert not obj.embeds_texture and obj.outputs("d/m.obj") == ["d/m.obj", "d/m.mtl"]
    with pytest.raises(BakeInputError, match="use .exr, .png, .tif, .tiff, .tx"):
        texture_format("t.jpg")
    with pytest.raises(BakeInputError, match="use .obj, .glb"):
        mesh_format("m.ply")
