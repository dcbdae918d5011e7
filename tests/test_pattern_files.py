"""A user's pattern file (--pattern PATH.cl, docs/patterns.md): its header,
its parameters, its mistakes said as the user's, its keys by content, the
batch and the entry points.  The examples' pixels against their twins are
the conformance suite's (tests/test_pattern_conformance.py)."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import types

import numpy as np
import pytest
from test_batch import make_manifest, temp_files
from test_cache import write_grid_obj

from baker import bake
from baker.batch import run_batch
from baker.cli import main as cli_main
from baker.errors import BakeInputError
from baker.params import make_params

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLES = os.path.join(ROOT, "examples", "patterns")
STRIPES = os.path.join(EXAMPLES, "stripes.cl")
HEX = os.path.join(EXAMPLES, "hex.cl")
TORUS = os.path.join(ROOT, "meshes", "torus.obj")

GREY = """/* A flat colour.
 * @dim 2
 * @param level float 0.5 [0, 1] grey level
 * @feature 1
 */
inline real3 pattern_colour(real3 p, __constant real *P)
{
    BODY
}
"""


def grey(folder, body="return (real3)(P[P_LEVEL], P[P_LEVEL], P[P_LEVEL]);", name="grey.cl"):
    path = os.path.join(folder, name)
    with open(path, "w") as fh:
        fh.write(GREY.replace("BODY", body))
    return path


def run_cli(argv, capsys):
    code = cli_main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def plane_obj(folder):
    path = os.path.join(folder, "plane.obj")
    write_grid_obj(path, n=3)
    return path


# ------------------------------------------------------ header and params ---
def test_help_pattern_lists_the_header_without_compiling(capsys):
    code, out, err = run_cli(["--pattern", HEX, "--help-pattern"], capsys)
    assert code == 0 and err == ""
    for name, default in (("spacing", "0.2"), ("grout", "0.02"), ("tile", "0.18,0.42,0.55")):
        line = next(ln for ln in out.splitlines() if ln.split()[:1] == [name])
        assert default in line
    assert "colour" in out and "adaptive:N" in out and "analytic" not in out
    code, out, _ = run_cli(["--pattern", STRIPES, "--help-pattern"], capsys)
    assert code == 0 and "analytic" in out


def test_params_parse_default_and_refuse_by_name():
    p = make_params(pattern=STRIPES, param=["period=0.5", "colour_a=1,0,0"])
    assert dict(p.param) == {"period": 0.5, "fill": 0.5, "colour_a": (1.0, 0.0, 0.0),
                             "colour_b": (0.93, 0.9, 0.82)}
    assert make_params(pattern=STRIPES, param={"fill": 0.25}).param[1] == ("fill", 0.25)
    bad = [(["fill=2"], "parameter fill must be in [0, 1]"),
           (["colour_a=1,0"], "parameter colour_a (colour) takes 3"),
           (["period=wide"], "parameter period (float) takes one"),
           (["colour_a=0,0,300"], "parameter colour_a must be in [0, 1]"),
           (["width=1"], "param width: stripes.cl declares no such parameter"),
           (["fill"], "param takes NAME=VALUE")]
    for given, message in bad:
        with pytest.raises(BakeInputError, match=message.replace("(", r"\(").replace(")", r"\)")
                           .replace("[", r"\[").replace("]", r"\]")):
            make_params(pattern=STRIPES, param=given)
    with pytest.raises(BakeInputError, match="param sets a parameter of a pattern FILE.cl"):
        make_params(param=["period=1"])


def test_bad_headers_are_refused_with_file_and_line(tmp_path):
    cases = [("@param width size 1", ":2: parameter width: type 'size'"),
             ("@param width float 5 [0, 1] w", ":2: default: parameter width must be in"),
             ("@period 1, 0", ":2: @period takes three"),
             ("@wobble 3", ":2: unknown header line @wobble")]
    for line, message in cases:
        path = tmp_path / "h.cl"
        path.write_text(f"/*\n * {line}\n * @feature 1\n */\n"
                        "inline real3 pattern_colour(real3 p, __constant real *P) { return p; }\n")
        with pytest.raises(BakeInputError, match=message.replace("[", r"\[")):
            make_params(pattern=str(path))
    path.write_text("/* @dim 2\n */\ninline real3 pattern_colour(real3 p, __constant real *P)"
                    " { return p; }\n")
    with pytest.raises(BakeInputError, match="needs @feature"):
        make_params(pattern=str(path))
    path.write_text("/* @feature 1 */\ninline real pattern_point(real3 p, __constant real *P)"
                    " { return 1; }\n")
    with pytest.raises(BakeInputError, match="defines neither pattern_colour"):
        make_params(pattern=str(path))


def test_analytic_and_smooth_are_refused_for_a_pattern_without_them():
    for aa in ("analytic", "smooth"):
        with pytest.raises(BakeInputError, match=f"aa {aa}: hex.cl has no pattern_{aa}"):
            make_params(pattern=HEX, aa=aa)
    make_params(pattern=STRIPES, aa="analytic")  # built from the pulse-train helpers


# -------------------------------------------------------------- mistakes ---
def test_a_compile_error_names_the_users_file_and_line(tmp_path, capsys):
    path = grey(str(tmp_path), body="return (real3)(P[P_LEVEL], undeclared_thing, 0);")
    out = tmp_path / "out"
    code, stdout, err = run_cli([plane_obj(str(tmp_path)), "--out", str(out / "t.png"),
                                 "--uv", "keep", "--resolution", "32", "--pattern", path],
                                capsys)
    assert code == 2
    line = err.strip().splitlines()
    assert len(line) == 1 and line[0].startswith(f"bake: error: {path}:8:")
    assert "undeclared_thing" in line[0]
    assert not out.exists() or os.listdir(out) == []


def test_a_non_finite_colour_is_refused_before_anything_is_written(tmp_path, capsys):
    path = grey(str(tmp_path), body="real v = p.x > (real)0 ? sqrt(-P[P_LEVEL]) : (real)0.5;\n"
                "    return (real3)(v, v, v);")
    out = tmp_path / "out"
    for ext in ("png", "exr"):
        code, _, err = run_cli([plane_obj(str(tmp_path)), "--out", str(out / f"t.{ext}"),
                                "--uv", "keep", "--resolution", "32", "--pattern", path],
                               capsys)
        assert code == 2, err
        assert "grey.cl: the pattern returned a non-finite colour (nan, nan, nan) at texel (" in err
        assert len(err.strip().splitlines()) == 1
        assert not out.exists() or os.listdir(out) == []
    # level 0: sqrt(-0) = -0, finite: the same file bakes
    code, _, err = run_cli([plane_obj(str(tmp_path)), "--out", str(out / "t.png"), "--uv",
                            "keep", "--resolution", "32", "--pattern", path, "--param",
                            "level=0", "--quiet"], capsys)
    assert code == 0, err


def _hang(folder):
    return grey(folder, name="hang.cl", body="""real v = (real)0.5;
    while (P[P_LEVEL] > (real)0)  /* never ends for level > 0 */
        v = v * (real)0.999 + (real)0.001;
    return (real3)(v, v, v);""")


def test_ctrl_c_stops_a_pattern_that_never_returns(tmp_path):
    """SIGINT once the bake's files are staged (the shade runs next): exit
    130 at once, nothing left behind (the shade waits for the device by
    polling, so the interrupt lands while the kernel runs)."""
    path = _hang(str(tmp_path))
    out = tmp_path / "out"
    out.mkdir()
    cmd = [sys.executable, "-m", "baker.cli", plane_obj(str(tmp_path)), "--out",
           str(out / "t.png"), "--uv", "keep", "--resolution", "32", "--pattern", path]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while not os.listdir(out) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert os.listdir(out), "the bake never staged its files"
        time.sleep(1.0)  # into the shade kernel, which does not return
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and err.strip() == "bake: interrupted"
    assert os.listdir(out) == []


@pytest.mark.slow
def test_a_batch_jobs_timeout_stops_a_pattern_that_never_returns(tmp_path):
    os.makedirs(tmp_path / "meshes")
    write_grid_obj(tmp_path / "meshes" / "m.obj", n=3)
    _hang(str(tmp_path))
    grey(str(tmp_path))
    jobs = [{"mesh": "meshes/m.obj", "out": "out/hang.png", "pattern": "hang.cl", "timeout": 5},
            {"mesh": "meshes/m.obj", "out": "out/ok.png", "pattern": "grey.cl"}]
    rep = run_batch(make_manifest(str(tmp_path), jobs), jobs=2, cache=False)
    hang, ok = rep["jobs"]
    assert hang["status"] == "failed" and hang["error"] == "timed out after 5 s", hang
    assert ok["status"] == "baked"
    assert not [f for f in os.listdir(tmp_path / "out") if f.startswith("hang")]
    # the killed worker's staged files, if any, are only its own (the next
    # batch sweeps a dead writer's temporaries)
    left = [os.path.basename(f) for f in temp_files(str(tmp_path))]
    assert all(f.startswith(".hang.tmp-") for f in left), left
    for pid in {int(f.split("-")[1]) for f in left}:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


# -------------------------------------------------------- keys by content ---
def test_output_key_holds_the_parameters_and_the_content_not_the_path(tmp_path):
    copy = tmp_path / "stripes.cl"
    shutil.copy(STRIPES, copy)
    a, b = make_params(pattern=STRIPES), make_params(pattern=str(copy))
    assert a.output_key() == b.output_key()  # moved, same content: same key
    key = a.output_key()
    assert key["pattern"] == "stripes.cl" and len(key["pattern_digest"]) == 16
    assert key["param"]["period"] == 0.2 and "brick_size" not in key
    assert make_params(pattern=STRIPES, param=["fill=0.3"]).output_key() != key
    copy.write_text(copy.read_text().replace("0.75,0.22,0.17", "0.7,0.22,0.17"))
    assert make_params(pattern=str(copy)).output_key()["pattern_digest"] != key["pattern_digest"]


def test_a_bake_compiles_the_text_its_params_were_made_with(tmp_path):
    """The file edited between make_params and the bake: the bake is of the
    version its params (and so its keys) say, not of the file now."""
    mesh = plane_obj(str(tmp_path))
    path = grey(str(tmp_path))
    params = make_params(pattern=path, param=["level=0.25"], lighting="none", resolution=32,
                         uv="keep")
    grey(str(tmp_path), body="return (real3)(1, 0, 0);")
    first = bake(mesh, None, params=params).color
    later = bake(mesh, None, pattern=path, lighting="none", resolution=32, uv="keep").color
    covered = first[..., 3] > 0
    np.testing.assert_allclose(first[covered][:, :3], 0.25)
    red = np.broadcast_to([1.0, 0.0, 0.0], (int(covered.sum()), 3))
    np.testing.assert_allclose(later[covered][:, :3], red)


def manifest_with_params(folder, jobs):
    """make_manifest, its param = {...} written as TOML inline tables."""
    import re

    path = make_manifest(folder, jobs)
    with open(path) as fh:
        text = fh.read()
    text = re.sub(r'^param = \{(.*)\}$',
                  lambda m: "param = {" + re.sub(r'"(\w+)": ', r"\1 = ", m.group(1)) + "}",
                  text, flags=re.MULTILINE)
    with open(path, "w") as fh:
        fh.write(text)
    return path


def test_batch_pattern_file_relative_to_the_manifest_rebakes_on_change(tmp_path, capsys):
    os.makedirs(tmp_path / "meshes")
    os.makedirs(tmp_path / "patterns")
    write_grid_obj(tmp_path / "meshes" / "m.obj", n=3)
    shutil.copy(STRIPES, tmp_path / "patterns" / "stripes.cl")
    jobs = [{"mesh": "meshes/m.obj", "out": "out/a.exr", "pattern": "patterns/stripes.cl",
             "param": {"period": 0.3}},
            {"mesh": "meshes/m.obj", "out": "out/b.png", "pattern": "patterns/stripes.cl"}]
    manifest = manifest_with_params(str(tmp_path), jobs)

    def statuses():
        assert cli_main(["batch", manifest, "--json"]) == 0
        return [j["status"] for j in json.loads(capsys.readouterr().out)["jobs"]]

    assert statuses() == ["baked", "baked"]
    import OpenImageIO as oiio

    header = json.loads(oiio.ImageInput.open(str(tmp_path / "out" / "a.exr")).spec()
                        .getattribute("baker:params"))
    assert header["param"]["period"] == 0.3 and header["pattern"] == "stripes.cl"
    assert statuses() == ["skipped", "skipped"]
    jobs[1]["fill"] = 0.25  # a pattern file's parameter is a manifest key too
    manifest_with_params(str(tmp_path), jobs)
    assert statuses() == ["skipped", "baked"]
    del jobs[1]["fill"]
    jobs[1]["param"] = {"fill": 0.25}  # the same value in the param table: the same key
    manifest_with_params(str(tmp_path), jobs)
    assert statuses() == ["skipped", "skipped"]
    src = tmp_path / "patterns" / "stripes.cl"
    src.write_text(src.read_text().replace("0.75,0.22,0.17", "0.7,0.22,0.17"))
    assert statuses() == ["baked", "baked"]
    assert statuses() == ["skipped", "skipped"]


# ----------------------------------------------------------- entry points ---
def test_an_entry_point_registers_a_pattern_by_name(monkeypatch):
    import importlib.metadata

    from patterns import checker

    import baker.patterns as registry

    module = types.ModuleType("plugin_checker")
    module.__dict__.update({k: v for k, v in vars(checker).items() if not k.startswith("__")})
    module.__file__, module.NAME = checker.__file__, "plugchecker"

    class EntryPoint:
        name, value = "plugchecker", "plugin_checker:pattern"

        def load(self):
            return module

    monkeypatch.setattr(importlib.metadata, "entry_points",
                        lambda group=None: [EntryPoint()] if group == registry.ENTRY_POINT_GROUP
                        else [])
    monkeypatch.setattr(registry, "_ENTRY_POINTS_LOADED", False)
    try:
        p = make_params(pattern="plugchecker")
        assert p.pattern == "plugchecker" and registry.PATTERNS["plugchecker"] is module
    finally:
        registry.PATTERNS.pop("plugchecker", None)


# -------------------------------------------------------------- 3D domain ---
SOLID = """/* A solid checkerboard of cubes, colour form, reading x, y and z.
 * @dim 3
 * @param cube float 0.25 [1e-6, 1e6] a cube's side
 * @feature cube
 * @period 2 * cube, 2 * cube, 2 * cube
 */
