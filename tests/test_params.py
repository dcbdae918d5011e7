"""The parameter table and what derives from it (baker/params.py,
baker/param_table.py), the pattern registry (baker/patterns/) and the
host <-> kernel constants (baker/abi.py).

These check the derivations, not values: each would fail if a flag, a
manifest key, a field or a key were written by hand beside the table and
drifted from it.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import subprocess
import sys
import types

import numpy as np
import pytest

from baker import abi, cli, params, patterns
from baker.batch.keys import job_key
from baker.batch.manifest import ALIASES, PARAM_KEYS, Job
from baker.device import kernel_source
from baker.errors import BakeInputError
from baker.param_table import Param, number
from baker.paths import kernel_dir
from baker.patterns import brick
from baker.shade import LIGHT_PREFIX, light_vector, shade_defines
from baker.texel import SUBPIXEL

# what 0.1.0 wrote into EXR headers (baker:params) and hashed into job keys
RELEASED_OUTPUT_KEYS = [
    "aa", "aa_samples", "alpha", "brick_color", "brick_pct", "brick_size", "half", "height",
    "light_position", "lighting", "margin", "modelview", "mortar_color", "outputs", "png16",
    "precision", "raw", "shininess", "specular", "uv", "width",
]


def build_parser() -> argparse.ArgumentParser:
    """The `bake MESH ...` subcommand's parser."""
    top = cli.build_parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["bake"]


def help_entries() -> dict[str, str]:
    """flag -> its help text, from `bake --help` (argparse's own formatting)."""
    parser = build_parser()
    out = {}
    for action in parser._actions:  # the parser's own record of what it added
        for flag in action.option_strings:
            out[flag] = " ".join((action.help or "").split())
    return out


def test_every_flag_of_the_table_is_on_the_cli_with_its_default():
    entries = help_entries()
    text = " ".join(build_parser().format_help().split())
    for p in params.TABLE.params:
        for flag in p.cli_flags:
            assert flag in entries, flag
            assert entries[flag].endswith(f"(default {p.shown_default()})"), (flag, entries[flag])
            assert flag in text


def test_cli_defaults_are_the_tables_not_argparse():
    """No flag given: no keyword, so make_params applies the table's default."""
    args = build_parser().parse_args(["m.obj", "--out", "o.exr"])
    assert params.keywords_from_args(args) == {}
    p = params.make_params(**params.keywords_from_args(args))
    for field, _type, spec in params.TABLE.dataclass_fields():
        assert getattr(p, field) == spec.default, field


def test_namespace_to_keywords_round_trip():
    argv = ["m.obj", "--out", "o.exr", "--resolution", "64x32", "--brick-size", "0.2", "0.1",
            "--16bit", "--float", "--aa", "ssaa:3", "--device", "0:0"]
    kw = params.keywords_from_args(build_parser().parse_args(argv))
    assert kw == {"resolution": "64x32", "brick_size": "0.2,0.1", "png16": True, "float": True,
                  "aa": "ssaa:3", "device": "0:0"}
    p = params.make_params(**kw)
    assert (p.width, p.height, p.brick_size, p.png16, p.half, p.aa, p.aa_samples) == (
        64, 32, (0.2, 0.1), True, False, "ssaa", 3)


def test_dataclass_fields_are_the_tables():
    fields = [f for f, _, _ in params.TABLE.dataclass_fields()]
    declared = [f for p in params.TABLE.params for f in p.field_names]
    assert fields == declared
    assert [f.name for f in dataclasses.fields(params.BakeParams)] == declared


def test_manifest_keys_are_the_table():
    # but a pattern file's digest, which is read from the file, never given
    assert set(PARAM_KEYS) == {p.name for p in params.TABLE.params} - {"pattern_digest"}
    assert ALIASES == {"16bit": "png16"}
    # every alias is a flag spelling of a table entry
    for alias, name in ALIASES.items():
        assert f"--{alias.replace('_', '-')}" in params.TABLE.by_name[name].cli_flags


