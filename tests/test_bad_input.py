"""Bad input: exit status 2, one line on stderr, nothing created or changed.

Every case runs ``baker.cli.main(argv)`` in-process (fast) in a fresh folder
that already holds an output file (``out.png`` and its ``out.obj``).  Each
must exit 2 with exactly one stderr line ``bake: error: ...`` containing the
expected fragment, leave the folder's listing unchanged (no new or temporary
file) and the earlier outputs byte-for-byte untouched.  Two cases also run
through a real subprocess (``python -m baker.cli`` and the ``bake`` entry
point) to prove that no traceback escapes.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from baker.cli import main

GOOD_OBJ = """v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
vt 0.05 0.05
vt 0.95 0.05
vt 0.95 0.95
vt 0.05 0.95
vn 0 0 1
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""

PLY_HEADER = (
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
)


def _binary_box_ply() -> bytes:
    return trimesh.exchange.ply.export_ply(trimesh.creation.box(), encoding="binary")


def _binary_box_stl() -> bytes:
    return trimesh.exchange.stl.export_stl(trimesh.creation.box())


# name -> file contents (str or bytes); written into the case's folder
MESH_FILES = {
    "good.obj": GOOD_OBJ,
    "empty.obj": "",
    "garbage.obj": "\x00\x01\x02 this is not a mesh \x7f\n",
    "garbage.ply": "this is not a ply file\n",
    "garbage.glb": "not a glb at all",
    "truncated.ply": _binary_box_ply()[:-40],
    "truncated.stl": _binary_box_stl()[:-70],
    "cut_mid_face.obj": GOOD_OBJ.replace("vn 0 0 1\n", "vn 0 0 1\nv 2 0 0\n") + "f 5",
    "short.stl": _binary_box_stl()[:50],
    "header_only.ply": _binary_box_ply()[:100],
    "mesh.xyz": GOOD_OBJ,
    "noext": GOOD_OBJ,
    "points.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
    "lines.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\n",
    "points.ply": PLY_HEADER.replace("element face 1\nproperty list uchar int vertex_indices\n",
                                     "") + "0 0 0\n1 0 0\n0 1 0\n",
    "degenerate.obj": "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\nf 1 1 2\n",
    "nan.obj": "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "inf.obj": "v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n",
    "range.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
    "range.ply": PLY_HEADER + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
}

SINGULAR = ",".join(["1,0,0,0", "0,1,0,0", "0,0,0,-5", "0,0,0,1"])
PROJECTIVE = ",".join(["1,0,0,0", "0,1,0,0", "0,0,1,-5", "0,0,1,0"])
NAN_MV = ",".join(["nan,0,0,0", "0,1,0,0", "0,0,1,-5", "0,0,0,1"])