inline real3 pattern_colour(real3 p, __constant real *P)
{
    real3 c = floor(p / P[P_CUBE]);
    real odd = fmod(fabs(c.x + c.y + c.z), (real)2);
    return odd > (real)0.5 ? (real3)(0.9, 0.2, 0.1) : (real3)(0.1, 0.3, 0.8);
}
"""


class SolidTwin:
    @staticmethod
    def colour(q, v):
        c = np.floor(q / v["cube"])
        odd = np.fmod(np.abs(c.sum(axis=1)), 2.0) > 0.5
        return np.where(odd[:, None], [0.9, 0.2, 0.1], [0.1, 0.3, 0.8])


@pytest.mark.parametrize("aa", ["none", "ssaa:3", "adaptive:3"])
def test_a_3d_colour_pattern_matches_its_twin(device, tmp_path, aa):
    """A 3D pattern written from docs/patterns.md alone (no may_cross:
    adaptive is ssaa), on a plane tilted out of z = 0 so z varies: kernel
    (float32) against the float64 twin within 2e-4 on texels whose samples
    sit off the cubes' faces by 1e-5 (float32 and float64 may put such a
    sample on either side)."""
    from test_aa import bake_tile, plane, rotation_uv, tilt_matrix

    from baker.patterns._file import load
    from baker.reference.kernels import shade_reference
    from baker.reference.truth import texel_footprints

    path = tmp_path / "solid.cl"
    path.write_text(SOLID)
    load(str(path)).attach_twin(SolidTwin)  # the twin shade_reference calls
    mesh = plane(rotation_uv(21), tilt=tilt_matrix(50, 30))
    params = make_params(pattern=str(path), aa=aa, lighting="texel", margin=2)
    _, ext, got = bake_tile(device, mesh, params, 64, margin=2)
    ref = shade_reference(mesh, ext, params)["color"]
    m = ext != 0
    fp = texel_footprints(mesh, ext, params)
    n = params.aa_samples
    offs = (np.arange(n) + 0.5) / n - 0.5 if n > 1 else [0.0]
    near = np.zeros(len(fp["c"]), bool)
    for t in offs:
        for s in offs:
            q = fp["c"] + s * fp["a"] + t * fp["b"]
            r = q / 0.25
            near |= (np.abs(r - np.round(r)) < 1e-5 * np.maximum(1, np.abs(r))).any(axis=1)
    err = np.abs(got[m] - ref[m]).max(axis=1)
    assert not ((err > 2e-4) & ~near).any(), err.max()
    assert near.mean() < 0.05
    assert np.ptp(fp["c"][:, 2]) > 0.5  # z varies: the third axis is read
    assert len(np.unique(np.round(ref[m][:, 0], 3))) > 5  # both colours, and mixes


@pytest.mark.parametrize("aa", ["none", "analytic", "adaptive:3"])
def test_the_brick_as_a_pattern_file_bakes_the_builtin_brick_bit_for_bit(aa):
    """examples/patterns/brickwork.cl is kernels/brick.cl with a header (the
    same functions and vector layout, the vector path too): the same pixels,
    bit for bit, so a pattern file costs the filter nothing."""
    kw = dict(aa=aa, resolution=128, lighting="texel")
    built_in = bake(TORUS, None, **kw)
    from_file = bake(TORUS, None, pattern=os.path.join(EXAMPLES, "brickwork.cl"), **kw)
    np.testing.assert_array_equal(from_file.color, built_in.color)
    assert np.ptp(built_in.color[..., 0]) > 0.5
