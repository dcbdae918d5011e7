"""What a new user hit (issue 10): each test failed on the code before the fix."""

from __future__ import annotations

import os
import shutil
import time

import pytest
from conftest import MESHES

from baker.cli import main
from baker.io.mesh import build_mesh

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
    # a closed object: about half faces away from any point light, which is no news
    torus = os.path.join(MESHES, "torus.obj")
    assert main([torus, "--out", str(tmp_path / "torus.png"), "--resolution", "64"]) == 0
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


def test_colours_beyond_display_range_are_refused_with_a_hint(tmp_path, capsys):
    out = tmp_path / "c.exr"
    assert main([os.path.join(MESHES, "plane.obj"), "--out", str(out),
                 "--brick-color", "255,80,50"]) == 2
    err = capsys.readouterr().err.strip()
    assert "[0, 1]" in err and "did you mean 1,0.314,0.196?" in err
    assert not out.exists() and not (tmp_path / "c.obj").exists()


def test_half_exr_refuses_values_beyond_half_range(tmp_path, capsys):
    """Positions of a big object overflow half (65504): the check holds for
    the values as stored, so the bake stops with a fix instead of writing inf."""
    import numpy as np
    import OpenImageIO as oiio
    import trimesh

    big = trimesh.creation.box(extents=(2e5, 2e5, 2e5))
    mesh = tmp_path / "big.ply"
    big.export(mesh)
    out = tmp_path / "big.exr"
    args = [str(mesh), "--out", str(out), "--resolution", "32", "--outputs", "position",
            "--brick-size", "1e4,5e3", "--quiet"]
    assert main(args) == 2
    assert "exceed half float's range" in capsys.readouterr().err
    assert not out.exists()
    assert main([*args, "--float"]) == 0
    assert np.isfinite(oiio.ImageBuf(str(out)).get_pixels(oiio.FLOAT)).all()


def test_vector_flags_take_negative_numbers_in_both_forms(tmp_path):
    import OpenImageIO as oiio

    plane = os.path.join(MESHES, "plane.obj")
    forms = {"eq": ["--light-position=-2,0,4"], "comma": ["--light-position", "-2,0,4"],
             "separate": ["--light-position", "-2", "0", "4"],
             "exp": ["--light-position", "-2e0", "0", "4"]}
    pixels = {}
    for name, flags in forms.items():
        out = tmp_path / f"{name}.png"
        assert main([plane, "--out", str(out), "--resolution", "32", "--quiet", *flags]) == 0
        pixels[name] = oiio.ImageBuf(str(out)).get_pixels(oiio.UINT8)
    for name in forms:
        assert (pixels[name] == pixels["eq"]).all(), name


