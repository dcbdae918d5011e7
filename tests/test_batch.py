"""`bake batch`: manifests, incremental re-runs, failures, SIGKILL + resume, Dask.

Jobs bake 64-texel textures of small grids that carry their own UVs, so no
xatlas run is needed; worker processes are spawned, so each batch run costs
a couple of seconds of interpreter start-up.
"""

import glob
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from test_cache import write_grid_obj

from baker.batch import load_manifest, run_batch, run_job, run_local, sidecar_path
from baker.batch.jobs import failed_report
from baker.batch.keys import job_params
from baker.cli import main as cli_main
from baker.errors import BakeInputError

RES = 64


def make_manifest(folder, jobs, defaults=None, name="jobs.toml"):
    """Write a manifest; jobs: list of dicts (mesh, out, overrides)."""
    defaults = {"resolution": RES, "uv": "keep", "margin": 2, **(defaults or {})}

    def val(v):
        return json.dumps(v)  # TOML strings, numbers, booleans and arrays alike

    lines = ['cache_dir = "cache"', "[defaults]"]
    lines += [f"{k} = {val(v)}" for k, v in defaults.items()]
    for job in jobs:
        lines.append("[[job]]")
        lines += [f"{k} = {val(v)}" for k, v in job.items()]
    path = os.path.join(folder, name)
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return path


@pytest.fixture
def scene(tmp_path):
    """Three meshes and a manifest of four jobs over them."""
    os.makedirs(tmp_path / "meshes")
    for i in range(3):
        write_grid_obj(tmp_path / "meshes" / f"m{i}.obj", n=3 + i, dz=0.1 * i)
    jobs = [
        {"mesh": "meshes/m0.obj", "out": "out/a.png"},
        {"mesh": "meshes/m1.obj", "out": "out/b.exr", "lighting": "texel"},
        {"mesh": "meshes/m2.obj", "out": "out/c.png", "brick_color": [0.1, 0.2, 0.9],
         "mesh_out": "out/c_mesh.glb"},
        {"mesh": "meshes/m0.obj", "out": "out/d.tif", "brick_size": "0.2,0.1",
         "outputs": "mask"},
    ]
    return tmp_path, jobs


def temp_files(folder):
    return [p for p in glob.glob(os.path.join(folder, "**", "*"), recursive=True)
            + glob.glob(os.path.join(folder, "**", ".*"), recursive=True) if ".tmp-" in p]


def assert_valid_outputs(report):
    """Every output of every baked/skipped job reads back whole."""
    import OpenImageIO as oiio
    import trimesh

    for job in report["jobs"]:
        assert job["status"] in ("baked", "skipped"), job
        side = json.load(open(sidecar_path(job["out"])))
        for item in side["outputs"]:
            assert not os.path.isabs(item["path"])  # a moved folder keeps its key files
            path = os.path.join(os.path.dirname(job["out"]), item["path"])
            assert os.path.getsize(path) == item["size"]
            if path.endswith((".png", ".exr", ".tif")):
                buf = oiio.ImageBuf(path)
                assert not buf.has_error, buf.geterror()
                assert (buf.spec().width, buf.spec().height) == (RES, RES)
                assert np.isfinite(buf.get_pixels()).all()
            elif path.endswith((".obj", ".glb")):
                mesh = trimesh.load(path, force="mesh", process=False)
                assert len(mesh.faces) > 0