# (case id, argv after the mesh (OUT = the output path), mesh name, message fragment)
CASES = [
    # ------------------------------------------------------------ mesh files
    ("missing file", [], "missing.obj", "mesh file not found"),
    ("directory", [], "adir.obj", "is a directory"),
    ("empty file", [], "empty.obj", "mesh file is empty"),
    ("garbage obj", [], "garbage.obj", "holds no mesh data"),
    ("garbage ply", [], "garbage.ply", "corrupt, truncated"),
    ("garbage glb", [], "garbage.glb", "corrupt, truncated"),
    ("truncated ply", [], "truncated.ply", "corrupt, truncated"),
    # a binary STL cut short: what is wrong with the file, not what trimesh's
    # ASCII fallback met ("No module named 'charset_normalizer'")
    ("truncated stl", [], "truncated.stl", "its header says 12 triangles (684 bytes), "
     "the file has 614 bytes"),
    ("stl shorter than its header", [], "short.stl", "too short for a binary STL"),
    # an OBJ cut off mid-face: refused, the rest of the file is lost (issue 23)
    ("obj cut off mid-face", [], "cut_mid_face.obj", "cut off mid-face (its last line 'f 5'"),
    ("ply header only", [], "header_only.ply", "corrupt, truncated"),
    ("unknown extension", [], "mesh.xyz", "unsupported mesh format '.xyz'"),
    ("no extension", [], "noext", "unsupported mesh format '(no extension)'"),
    ("points only obj", [], "points.obj", "only points or lines"),
    ("lines only obj", [], "lines.obj", "only points or lines"),
    ("points only ply", [], "points.ply", "only points or lines"),
    ("only degenerate faces", [], "degenerate.obj", "every face is degenerate"),
    ("nan coordinates", [], "nan.obj", "NaN or infinite coordinates"),
    ("inf coordinates", [], "inf.obj", "NaN or infinite coordinates"),
    ("indices out of range obj", [], "range.obj", "corrupt, truncated"),
    ("indices out of range ply", [], "range.ply", "face indices out of range"),
    # ------------------------------------------------------------ resolution
    ("resolution 0", ["--resolution", "0"], "good.obj", "at least 1x1"),
    ("resolution negative", ["--resolution", "-16"], "good.obj", "at least 1x1"),
    ("resolution 0 height", ["--resolution", "64x0"], "good.obj", "at least 1x1"),
    ("resolution text", ["--resolution", "big"], "good.obj", "resolution must be N or WxH"),
    ("resolution nan", ["--resolution", "nan"], "good.obj", "resolution must be N or WxH"),
    ("resolution float", ["--resolution", "12.5"], "good.obj", "resolution must be N or WxH"),
    ("resolution absurd", ["--resolution", "1000000"], "good.obj", "too large"),
    ("resolution absurd area", ["--resolution", "65536x65537"], "good.obj", "too large"),
    ("margin negative", ["--margin", "-1"], "good.obj", "margin must be between"),
    # ------------------------------------------------------------ pattern
    ("brick-pct above 1", ["--brick-pct", "1.5,0.5"], "good.obj", "brick-pct must be fractions"),
    ("brick-pct below 0", ["--brick-pct", "0.5,-0.1"], "good.obj", "brick-pct must be fractions"),
    ("brick-pct nan", ["--brick-pct", "nan,0.5"], "good.obj", "brick-pct must be finite"),
    ("brick-pct one number", ["--brick-pct", "0.5"], "good.obj",
     "brick-pct must be 2 or 3 numbers"),
    ("brick-size zero", ["--brick-size", "0,0.1"], "good.obj",
     "brick-size must be numbers > 0"),
    ("brick-size negative", ["--brick-size", "0.3,-0.1"], "good.obj",
     "brick-size must be numbers > 0"),
    ("brick-size absurd", ["--brick-size", "1e-300,0.1"], "good.obj", "between 1e-09 and 1e+09"),
    ("brick-size inf", ["--brick-size", "inf,0.1"], "good.obj", "brick-size must be finite"),
    ("brick-size three for brick", ["--brick-size", "0.3,0.1,0.1"], "good.obj",
     "takes two numbers (X,Y) for --pattern brick"),
    ("brick3d pct four numbers", ["--pattern", "brick3d", "--brick-pct", "0.5,0.5,0.5,0.5"],
     "good.obj", "brick-pct must be 2 or 3 numbers"),
    ("pattern-scale zero", ["--pattern-scale", "0"], "good.obj", "pattern-scale must be in"),
    ("pattern-matrix projective", ["--pattern-matrix", "1,0,0,0,0,1,0,0,0,0,1,0,0,0,1,1"],
     "good.obj", "pattern-matrix's last row must be 0,0,0,1"),
    ("pattern-matrix short", ["--pattern-matrix", "1,0,0"], "good.obj",
     "pattern-matrix must be 16 numbers"),
    ("bricks-across negative", ["--bricks-across", "-2"], "good.obj", "bricks-across must be in"),
    ("frame unknown", ["--frame", "book"], "good.obj", "unknown --frame 'book'"),
    ("frame auto with modelview", ["--frame", "auto", "--modelview",
                                   "1,0,0,0,0,1,0,0,0,0,1,-4,0,0,0,1"], "good.obj",
     "give --modelview or --frame auto, not both"),
    ("colour two numbers", ["--brick-color", "1,0"], "good.obj", "brick-color must be 3 numbers"),
    ("colour four numbers", ["--mortar-color", "1,0,0,1"], "good.obj",
     "mortar-color must be 3 numbers"),
    ("colour text", ["--brick-color", "red"], "good.obj", "brick-color must be 3 numbers"),
    ("colour nan", ["--mortar-color", "nan,0,0"], "good.obj", "mortar-color must be finite"),
    ("colour inf", ["--brick-color", "1,inf,0"], "good.obj", "brick-color must be finite"),
    ("colour negative", ["--brick-color", "1,-0.5,0"], "good.obj", "must not be negative"),
    # ------------------------------------------------------------ light, modelview
    ("light two numbers", ["--light-position", "0,4"], "good.obj",
     "light-position must be 3 numbers"),
    ("light nan", ["--light-position", "0,nan,4"], "good.obj", "light-position must be finite"),
    ("light inf", ["--light-position", "0,0,-inf"], "good.obj", "light-position must be finite"),
    ("modelview 15 numbers", ["--modelview", ",".join(["1"] * 15)], "good.obj",
     "modelview must be 16 numbers"),
    ("modelview nan", ["--modelview", NAN_MV], "good.obj", "modelview must be finite"),
    ("modelview singular", ["--modelview", SINGULAR], "good.obj", "singular"),
    ("modelview zero", ["--modelview", ",".join(["0"] * 15 + ["1"])], "good.obj", "singular"),
    ("modelview projective", ["--modelview", PROJECTIVE], "good.obj", "last row must be 0,0,0,1"),
    ("specular nan", ["--specular", "nan"], "good.obj", "specular must be finite"),
    ("specular above 1", ["--specular", "2"], "good.obj", "specular must be in [0, 1]"),
    ("shininess negative", ["--shininess", "-1"], "good.obj", "shininess must be in"),
    # ------------------------------------------------------------ modes
    ("unknown aa", ["--aa", "fancy"], "good.obj", "unknown --aa 'fancy'"),
    ("aa bad count", ["--aa", "ssaa:x"], "good.obj", "needs a whole number"),
    ("unknown lighting", ["--lighting", "phong"], "good.obj", "unknown lighting 'phong'"),
    ("unknown uv", ["--uv", "magic"], "good.obj", "unknown --uv"),
    ("unknown precision", ["--precision", "fp16"], "good.obj", "unknown --precision"),
    ("unknown output", ["--outputs", "color,depth"], "good.obj", "unknown output(s) depth"),
    ("unknown flag", ["--bogus"], "good.obj", "unrecognized arguments: --bogus"),
    ("no --out", None, "good.obj", "the following arguments are required: --out"),
    # ------------------------------------------------------------ outputs
    # (a missing output folder is made, issue 10; one under a file cannot be)
    ("output folder under a file", ["--out", "{dir}/good.obj/deeper/out.png"], "good.obj",
     "is a file, not a folder"),
    ("output folder is a file", ["--out", "{dir}/good.obj/out.png"], "good.obj",
     "is a file, not a folder"),
    ("output folder unwritable", ["--out", "/proc/baker-out.png"], "good.obj",
     "choose another --out folder"),
    ("mesh-out folder unwritable", ["--mesh-out", "/proc/baker-out.obj"], "good.obj",
     "choose another --mesh-out folder"),
    ("preview folder unwritable", ["--preview", "/proc/baker-look.png"], "good.obj",
     "choose another --preview folder"),
    ("output path is a folder", ["--out", "{dir}/adir.obj"], "good.obj", "is a directory"),
    ("output extension jpg", ["--out", "{dir}/out.jpg"], "good.obj",
     "unknown extension '.jpg'"),
    ("output extension none", ["--out", "{dir}/out"], "good.obj", "unknown extension '(none)'"),
    ("mesh-out extension", ["--mesh-out", "{dir}/out.fbx"], "good.obj",
     "unknown extension '.fbx'"),
    ("mesh-out folder under a file", ["--mesh-out", "{dir}/good.obj/x/out.obj"], "good.obj",
     "is a file, not a folder"),
    ("mesh-out over the input", ["--out", "{dir}/good.png"], "good.obj",
     "would overwrite the input mesh"),
    ("mesh-out over the input, explicit", ["--mesh-out", "{dir}/good.obj"], "good.obj",
     "would overwrite the input mesh"),
    ("uv keep without uvs", ["--uv", "keep"], "points_free.obj", "has no UVs to keep"),
]