def test_output_key_holds_what_changes_the_output_and_never_the_device():
    p = params.make_params(device="0:0", unwrap_timeout=10)
    key = p.output_key()
    assert "device" not in key and "unwrap_timeout" not in key
    assert sorted(key) == RELEASED_OUTPUT_KEYS  # EXR headers stay what 0.1.0 wrote
    # parameters added since are left out while at their defaults
    expected = {f for q in params.TABLE.params if q.output and q.keyed_at_default
                for f in q.field_names}
    assert set(key) == expected
    assert {"pattern", "frame", "pattern_scale", "pattern_matrix", "bricks_across"} <= {
        q.name for q in params.TABLE.params if not q.keyed_at_default}
    assert key == params.make_params(device="1:0").output_key()


def test_job_key_ignores_the_device():
    job = Job(0, "/m.obj", "/o.exr", None, {})
    a = job_key(job, params.make_params(device="0:0"), "digest")
    b = job_key(job, params.make_params(), "digest")
    assert a == b
    assert a != job_key(job, params.make_params(margin=3), "digest")


def test_pattern_choice_comes_from_the_registry():
    assert set(patterns.PATTERNS) >= {"brick"}
    assert params.make_params(pattern="BRICK").pattern == "brick"
    with pytest.raises(BakeInputError, match="unknown pattern 'nope': use brick"):
        params.make_params(pattern="nope")
    for module in patterns.PATTERNS.values():
        patterns.check_pattern(module)


def fake_pattern():
    """A second pattern as a module would declare it (one parameter of its own,
    one shared with the brick)."""
    mod = types.ModuleType("stripe")
    mod.NAME, mod.SOURCE = "stripe", "stripe.cl"
    mod.PARAMS = (brick.BRICK_COLOR, Param("stripe_width", 0.25, number("stripe-width"),
                                           "stripe width", type=float, vector=1))
    for name in patterns.REQUIRED:
        if not hasattr(mod, name):
            setattr(mod, name, lambda *a: {})
    return mod


def test_a_registered_pattern_gets_its_parameters_everywhere():
    registry = {"brick": brick, "stripe": fake_pattern()}
    table = params.build_table(registry)
    assert "stripe_width" in table.keywords() and "stripe_width" in table.manifest_keys()
    parser = argparse.ArgumentParser()
    table.add_arguments(parser)
    assert "(default 0.25)" in " ".join(parser.format_help().split())
    assert table.by_name["pattern"].parse("stripe") == "stripe"
    cls = table.make_dataclass("P", params._BakeParamsMethods, __name__)
    p = cls(**table.parse({"pattern": "stripe", "stripe_width": "0.5"}))
    assert p.stripe_width == 0.5
    # output keys: core + the active pattern's own (shared ones included)
    stripe_key = table.output_key(p, "stripe")
    assert stripe_key["stripe_width"] == 0.5 and stripe_key["pattern"] == "stripe"
    assert "brick_color" in stripe_key and "brick_size" not in stripe_key
    brick_key = table.output_key(cls(), "brick")
    assert "stripe_width" not in brick_key and "pattern" not in brick_key
    d = patterns.kernel_defines(registry["stripe"], p)
    assert d["PATTERN_SOURCE"] == "stripe.cl"
    assert (d["P_BRICK_COLOR"], d["P_STRIPE_WIDTH"], d["P_COUNT"]) == (0, 3, 4)
    np.testing.assert_array_equal(patterns.kernel_vector(registry["stripe"], p),
                                  [1.0, 0.3, 0.2, 0.5])


def test_two_patterns_may_not_declare_one_name_twice():
    other = fake_pattern()
    other.PARAMS = (Param("brick_color", (0, 0, 0), number("x"), "clash"),)
    with pytest.raises(ValueError, match="brick_color"):
        params.build_table({"brick": brick, "other": other})


def test_a_pattern_missing_part_of_the_contract_is_refused():
    mod = fake_pattern()
    del mod.exact
    with pytest.raises(TypeError, match="exact"):
        patterns.check_pattern(mod)


