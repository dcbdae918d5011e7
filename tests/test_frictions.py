"""What a new user hit (issue 10): each test failed on the code before the fix."""

from __future__ import annotations

import os
import shutil

from conftest import MESHES

from baker.cli import main
from baker.mesh import build_mesh

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"


def test_exact_duplicate_faces_are_dropped_with_a_count(tmp_path, capsys):
    # f 1 2 3 twice and once rotated (3 1 2: the same triangle, same winding);
    # 3 2 1 is its back face (a double-sided model) and stays
    obj = tmp_path / "dup.obj"
    obj.write_text(TRI + "f 1 2 3\nf 1 2 3\nf 3 1 2\nf 3 2 1\nf 2 3 4\n")
    assert main([str(obj), "--out", str(tmp_path / "d.png"), "--resolution", "32"]) == 0
    err = capsys.readouterr().err
    assert "dropped 2 exact duplicate triangles" in err
    text = (tmp_path / "d.obj").read_text()
    assert sum(line.startswith("f ") for line in text.splitlines()) == 3


def test_duplicate_faces_at_intake_keep_file_order():
    import numpy as np

    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    md = build_mesh(pos, np.array([[1, 2, 3], [0, 1, 2], [1, 2, 3], [2, 3, 1]]))
    assert md.faces.tolist() == [[1, 2, 3], [0, 1, 2]]
    assert any("dropped 2 exact duplicate" in w for w in md.warnings)


def test_bad_face_index_is_one_plain_sentence(tmp_path, capsys):
    obj = tmp_path / "bad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    assert main([str(obj), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "IndexError" not in err and "vertex the file does not have" in err


def test_a_txt_mesh_is_refused_with_a_warm_cache_too(tmp_path, capsys):
    """Inputs are validated before the cache: a .txt copy of a cached mesh
    (same bytes, same key) used to bake from the cache and exit 0."""
    mesh = tmp_path / "plane.obj"
    shutil.copy(os.path.join(MESHES, "plane.obj"), mesh)
    cache = str(tmp_path / "cache")
    args = ["--resolution", "32", "--cache-dir", cache, "--quiet"]
    assert main([str(mesh), "--out", str(tmp_path / "a.png"), *args]) == 0
    txt = tmp_path / "plane.txt"
    shutil.copy(mesh, txt)
    capsys.readouterr()
    assert main([str(txt), "--out", str(tmp_path / "b.png"), *args]) == 2
    assert "unsupported mesh format '.txt'" in capsys.readouterr().err
    assert not (tmp_path / "b.png").exists()


def test_a_mostly_unlit_bake_says_so_once(tmp_path, capsys):
    plane = os.path.join(MESHES, "plane.obj")
    assert main([plane, "--out", str(tmp_path / "lit.png"), "--resolution", "32"]) == 0
    assert "no light" not in capsys.readouterr().err
    # turned 180 degrees about y: the plane faces away from the light
    away = "-1,0,0,0,0,1,0,0,0,0,-1,-5,0,0,0,1"
    assert main([plane, "--out", str(tmp_path / "dark.png"), "--resolution", "32",
                 f"--modelview={away}"]) == 0
    err = capsys.readouterr().err
    assert err.count("get no light") == 1
    assert "--lighting none" in err and "--light-position" in err
    assert main([plane, "--out", str(tmp_path / "albedo.png"), "--resolution", "32",
                 f"--modelview={away}", "--lighting", "none"]) == 0
    assert "no light" not in capsys.readouterr().err