MESH_FILES["points_free.obj"] = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nf 1 2 3\n"

PREVIOUS = {"out.png": b"\x89PNG earlier bake, not to be touched", "out.obj": b"# earlier\n"}


def _setup(folder) -> None:
    for name, data in MESH_FILES.items():
        mode = "wb" if isinstance(data, bytes) else "w"
        with open(os.path.join(folder, name), mode) as fh:
            fh.write(data)
    os.mkdir(os.path.join(folder, "adir.obj"))
    for name, data in PREVIOUS.items():
        with open(os.path.join(folder, name), "wb") as fh:
            fh.write(data)


def _listing(folder) -> dict:
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in files + dirs:
            path = os.path.join(root, name)
            out[os.path.relpath(path, folder)] = os.path.getsize(path)
    return out


def _argv(folder, extra, mesh) -> list[str]:
    argv = [os.path.join(folder, mesh)]
    if extra is None:  # no --out at all
        return argv
    extra = [a.replace("{dir}", str(folder)) for a in extra]
    if "--out" not in extra:
        argv += ["--out", os.path.join(folder, "out.png")]
    return argv + extra + ["--resolution", "32"] * ("--resolution" not in extra)


@pytest.mark.parametrize("case,extra,mesh,fragment", CASES, ids=[c[0] for c in CASES])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, case, extra, mesh, fragment):
    _setup(tmp_path)
    before = _listing(tmp_path)
    rc = main(_argv(tmp_path, extra, mesh))
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert rc == 2, f"{case}: exit {rc}, stderr {captured.err!r}"
    assert len(lines) == 1, f"{case}: stderr is not one line: {captured.err!r}"
    assert lines[0].startswith("bake: error: ")
    assert fragment in lines[0], f"{case}: {lines[0]!r} lacks {fragment!r}"
    assert "Traceback" not in captured.err and captured.out == ""
    assert _listing(tmp_path) == before, f"{case}: files were created or changed"
    for name, data in PREVIOUS.items():
        with open(os.path.join(tmp_path, name), "rb") as fh:
            assert fh.read() == data, f"{case}: {name} was modified"