def test_a_missing_output_folder_is_made_and_the_mesh_is_reported_first(tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "t.png"
    assert main([os.path.join(MESHES, "plane.obj"), "--out", str(out), "--resolution", "16",
                 "--quiet"]) == 0
    assert out.exists() and (tmp_path / "new" / "deeper" / "t.obj").exists()
    assert main([str(tmp_path / "none.obj"), "--out", str(tmp_path / "no" / "x.png")]) == 2
    assert "mesh file not found" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()


def test_an_aborted_write_removes_the_folders_it_made(tmp_path):
    from baker.io.files import Transaction

    txn = Transaction()
    tmp = txn.stage(str(tmp_path / "a" / "b" / "f.txt"))
    with open(tmp, "w") as fh:
        fh.write("x")
    txn.abort()
    assert not (tmp_path / "a").exists()


def test_options_a_format_ignores_are_said(tmp_path, capsys):
    plane = os.path.join(MESHES, "plane.obj")
    assert main([plane, "--out", str(tmp_path / "a.exr"), "--resolution", "16", "--16bit"]) == 0
    assert "--16bit does not apply to a .exr texture" in capsys.readouterr().err
    assert main([plane, "--out", str(tmp_path / "a.png"), "--resolution", "16", "--float"]) == 0
    assert "--float does not apply to a .png texture" in capsys.readouterr().err
    assert main([plane, "--out", str(tmp_path / "a.tif"), "--resolution", "16",
                 "--png-compression", "9"]) == 0
    assert "--png-compression does not apply to a .tif texture" in capsys.readouterr().err
    # at its default it is no option given
    assert main([plane, "--out", str(tmp_path / "b.tif"), "--resolution", "16"]) == 0
    assert "png-compression" not in capsys.readouterr().err


def test_out_naming_a_directory_says_so(tmp_path, capsys):
    assert main([os.path.join(MESHES, "plane.obj"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is a directory" in err and "unknown extension" not in err


def test_unwritable_system_folder_is_one_plain_sentence(capsys):
    if not os.path.isdir("/proc"):
        return
    assert main([os.path.join(MESHES, "plane.obj"), "--out", "/proc/x.exr"]) == 2
    err = capsys.readouterr().err
    assert "not writable: /proc" in err and "No such file" not in err


def test_version(capsys):
    from baker.version import __version__

    assert main(["--version"]) == 0
    assert __version__ in capsys.readouterr().out


def test_json_errors_print_a_json_object(tmp_path, capsys):
    import json

    assert main([str(tmp_path / "none.obj"), "--out", str(tmp_path / "x.png"), "--json"]) == 2
    doc = json.loads(capsys.readouterr().out)
    assert doc["exit"] == 2 and "mesh file not found" in doc["error"]


def test_progress_names_every_stage(tmp_path):
    """The terminal line names each stage as it starts (load and unwrap
    included: a 100k-face unwrap used to sit silent), and counts the bands."""
    import io

    import baker
    from baker.progress import StageProgress

    buf = io.StringIO()
    progress = StageProgress(file=buf, refresh=0.01)
    try:
        baker.bake(os.path.join(MESHES, "sphere.obj"), str(tmp_path / "s.png"),
                   resolution=64, uv="unwrap", progress=progress, band_texels=64 * 16)
    finally:
        progress.close()
    text = buf.getvalue()
    for name in ("bake: load", "bake: unwrap", "bake: raster", "bake: shade and write 0/4 bands",
                 "bake: shade and write 3/4 bands", "bake: write 4/4 bands"):
        assert name in text, name


def test_changing_the_device_does_not_rebake_a_batch(tmp_path):
    """Job keys hold what changes the pixels: naming the device re-bakes nothing."""
    from baker.batch import run_batch

    shutil.copy(os.path.join(MESHES, "plane.obj"), tmp_path / "p.obj")
    manifest = tmp_path / "jobs.toml"
    job = '[[job]]\nmesh = "p.obj"\nout = "out/p.png"\nresolution = 32\n'
    manifest.write_text(job)
    assert run_batch(manifest)["baked"] == 1
    manifest.write_text('[defaults]\ndevice = "0:0"\n' + job)
    report = run_batch(manifest)
    assert report["skipped"] == 1 and report["baked"] == 0


def test_ctrl_c_is_exit_130_whatever_exception_it_surfaces_as(monkeypatch, capsys, sigint_raises):
    # an interrupt inside an import can leave a half-initialized module and
    # surface as, e.g., a NameError: still "interrupted", not an internal error
    import signal
    import threading

    from baker import cli

    def interrupted_import(argv):
        try:
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            raise NameError("name '_ndimage_api' is not defined") from None

    monkeypatch.setattr(cli, "run", interrupted_import)
    before = signal.getsignal(signal.SIGINT)
    assert main(["mesh.obj", "--out", "x.png"]) == 130
    assert capsys.readouterr().err.strip() == "bake: interrupted"
    assert signal.getsignal(signal.SIGINT) is before  # the handler is put back
    # a real internal error, with no interrupt, stays one
    monkeypatch.setattr(cli, "run", lambda argv: 1 / 0)
    assert main(["mesh.obj", "--out", "x.png"]) == 1
    assert "internal error: ZeroDivisionError" in capsys.readouterr().err


def test_a_misspelt_option_gets_the_one_it_resembles(tmp_path):
    import baker
    from baker.batch import load_manifest
    from baker.errors import BakeInputError

    with pytest.raises(BakeInputError, match=r"brick_colour; did you mean brick_color\?"):
        baker.bake(f"{MESHES}/torus.obj", None, brick_colour=(1, 0, 0))
    with pytest.raises(BakeInputError, match=r"unknown bake parameter\(s\): zzz$"):
        baker.bake(f"{MESHES}/torus.obj", None, zzz=1)
    (tmp_path / "jobs.toml").write_text('[defaults]\nmargni = 4\n[[job]]\nmesh = "m.obj"\n'
                                        'out = "a.png"\n')
    with pytest.raises(BakeInputError, match=r"unknown option 'margni'; did you mean margin\?"):
        load_manifest(tmp_path / "jobs.toml")
    # nothing close: the list of every option instead
    (tmp_path / "jobs.toml").write_text('[[job]]\nmesh = "m.obj"\nout = "a.png"\nzzz = 1\n')
    with pytest.raises(BakeInputError, match=r"'zzz'; use bake options with _ for - \(aa, "):
        load_manifest(tmp_path / "jobs.toml")


def test_the_unlit_note_names_frame_auto_for_an_object_unlike_the_books(tmp_path, capsys):
    # faces away from the light in both; only the one 20x the book's size,
    # off the origin, is framed differently by --frame auto
    import numpy as np
    import trimesh

    plane = trimesh.load(os.path.join(MESHES, "plane.obj"), force="mesh")
    plane.apply_transform(trimesh.transformations.rotation_matrix(np.pi, [0, 1, 0]))
    plane.export(tmp_path / "away.obj")
    plane.apply_scale(20.0)
    plane.apply_translation([30.0, 0, 0])
    plane.export(tmp_path / "big.obj")
    assert main([str(tmp_path / "away.obj"), "--out", str(tmp_path / "a.png"),
                 "--resolution", "32"]) == 0
    err = capsys.readouterr().err
    assert err.count("get no light") == 1 and "--frame auto" not in err
    assert main([str(tmp_path / "big.obj"), "--out", str(tmp_path / "b.png"),
                 "--resolution", "32"]) == 0
    err = capsys.readouterr().err
    assert err.count("get no light") == 1 and "--frame auto to light it" in err
    # a modelview of one's own: the view was chosen, no --frame hint
    view = "1,0,0,-30,0,1,0,0,0,0,1,-60,0,0,0,1"
    assert main([str(tmp_path / "big.obj"), "--out", str(tmp_path / "c.png"),
                 "--resolution", "32", f"--modelview={view}"]) == 0
    err = capsys.readouterr().err
    assert err.count("get no light") == 1 and "--frame auto" not in err


def test_bricks_too_fine_for_the_texture_are_said_once_with_the_fixes(tmp_path, capsys):
    # the bundled plane (2 units) at 64^2: a brick row is ~4.5 texels; scaled
    # 100x it is 0.05 texels, which no texture shows; --bricks-across fits them
    import trimesh

    plane = os.path.join(MESHES, "plane.obj")
    assert main([plane, "--out", str(tmp_path / "a.png"), "--resolution", "64"]) == 0
    assert "brick row" not in capsys.readouterr().err
    big = trimesh.load(plane, force="mesh")
    big.apply_scale(100.0)
    big.export(tmp_path / "big.obj")
    assert main([str(tmp_path / "big.obj"), "--out", str(tmp_path / "b.png"),
                 "--resolution", "64"]) == 0
    err = capsys.readouterr().err
    assert err.count("brick row spans") == 1 and "--bricks-across N" in err
    assert main([str(tmp_path / "big.obj"), "--out", str(tmp_path / "c.png"),
                 "--resolution", "64", "--bricks-across", "8"]) == 0
    assert "brick row" not in capsys.readouterr().err


def test_bricks_larger_than_the_object_are_said_with_the_fixes(tmp_path, capsys):
    # a bolt 0.01 across wears one blotch of a 0.3-unit brick: the twin of
    # the too-fine note; --bricks-across sizes the bricks to it
    import trimesh

    bolt = trimesh.creation.cylinder(radius=0.004, height=0.01)
    bolt.export(tmp_path / "bolt.ply")
    args = [str(tmp_path / "bolt.ply"), "--out", str(tmp_path / "b.png"), "--resolution", "64"]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert err.count("larger than the whole object") == 1 and "--bricks-across N" in err
    assert "a brick (0.3 pattern units)" in err and "(0.01 across)" in err
    assert main([*args, "--bricks-across", "3"]) == 0
    assert "larger than the whole object" not in capsys.readouterr().err
    plane = os.path.join(MESHES, "plane.obj")  # the book's objects: no note
    assert main([plane, "--out", str(tmp_path / "p.png"), "--resolution", "64"]) == 0
    assert "larger than the whole object" not in capsys.readouterr().err