def test_manifest_bakes_then_rerun_skips_then_one_change_rebakes_one(scene, capsys,
                                                                     monkeypatch):
    root, jobs = scene
    manifest = make_manifest(root, jobs)
    os.makedirs(root / "out")
    assert cli_main(["batch", manifest, "--jobs", "2", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [j["status"] for j in rep["jobs"]] == ["baked"] * 4
    assert rep["baked"] == 4 and rep["failed"] == 0
    for j in rep["jobs"]:
        assert set(j) >= {"out", "status", "seconds", "error"} and j["error"] is None
    assert rep["jobs"][0]["out"] == str(root / "out" / "a.png")  # relative to the manifest
    assert os.path.exists(root / "out" / "c_mesh.glb") and os.path.exists(root / "out" / "a.obj")
    assert os.path.exists(root / "out" / "d_mask.tif")
    assert os.listdir(root / "cache" / "geometry")  # the manifest's cache_dir
    assert temp_files(str(root)) == []
    assert_valid_outputs(rep)
    mtimes = {p: os.stat(p).st_mtime_ns for p in glob.glob(str(root / "out" / "*"))}

    # unchanged manifest, run from another folder: nothing is baked
    monkeypatch.chdir(root / "meshes")
    assert cli_main(["batch", "../jobs.toml", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [j["status"] for j in rep["jobs"]] == ["skipped"] * 4
    assert rep["workers"] == 0 and rep["baked"] == 0  # no worker was even started
    assert {p: os.stat(p).st_mtime_ns for p in glob.glob(str(root / "out" / "*"))} == mtimes

    # one job's parameter changes: that job only
    jobs[1]["specular"] = 0.0
    make_manifest(root, jobs)
    assert cli_main(["batch", manifest, "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [j["status"] for j in rep["jobs"]] == ["skipped", "baked", "skipped", "skipped"]
    # the geometry of an unchanged mesh came from the cache
    assert rep["jobs"][1]["stages"]["raster"] == "cached"

    # a changed default changes every job; a changed mesh file its jobs
    write_grid_obj(root / "meshes" / "m2.obj", n=5, dz=0.3)
    assert cli_main(["batch", manifest, "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [j["status"] for j in rep["jobs"]] == ["skipped", "skipped", "baked", "skipped"]

    # a deleted output re-bakes its job; --force re-bakes all
    os.unlink(root / "out" / "a.obj")
    assert cli_main(["batch", manifest, "--json"]) == 0
    assert [j["status"] for j in json.loads(capsys.readouterr().out)["jobs"]] == [
        "baked", "skipped", "skipped", "skipped"]
    assert cli_main(["batch", manifest, "--json", "--force", "--jobs", "2"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [j["status"] for j in rep["jobs"]] == ["baked"] * 4
    assert temp_files(str(root)) == []
    assert_valid_outputs(rep)


def test_bad_jobs_fail_alone(scene, capsys):
    root, jobs = scene
    (root / "meshes" / "garbage.obj").write_text("this is not a mesh\n")
    jobs = [
        jobs[0],
        {"mesh": "meshes/garbage.obj", "out": "out/bad_mesh.png"},
        {"mesh": "meshes/missing.obj", "out": "out/missing.png"},
        {"mesh": "meshes/m1.obj", "out": "out/bad_param.png", "lighting": "sideways"},
        jobs[2],
    ]
    manifest = make_manifest(root, jobs)
    os.makedirs(root / "out")
    assert cli_main(["batch", manifest, "--json", "--jobs", "2"]) == 3
    rep = json.loads(capsys.readouterr().out)
    assert [j["status"] for j in rep["jobs"]] == ["baked", "failed", "failed", "failed",
                                                  "baked"]
    errors = [j["error"] for j in rep["jobs"]]
    assert "garbage.obj" in errors[1]
    assert "not found" in errors[2]
    assert "lighting" in errors[3] and "sideways" in errors[3]
    assert rep["failed"] == 3 and rep["baked"] == 2
    assert not os.path.exists(root / "out" / "bad_mesh.png")
    # without --json: one line per failure on stderr, exit status 3 still
    assert cli_main(["batch", manifest]) == 3
    err = capsys.readouterr().err
    assert "failed" in err and "sideways" in err and "2 skipped, 3 failed" in err


def crash_on_b(job, key):
    """A task for run_local that dies in 'native code' on job b."""
    if job.out.endswith("b.exr"):
        os.kill(os.getpid(), signal.SIGSEGV)
    return run_job(job, key)


def test_worker_crash_fails_its_job_only(scene):
    root, jobs = scene
    manifest = make_manifest(root, jobs)
    os.makedirs(root / "out")
    todo = [(job, f"key{job.index}") for job in load_manifest(manifest)]
    done = []
    run_local(todo, 2, done.append, task=crash_on_b)
    by_out = {os.path.basename(r["out"]): r for r in done}
    assert sorted(by_out) == ["a.png", "b.exr", "c.png", "d.tif"]
    assert by_out["b.exr"]["status"] == "failed"
    assert "SIGSEGV" in by_out["b.exr"]["error"] and by_out["b.exr"]["seconds"] >= 0
    assert [by_out[k]["status"] for k in ("a.png", "c.png", "d.tif")] == ["baked"] * 3


def test_manifest_errors_exit_2(tmp_path, capsys):
    bad = [
        ("[defaults]\nresolutoin = 64\n[[job]]\nmesh='a.obj'\nout='a.png'\n", "resolutoin"),
        ("[[job]]\nmesh='a.obj'\n", "needs out"),
        ("[[job]]\nmesh='a.obj'\nout='a.png'\n[[job]]\nmesh='b.obj'\nout='a.png'\n",
         "also job 1"),
        ("[defaults]\nresolution = 64\n", "no [[job]]"),
        ("[[job]\n", "not valid TOML"),
    ]
    for i, (text, needle) in enumerate(bad):
        path = tmp_path / f"m{i}.toml"
        path.write_text(text)
        with pytest.raises(BakeInputError, match=needle.replace("[", r"\[")):
            load_manifest(str(path))
        assert cli_main(["batch", str(path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("bake: error:")
    assert cli_main(["batch", str(tmp_path / "nope.toml")]) == 2
    assert cli_main(["batch", str(tmp_path / "m0.toml"), "--jobs", "0"]) == 2


def test_sigkill_mid_run_then_resume(scene):
    root, jobs = scene
    jobs = [{"mesh": f"meshes/m{i % 3}.obj", "out": f"out/k{i}.png",
             "brick_color": [0.1 * i, 0.3, 0.2]} for i in range(8)]
    manifest = make_manifest(root, jobs)
    os.makedirs(root / "out")
    cmd = [sys.executable, "-c", "import sys; from baker.cli import main; "
           "sys.exit(main(sys.argv[1:]))", "batch", manifest, "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not glob.glob(str(root / "out" / ".k*.bake-key.json")):
            assert proc.poll() is None, "the batch ended before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the batch and its workers
        proc.wait()
    time.sleep(0.2)
    finished = len(glob.glob(str(root / "out" / ".k*.bake-key.json")))
    assert 1 <= finished < len(jobs)
    rep = run_batch(manifest)
    statuses = [j["status"] for j in rep["jobs"]]
    assert statuses.count("skipped") >= finished
    assert statuses.count("baked") >= 1 and "failed" not in statuses
    assert_valid_outputs(rep)
    assert temp_files(str(root)) == []  # what the kill left was swept
    assert [j["status"] for j in run_batch(manifest)["jobs"]] == ["skipped"] * len(jobs)


def test_a_batch_sweeps_what_dead_writers_left(scene):
    """The sweep that test_sigkill_mid_run_then_resume meets only when the
    kill lands mid-write, made certain: temporaries named as a writer that
    is gone names them (io.files.temp_path with its pid) beside a job's
    texture, its extra output, UV mesh and key file, and in its cache
    folder, are removed by the next batch; a live writer's, and a dead
    writer's temporary of a file no job writes, are left alone.  (The sweep
    itself: test_sweep_removes_only_dead_writers_temporaries; this checks
    that a batch runs it, for its jobs' files and their cache folders.)"""
    from baker.cache.entry import GeometryCache
    from baker.io.files import TEMP_MARK, temp_path

    root, _ = scene
    manifest = make_manifest(root, [{"mesh": "meshes/m0.obj", "out": "out/a.png",
                                     "outputs": "color,mask"}])
    os.makedirs(root / "out")
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()  # its pid now names no process (reaped)
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])

    def left_by(pid, final):
        path = temp_path(final).replace(f"{TEMP_MARK}{os.getpid()}-", f"{TEMP_MARK}{pid}-")
        with open(path, "wb") as fh:
            fh.write(b"half")
        return path

    try:
        # baked once first, so the re-bake below hits the geometry cache: a
        # miss would sweep the cache folder itself, the batch's own sweep not met
        assert [j["status"] for j in run_batch(manifest)["jobs"]] == ["baked"]
        out = root / "out"
        cache = GeometryCache(str(root / "cache")).folder
        dead = [left_by(gone.pid, f) for f in (out / "a.png", out / "a_mask.png",
                                               out / "a.obj", sidecar_path(str(out / "a.png")),
                                               os.path.join(cache, "entry.npz"))]
        kept = [left_by(live.pid, out / "a.png"), left_by(gone.pid, out / "other.png")]
        assert all(os.path.exists(p) for p in dead + kept)
        rep = run_batch(manifest, force=True)
        assert [j["status"] for j in rep["jobs"]] == ["baked"]
        assert [p for p in dead if os.path.exists(p)] == []
        assert all(os.path.exists(p) for p in kept)
    finally:
        live.kill()
        live.wait()


def test_dask_local_cluster(scene):
    distributed = pytest.importorskip("distributed")
    root, jobs = scene
    (root / "meshes" / "garbage.obj").write_text("not a mesh\n")
    jobs = jobs[:2] + [{"mesh": "meshes/garbage.obj", "out": "out/garbage.png"},
                       {"mesh": "meshes/m2.obj", "out": "out/bad.png", "margin": -1}]
    manifest = make_manifest(root, jobs)
    os.makedirs(root / "out")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        rep = run_batch(manifest, scheduler=address)
        assert [j["status"] for j in rep["jobs"]] == ["baked", "baked", "failed", "failed"]
        assert rep["scheduler"] == address and rep["workers"] is None
        assert "garbage.obj" in rep["jobs"][2]["error"]  # failed in the Dask worker
        assert "margin" in rep["jobs"][3]["error"]
        assert_valid_outputs({"jobs": rep["jobs"][:2]})
        rep = run_batch(manifest, scheduler=address)
        assert [j["status"] for j in rep["jobs"]] == ["skipped", "skipped", "failed",
                                                      "failed"]
        jobs[0]["lighting"] = "none"
        make_manifest(root, jobs)
        rep = run_batch(manifest, scheduler=address)
        assert [j["status"] for j in rep["jobs"]][:2] == ["baked", "skipped"]
    assert temp_files(str(root)) == []


@pytest.mark.slow  # 6 s: two workers building every kernel cold
def test_parallel_workers_share_a_cold_kernel_cache(scene, monkeypatch, tmp_path):
    """Two spawned workers build the same programs at once into one empty
    PoCL cache and one baker cache folder (builds are serialized by a flock)."""
    root, jobs = scene
    monkeypatch.setenv("POCL_CACHE_DIR", str(tmp_path / "pocl"))
    monkeypatch.setenv("BAKER_CACHE_DIR", str(tmp_path / "bakercache"))
    manifest = make_manifest(root, jobs[:2], defaults={"lighting": "texel"})
    os.makedirs(root / "out")
    rep = run_batch(manifest, jobs=2)
    assert [j["status"] for j in rep["jobs"]] == ["baked", "baked"], rep
    assert all(j["kernel_build_seconds"] > 0 for j in rep["jobs"])  # each built its own
    assert os.listdir(tmp_path / "pocl")
    assert os.path.exists(tmp_path / "bakercache" / "kernel-build.lock")


def test_build_lock_removes_a_stale_pyopencl_lock(tmp_path, monkeypatch):
    from baker.device import build_lock

    monkeypatch.setenv("BAKER_CACHE_DIR", str(tmp_path))
    os.makedirs(tmp_path / "pyopencl")
    (tmp_path / "pyopencl" / "lock").write_text("")  # left by a killed process
    with build_lock() as binary_dir:
        assert binary_dir == str(tmp_path / "pyopencl")
        assert not os.path.exists(tmp_path / "pyopencl" / "lock")


def test_sweep_removes_only_dead_writers_temporaries(scene):
    from baker.batch import sweep_stale_temps

    root, jobs = scene
    manifest = make_manifest(root, jobs[:1])
    os.makedirs(root / "out")
    (job,) = load_manifest(manifest)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    names = {f".a.tmp-{dead.pid}-0a1b2c3d.png": False,          # killed texture writer
             f".a.tmp-{os.getpid()}-0a1b2c3d.png": True,        # a live writer's
             f"..a.png.bake-key.tmp-{dead.pid}-00ff00ff.json": False,  # its sidecar
             f".a_mask.tmp-{dead.pid}-0a1b2c3d.png": False,     # an extra output
             f".a.tmp-{dead.pid}-0a1b2c3d.mtl": False,
             f".other.tmp-{dead.pid}-0a1b2c3d.png": True}        # not this job's
    for name in names:
        (root / "out" / name).write_text("partial")
    assert sweep_stale_temps(job) == 4
    assert {n: (root / "out" / n).exists() for n in names} == names


def _dead_pid() -> int:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    return dead.pid


def test_a_retried_job_sweeps_what_its_killed_attempt_left(scene):
    # a Dask worker killed mid-job leaves its temporaries; the job's retry,
    # on another worker, removes them under the job's lock before it bakes
    from baker.batch.jobs import plan_job

    root, jobs = scene
    manifest = make_manifest(root, jobs[:1])
    os.makedirs(root / "out")
    (job,) = load_manifest(manifest)
    job.run = "r"
    left = [root / "out" / f".a.tmp-{_dead_pid()}-0a1b2c3d{e}" for e in (".png", ".obj", ".mtl")]
    plan = plan_job(job, job_params(job))
    for f in left:
        f.write_text("partial")
    report = run_job(job, plan["key"])
    assert report["status"] == "baked", report
    assert not any(f.exists() for f in left)


def test_the_batch_sweeps_what_killed_workers_left_at_its_end(scene, monkeypatch):
    from baker.batch import runner

    root, jobs = scene
    manifest = make_manifest(root, jobs[:2])
    os.makedirs(root / "out")
    left = root / "out" / f".b.tmp-{_dead_pid()}-0a1b2c3d.exr"

    def dying_workers(todo, jobs, on_done, on_start=None):
        for job, _ in todo:  # each worker dies mid-job, after the batch's first sweep
            left.write_text("partial")
            on_done(failed_report(job, "worker died", None))

    monkeypatch.setattr(runner, "run_local", dying_workers)
    rep = run_batch(manifest)
    assert rep["failed"] == 2
    assert not left.exists()


def test_jobs_that_unwrap_chart_and_pack_with_xatlas_in_the_workers(scene, capsys):
    # a batch worker's environment names the batch as the parent it dies
    # with; its xatlas workers must be told theirs, or each one exits at
    # start and every piece falls back to planar charts (it did)
    root, _ = scene
    manifest = make_manifest(root, [{"mesh": "meshes/m2.obj", "out": "out/u.png",
                                     "uv": "unwrap"}])
    assert cli_main(["batch", manifest, "--jobs", "1", "--json"]) == 0
    [job] = json.loads(capsys.readouterr().out)["jobs"]
    assert job["status"] == "baked", job
    assert not [w for w in job["warnings"] if "xatlas" in w or "fallback" in w], job["warnings"]


def test_a_jobs_own_choice_drops_the_defaults_side_it_cannot_go_with(tmp_path, capsys):
    # [defaults] resolution with one job by texel_density (and frame auto
    # against a default modelview): the job's choice wins, as any option's
    # does; with udim the resolution is the tile's and stays
    write_grid_obj(tmp_path / "m.obj", n=3)
    view = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -6, 0, 0, 0, 1]
    manifest = make_manifest(tmp_path, [
        {"mesh": "m.obj", "out": "a.png", "texel_density": 40},
        {"mesh": "m.obj", "out": "b.png", "texel_density": 40, "udim": True},
        {"mesh": "m.obj", "out": "c.png", "frame": "auto"},
        {"mesh": "m.obj", "out": "d.png"},
    ], defaults={"modelview": view})
    a, b, c, d = load_manifest(manifest)
    assert "resolution" not in a.options and a.options["texel_density"] == 40
    assert b.options["resolution"] == RES and b.options["udim"] is True
    assert "modelview" not in c.options and c.options["frame"] == "auto"
    assert d.options["resolution"] == RES and d.options["modelview"] == view
    assert cli_main(["batch", manifest, "--dry-run", "--json"]) == 0
    assert [j["status"] for j in json.loads(capsys.readouterr().out)["jobs"]] == ["bake"] * 4
    # both sides in one job are still that job's error
    manifest = make_manifest(tmp_path, [{"mesh": "m.obj", "out": "e.png", "texel_density": 40,
                                         "resolution": 128}], name="both.toml")
    cli_main(["batch", manifest, "--dry-run", "--json"])
    [e] = json.loads(capsys.readouterr().out)["jobs"]
    assert e["status"] == "fail" and "not both" in e["error"]