def test_case_table_covers_every_listed_input():
    """The issue's list, each by the case ids that cover it (guards against a
    case being deleted from the table without noticing)."""
    ids = {c[0] for c in CASES}
    needed = [
        "missing file", "directory", "empty file", "garbage obj", "truncated ply",
        "unknown extension", "points only obj", "lines only obj", "only degenerate faces",
        "nan coordinates", "inf coordinates", "indices out of range ply", "resolution 0",
        "resolution negative", "resolution text", "resolution absurd", "brick-pct above 1",
        "brick-pct below 0", "brick-size zero", "brick-size negative", "colour two numbers",
        "colour nan", "light two numbers", "light nan", "modelview 15 numbers",
        "modelview nan", "modelview singular", "unknown aa", "unknown lighting",
        "output folder under a file", "output folder unwritable", "output extension jpg",
    ]
    assert not [n for n in needed if n not in ids]


def _run(cmd, folder):
    env = dict(os.environ)
    env.pop("BAKER_DEBUG", None)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=folder, env=env)


@pytest.mark.parametrize("how", ["python -m baker.cli", "bake entry point"])
def test_subprocess_bad_input_has_no_traceback(tmp_path, how):
    _setup(tmp_path)
    before = _listing(tmp_path)
    if how == "bake entry point":
        exe = shutil.which("bake", path=os.path.dirname(sys.executable)) or shutil.which("bake")
        if exe is None:
            pytest.skip("the bake entry point is not installed")
        cmd = [exe, "truncated.ply", "--out", "out.png"]
        fragment = "corrupt, truncated"
    else:
        cmd = [sys.executable, "-m", "baker.cli", "good.obj", "--out", "out.png",
               "--modelview", SINGULAR]
        fragment = "singular"
    proc = _run(cmd, tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("bake: error: ") and fragment in lines[0]
    assert "Traceback" not in proc.stderr
    assert _listing(tmp_path) == before


def test_repairable_problems_are_repaired_with_a_warning(tmp_path, capsys):
    """Duplicate vertices, degenerate faces among good ones and missing normals
    are repaired, each with a warning line, and the bake succeeds."""
    lines = ["v -1 -1 0", "v 1 -1 0", "v 1 1 0", "v -1 1 0", "v -1 -1 0", "v 1 1 0",
             "v 3 3 0", "f 1 2 3", "f 5 6 4", "f 1 3 7", "f 2 2 3"]
    path = tmp_path / "fixable.obj"
    path.write_text("\n".join(lines) + "\n")
    out = tmp_path / "fixed.png"
    rc = main([str(path), "--out", str(out), "--resolution", "32", "--margin", "2",
               "--no-mesh-out"])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "bake: warning: merged 2 duplicate vertices" in err
    assert "bake: warning: dropped 2 degenerate (zero-area) triangles" in err
    assert "bake: warning: the mesh has no normals; computed smooth" in err
    assert out.exists()
    import OpenImageIO as oiio

    img = oiio.ImageBuf(str(out)).get_pixels(oiio.FLOAT)
    assert np.all(np.isfinite(img)) and img.max() > 0