def test_kernel_vectors_follow_the_table():
    p = params.make_params(light_position="1,2,3", specular=0.25, shininess=7,
                           brick_pct="0.7,0.6", mortar_color="0.1,0.2,0.3")
    d = shade_defines(p, ())
    lv = light_vector(p, np.float64)
    assert lv.size == d[f"{LIGHT_PREFIX}COUNT"]
    off = d[f"{LIGHT_PREFIX}LIGHT_POSITION"]
    assert list(lv[off:off + 3]) == [1, 2, 3]
    assert lv[d["L_SPECULAR"]] == 0.25 and lv[d["L_SHININESS"]] == 7
    pv = patterns.kernel_vector(brick, p)
    assert list(pv[d["P_BRICK_PCT"]:d["P_BRICK_PCT"] + 2]) == [0.7, 0.6]
    assert list(pv[d["P_MORTAR_COLOR"]:d["P_MORTAR_COLOR"] + 3]) == [0.1, 0.2, 0.3]
    assert d["AA_MODE"] == abi.AA_MODES[p.aa] and d["LIGHTING"] == abi.LIGHTING_MODES[p.lighting]


def test_shared_constants_have_one_source():
    assert abi.BUILD_DEFINES["SUBPIXEL"] == SUBPIXEL
    assert abi.TRI_STRIDE == sum(n for _, n in abi.TRI_FIELDS)
    for name in os.listdir(kernel_dir()):
        if not name.endswith((".cl", ".h")):
            continue
        src = kernel_source(name)
        for define in abi.BUILD_DEFINES:
            assert not re.search(rf"#\s*define\s+{define}\b", src), (name, define)
        assert not re.search(r"#\s*define\s+[LP]_[A-Z_]+\s", src), name


def test_aa_and_lighting_names_come_from_one_list():
    assert params.TABLE.by_name["lighting"].default == next(iter(abi.LIGHTING_MODES))
    for mode in abi.AA_MODES:
        spelled = f"{mode}:5" if mode in abi.AA_SAMPLED else mode
        assert params.parse_aa(spelled)[0] == mode
    with pytest.raises(BakeInputError, match="use none, smooth, analytic, ssaa:N or adaptive:N"):
        params.parse_aa("bogus")


def test_a_build_without_the_shared_constants_fails(device):
    cl = device.cl
    for name in ("raster.cl", "shade.cl"):
        with pytest.raises(cl.RuntimeError):
            cl.Program(device.context, kernel_source(name)).build(
                options=[f"-I{kernel_dir()}"])


def test_reference_and_truth_never_import_opencl():
    code = ("import sys, baker.reference.kernels, baker.reference.truth, baker.patterns, "
            "baker.params; "
            "sys.exit('pyopencl' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_start_up_imports_neither_scipy_nor_trimesh():
    """A warm bake never loads a mesh or fills a gutter on the host, so the
    modules the command line and the pipeline import at start-up must not
    pull in scipy (0.1-0.2 s) or trimesh (0.2 s): start-up is issue 12's
    0.45 s target (a charting fallback's scipy import once undid it)."""
    code = ("import sys, baker.cli, baker.bake, baker.cache, baker.geometry, baker.io.write; "
            "bad = [m for m in ('scipy', 'trimesh', 'xatlas') if m in sys.modules]; "
            "sys.exit(', '.join(bad) or None)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_python_api_errors_name_keyword_parameters_and_the_cli_its_flags(capsys):
    import baker
    from baker.cli import main

    plane = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "meshes",
                         "plane.obj")
    with pytest.raises(BakeInputError) as exc:
        baker.bake(plane, aa="foo")
    assert str(exc.value).startswith("unknown aa 'foo'") and "--" not in str(exc.value)
    with pytest.raises(BakeInputError) as exc:
        params.make_params(texel_density=-1)
    assert "texel_density must be a positive number" in str(exc.value)
    with pytest.raises(BakeInputError) as exc:
        baker.bake(plane, "/proc/baker-x.png")
    assert "choose another out folder" in str(exc.value)
    assert main([plane, "--out", "/tmp/x.png", "--aa", "foo"]) == 2
    assert "unknown --aa 'foo'" in capsys.readouterr().err


@pytest.mark.parametrize("argv,helps", [
    (["batch", "jobs.toml", "--jbos", "2"], "see bake batch --help"),
    (["batch"], "see bake batch --help"),
    (["preview", "--bogus"], "see bake preview --help"),
    (["m.obj", "--bogus"], "see bake --help"),
])
def test_usage_errors_point_to_the_subcommands_help(argv, helps, capsys):
    from baker.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert helps in err, err
