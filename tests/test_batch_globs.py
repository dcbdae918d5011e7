"""Manifest globs and templates (issue 14, feature 14): `mesh` as a glob or
a folder expands to one job per mesh file, sorted; `out` and `mesh_out`
name each job's files with {stem}, {name} and {parent}; collisions after
expansion and globs that match nothing are bad input (exit 2, one line)."""

import json
import os

import pytest
from test_batch import make_manifest
from test_cache import write_grid_obj

from baker.batch import load_manifest, run_batch
from baker.cli import main as cli_main
from baker.errors import BakeInputError


@pytest.fixture
def project(tmp_path):
    """A project folder whose own path holds glob characters (taken literally):
    three meshes, a non-mesh file, a hidden mesh and one in a subfolder."""
    root = tmp_path / "proj[1]"
    os.makedirs(root / "assets" / "sub")
    for i, name in enumerate(["b", "a", "c"]):
        write_grid_obj(root / "assets" / f"{name}.obj", n=3 + i, dz=0.05 * i)
    (root / "assets" / "notes.txt").write_text("not a mesh")
    write_grid_obj(root / "assets" / ".hidden.obj", n=3)
    write_grid_obj(root / "assets" / "sub" / "d.obj", n=4)
    return root


def rel(root, paths):
    return [os.path.relpath(p, root) for p in paths]


@pytest.mark.parametrize("mesh, stems", [
    ("assets/*.obj", ["a", "b", "c"]),
    ("assets", ["a", "b", "c"]),                   # a folder: its mesh files, not subfolders
    ("assets/", ["a", "b", "c"]),
    ("assets/**/*.obj", ["a", "b", "c", "d"]),     # ** reaches subfolders
    ("assets/[ab].obj", ["a", "b"]),
    ("assets/a.obj", ["a"]),                       # a plain path is one job, as before
])
def test_a_glob_or_folder_expands_to_one_job_per_mesh_sorted(project, mesh, stems):
    manifest = make_manifest(project, [{"mesh": mesh, "out": "out/{parent}/{stem}.png",
                                        "mesh_out": "out/{parent}/{name}.glb"}])
    jobs = load_manifest(manifest)
    assert [j.index for j in jobs] == list(range(len(stems)))
    assert [os.path.splitext(os.path.basename(j.mesh))[0] for j in jobs] == stems
    parents = ["sub" if s == "d" else "assets" for s in stems]
    assert rel(project, [j.out for j in jobs]) == [
        f"out/{p}/{s}.png" for p, s in zip(parents, stems, strict=True)]
    assert rel(project, [j.mesh_out for j in jobs]) == [
        f"out/{p}/{s}.obj.glb" for p, s in zip(parents, stems, strict=True)]


def test_expanded_jobs_bake_skip_and_report_like_written_ones(project, capsys):
    manifest = make_manifest(project, [
        {"mesh": "assets/*.obj", "out": "out/{stem}.png"},
        {"mesh": "assets/sub/d.obj", "out": "out/{stem}.png", "brick_size": [0.2, 0.1]}])
    report = run_batch(manifest)
    assert (report["baked"], report["failed"]) == (4, 0), report
    assert rel(project, [j["out"] for j in report["jobs"]]) == [
        "out/a.png", "out/b.png", "out/c.png", "out/d.png"]
    assert os.path.exists(project / "out" / "c.obj")  # mesh_out defaults from the filled out
    assert run_batch(manifest)["skipped"] == 4
    assert cli_main(["batch", manifest, "--dry-run", "--json"]) == 0
    assert [j["status"] for j in json.loads(capsys.readouterr().out)["jobs"]] == ["skip"] * 4


@pytest.mark.parametrize("job, needles", [
    # one out for every match: the manifest's own check names both jobs
    ({"mesh": "assets/*.obj", "out": "out/all.png"},
     ["job 1 ([[job]] 1, mesh assets/a.obj)", "job 2 ([[job]] 1, mesh assets/b.obj)",
      "out/all.png"]),
    # distinct outs, one mesh_out: the up-front check of every file
    ({"mesh": "assets/*.obj", "out": "out/{stem}.png", "mesh_out": "out/all.glb"},
     ["job 1 ([[job]] 1, mesh assets/a.obj, out out/a.png)",
      "job 2 ([[job]] 1, mesh assets/b.obj, out out/b.png)", "out/all.glb"]),
    ({"mesh": "assets/*.glb", "out": "out/{stem}.png"}, ["matches no mesh file"]),
    ({"mesh": "assets/sub/none*", "out": "out/{stem}.png"}, ["matches no mesh file"]),
    ({"mesh": "assets/*.obj", "out": "out/{base}.png"}, ["unknown placeholder {base}"]),
])
def test_bad_globs_and_collisions_after_expansion_are_bad_input(project, capsys, job,
                                                                needles):
    manifest = make_manifest(project, [job])
    code = cli_main(["batch", manifest])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert all(n in err[0] for n in needles), err
    assert not os.path.exists(project / "out")  # nothing baked, no folder made


def test_an_empty_folder_and_a_glob_beside_a_written_job(project, capsys):
    os.makedirs(project / "empty")
    with pytest.raises(BakeInputError, match="mesh folder 'empty' matches no mesh file"):
        load_manifest(make_manifest(project, [{"mesh": "empty", "out": "out/{stem}.png"}]))
    # out/a.png and out/a.exr both default to out/a.obj
    manifest = make_manifest(project, [{"mesh": "assets/a.obj", "out": "out/{stem}.png"},
                                       {"mesh": "assets/*.obj", "out": "out/{stem}.exr"}])
    assert cli_main(["batch", manifest]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "job 1 (out out/a.png)" in err[0] and "out/a.obj" in err[0]
    assert "job 2 ([[job]] 2, mesh assets/a.obj, out out/a.exr)" in err[0], err


def test_a_glob_that_matches_the_batch_outputs_is_caught(project, capsys):
    """Writing UV meshes where the glob looks would grow the batch each run:
    the second run's new jobs read the first run's outputs, which is refused."""
    manifest = make_manifest(project, [{"mesh": "assets/[ab]*.obj",
                                        "out": "assets/{stem}_baked.png"}])
    assert run_batch(manifest)["baked"] == 2
    assert cli_main(["batch", manifest]) == 2
    err = capsys.readouterr().err.strip()
    assert "writes assets/a_baked.obj, the mesh job 2" in err, err
