"""`bake batch` as a pipeline runs it: kills, collisions, exit codes, keys by
content, events, dry runs, time-outs, concurrent batches (issues 10 and 14).

The kill, time-out and concurrency cases run real processes."""

import glob
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest
from test_batch import RES, make_manifest
from test_cache import write_grid_obj

from baker.batch import load_manifest, run_batch
from baker.cli import main as cli_main

BAKE = [sys.executable, "-c",
        "import sys; from baker.cli import main; sys.exit(main(sys.argv[1:]))"]


def group_processes(pgid):
    """Live (not zombie) processes of process group `pgid`: (pid, cmdline)."""
    found = []
    for stat in glob.glob("/proc/[0-9]*/stat"):
        try:
            text = open(stat, "rb").read()
            cmd = open(stat[:-4] + "cmdline", "rb").read().replace(b"\0", b" ").decode()
        except OSError:
            continue
        fields = text[text.rfind(b")") + 2:].split()
        if fields[0] != b"Z" and int(fields[2]) == pgid:
            found.append((int(stat.split("/")[2]), cmd))
    return found


def snapshot(folder):
    out = {}
    for p in glob.glob(os.path.join(folder, "**", "*"), recursive=True) + glob.glob(
            os.path.join(folder, "**", ".*"), recursive=True):
        st = os.stat(p)
        out[p] = (st.st_size, st.st_mtime_ns)
    return out


def meshes(root, count):
    os.makedirs(root / "meshes", exist_ok=True)
    for i in range(count):
        write_grid_obj(root / "meshes" / f"m{i}.obj", n=3 + i, dz=0.05 * i)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_of_the_batch_stops_workers_and_unwraps(tmp_path):
    """Only the batch process is killed (not its group): its workers and their
    xatlas subprocesses must go by themselves and write nothing after it.
    (They go within about a second; the test polls with a generous deadline
    instead, so a loaded machine cannot fail it.)"""
    os.makedirs(tmp_path / "meshes")
    for i in range(4):  # jobs of seconds each: a worker left running would be seen
        write_grid_obj(tmp_path / "meshes" / f"m{i}.obj", n=24 + i)
    jobs = [{"mesh": f"meshes/m{i}.obj", "out": f"out/k{i}.png"} for i in range(4)]
    manifest = make_manifest(tmp_path, jobs, defaults={
        "uv": "unwrap", "resolution": 1024, "aa": "ssaa:4", "lighting": "texel"})
    proc = subprocess.Popen(BAKE + ["batch", manifest, "--jobs", "2", "--quiet", "--no-cache"],
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not any("unwrap/worker.py" in c for _, c in group_processes(proc.pid)):
            assert proc.poll() is None, "the batch ended before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.01)
        assert len(group_processes(proc.pid)) >= 3  # batch, workers, an unwrap
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 60
        while (left := group_processes(proc.pid)) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert left == [], left
        # no process of the group is left to write: the files stay as they are
        before = snapshot(str(tmp_path / "out"))
        time.sleep(1.0)
        assert snapshot(str(tmp_path / "out")) == before
    finally:
        for pid, _ in group_processes(proc.pid):
            os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("jobs, both, shared", [
    ([{"out": "out/a.png"}, {"out": "out/a.exr"}], ("job 1", "job 2"), "out/a.obj"),
    ([{"out": "out/a.png", "mesh_out": "out/m.glb"}, {"out": "out/b.png", "mesh_out": "out/m.glb"}],
     ("job 1", "job 2"), "out/m.glb"),
    ([{"out": "out/d_mask.png"}, {"out": "out/x.png", "no_mesh_out": True},
      {"out": "out/d.png", "outputs": ["mask"], "no_mesh_out": True}],
     ("job 1", "job 3"), "out/d_mask.png"),
    ([{"out": "out/a.png", "mesh_out": "meshes/m1.obj"}, {"out": "out/b.png",
      "mesh": "meshes/m1.obj"}], ("job 1", "job 2"), "meshes/m1.obj"),
])
def test_every_file_a_job_writes_is_checked_for_collisions_up_front(tmp_path, capsys, jobs,
                                                                    both, shared):
    meshes(tmp_path, 2)
    jobs = [{"mesh": "meshes/m0.obj", **j} for j in jobs]
    manifest = make_manifest(tmp_path, jobs)
    assert cli_main(["batch", manifest]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(b in err[0] for b in both) and shared in err[0], err
    assert not os.path.exists(tmp_path / "out")  # nothing baked, no folder made
    assert cli_main(["batch", manifest, "--dry-run"]) == 2


def test_exit_codes_and_json_always(tmp_path, capsys):
    dask = pytest.importorskip("dask")
    meshes(tmp_path, 1)
    manifest = make_manifest(tmp_path, [{"mesh": "meshes/m0.obj", "out": "out/a.png"},
                                        {"mesh": "meshes/nope.obj", "out": "out/b.png"}])
    assert cli_main(["batch", manifest, "--json"]) == 3  # some jobs failed
    rep = json.loads(capsys.readouterr().out)
    assert rep["schema"] == 2 and rep["failed"] == 1 and rep["baked"] == 1
    # a scheduler nobody listens on: 4, and still a JSON object on stdout.
    # distributed imported first: its defaults join dask's config on import,
    # and a config.set made before that would, on leaving, drop the whole
    # "distributed" section it found missing (dask 2026.11: a later
    # LocalCluster's KeyError)
    pytest.importorskip("distributed")
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        assert cli_main(["batch", manifest, "--json", "--force",
                         "--scheduler", "tcp://127.0.0.1:9"]) == 4
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert doc["exit"] == 4 and "scheduler" in doc["error"]
    assert cap.err.strip().splitlines()[-1].startswith("bake: error: cannot reach")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[job]]\nmesh = 'a.obj'\n")
    assert cli_main(["batch", str(bad), "--json"]) == 2
    assert json.loads(capsys.readouterr().out)["exit"] == 2


def test_plain_script_and_stdin_can_run_a_batch(tmp_path):
    """No `if __name__ == "__main__":`: workers never re-import the caller."""
    meshes(tmp_path, 2)
    manifest = make_manifest(tmp_path, [{"mesh": "meshes/m0.obj", "out": "out/a.png"},
                                        {"mesh": "meshes/m1.obj", "out": "out/b.png"}])
    code = ("from baker.batch import run_batch\n"
            f"r = run_batch({manifest!r}, jobs=JOBS, force=True)\n"
            "print(r['baked'], r['failed'], [j['error'] for j in r['jobs']])\n")
    script = tmp_path / "plain.py"
    script.write_text(code.replace("JOBS", "2"))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=120)
    assert out.stdout.startswith("2 0"), out.stdout + out.stderr
    out = subprocess.run([sys.executable, "-"], input=code.replace("JOBS", "1"),
                         capture_output=True, text=True, timeout=120)
    assert out.stdout.startswith("2 0"), out.stdout + out.stderr


def test_pathlike_everywhere_and_py_typed(tmp_path):
    import importlib.resources
    from pathlib import Path

    import baker

    meshes(tmp_path, 1)
    result = baker.bake(Path(tmp_path / "meshes" / "m0.obj"), Path(tmp_path / "a.png"),
                        mesh_out=Path(tmp_path / "a.glb"), resolution=RES, uv="keep",
                        cache_dir=Path(tmp_path / "cache"))
    assert result.outputs == [str(tmp_path / "a.png"), str(tmp_path / "a.glb")]
    manifest = Path(make_manifest(tmp_path, [{"mesh": "meshes/m0.obj", "out": "out/a.png"}]))
    assert load_manifest(manifest)[0].out == str(tmp_path / "out" / "a.png")
    rep = run_batch(manifest, cache_dir=Path(tmp_path / "c2"),
                    output_manifest=Path(tmp_path / "files.json"))
    assert rep["baked"] == 1
    assert importlib.resources.files("baker").joinpath("py.typed").is_file()


def test_up_to_date_by_content_and_a_moved_project_skips(tmp_path):
    meshes(tmp_path, 2)
    manifest = make_manifest(tmp_path, [{"mesh": "meshes/m0.obj", "out": "out/a.png"},
                                        {"mesh": "meshes/m1.obj", "out": "out/b.exr"}])
    assert run_batch(manifest)["baked"] == 2
    # one byte flipped, same size: found out and re-baked
    png = tmp_path / "out" / "a.png"
    data = bytearray(png.read_bytes())
    data[-20] ^= 0xFF
    png.write_bytes(bytes(data))
    assert [j["status"] for j in run_batch(manifest)["jobs"]] == ["baked", "skipped"]
    # the whole project copied elsewhere (new paths, new times): nothing re-bakes
    moved = tmp_path.parent / (tmp_path.name + "-moved")
    shutil.copytree(tmp_path, moved)
    rep = run_batch(moved / "jobs.toml")
    assert [j["status"] for j in rep["jobs"]] == ["skipped", "skipped"]
    assert rep["jobs"][0]["outputs"][0] == str(moved / "out" / "a.png")
    side = json.loads((moved / "out" / ".a.png.bake-key.json").read_text())
    assert all(not os.path.isabs(o["path"]) and len(o["sha256"]) == 64 for o in side["outputs"])
    shutil.rmtree(moved)


def write_degenerate_obj(path):
    """A quad and a zero-area triangle: a warning at intake."""
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 2 0\n"
                    "vt 0.1 0.1\nvt 0.9 0.1\nvt 0.9 0.9\nvt 0.1 0.9\nvt 0.5 0.5\n"
                    "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\nf 1/1 1/1 3/3\n")


def test_per_job_warnings_in_plain_and_json_output(tmp_path, capsys):
    meshes(tmp_path, 1)
    write_degenerate_obj(tmp_path / "meshes" / "deg.obj")
    manifest = make_manifest(tmp_path, [{"mesh": "meshes/deg.obj", "out": "out/w.png"},
                                        {"mesh": "meshes/m0.obj", "out": "out/ok.png"}])
    assert cli_main(["batch", manifest, "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert any("degenerate" in w for w in rep["jobs"][0]["warnings"]), rep["jobs"][0]
    assert rep["jobs"][1]["warnings"] == []
    rep = run_batch(manifest)  # a skipped job still carries its bake's warnings
    assert rep["jobs"][0]["status"] == "skipped" and rep["jobs"][0]["warnings"]
    assert cli_main(["batch", manifest, "--force"]) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and "w.png" in err and "degenerate" in err


def test_dry_run_says_bake_skip_fail_and_writes_nothing(tmp_path, capsys):
    meshes(tmp_path, 2)
    jobs = [{"mesh": "meshes/m0.obj", "out": "out/a.png"},
            {"mesh": "meshes/m1.obj", "out": "out/b.png"},
            {"mesh": "meshes/m1.obj", "out": "out/c.png", "lighting": "sideways"},
            {"mesh": "meshes/x.txt", "out": "out/d.png"}]
    manifest = make_manifest(tmp_path, jobs)
    (tmp_path / "meshes" / "x.txt").write_text("v 0 0 0\n")
    assert run_batch(manifest, force=False)["baked"] == 2
    os.unlink(tmp_path / "out" / "b.obj")
    before = snapshot(str(tmp_path))
    # exits as the real run would: 3, two jobs would fail
    assert cli_main(["batch", manifest, "--dry-run", "--json"]) == 3
    rep = json.loads(capsys.readouterr().out)
    assert [j["status"] for j in rep["jobs"]] == ["skip", "bake", "fail", "fail"]
    assert "sideways" in rep["jobs"][2]["error"] and ".txt" in rep["jobs"][3]["error"]
    assert rep["dry_run"] and (rep["bake"], rep["skip"], rep["fail"]) == (1, 1, 2)
    assert snapshot(str(tmp_path)) == before


def test_dry_run_says_each_job_once_and_exits_as_the_run_would(tmp_path):
    meshes(tmp_path, 1)
    manifest = make_manifest(tmp_path, [
        {"mesh": "meshes/m0.obj", "out": "out/a.png"},
        {"mesh": "meshes/m0.obj", "out": "out/b.png", "lighting": "sideways"},
        {"mesh": "meshes/m0.obj", "out": "out/c.png", "resolution": -4}])
    out = subprocess.run(BAKE + ["batch", manifest, "--dry-run"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 3, out.stderr
    for name in ("a.png", "b.png", "c.png"):
        assert sum(name in ln for ln in out.stderr.splitlines()) == 1, out.stderr
    assert "2 would fail" in out.stderr
    ok = make_manifest(tmp_path, [{"mesh": "meshes/m0.obj", "out": "out/a.png"}],
                       name="ok.toml")
    assert subprocess.run(BAKE + ["batch", ok, "--dry-run"], capture_output=True,
                          timeout=120).returncode == 0


def test_events_log_dir_and_a_line_per_job_without_a_terminal(tmp_path):
    meshes(tmp_path, 2)
    manifest = make_manifest(tmp_path, [{"mesh": "meshes/m0.obj", "out": "out/a.png"},
                                        {"mesh": "meshes/m1.obj", "out": "out/b.png"}])
    events, logs, files = tmp_path / "ev.jsonl", tmp_path / "logs", tmp_path / "files.json"
    out = subprocess.run(BAKE + ["batch", manifest, "--jobs", "2", "--events", str(events),
                                 "--log-dir", str(logs), "--output-manifest", str(files)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("bake batch: baked")]
    assert len(lines) == 2 and "out/a.png" in out.stderr  # manifest-relative names
    ev = [json.loads(ln) for ln in events.read_text().splitlines()]
    assert all(e["schema"] == 1 for e in ev)
    kinds = [e["event"] for e in ev]
    assert kinds[0] == "batch_start" and kinds[-1] == "batch_end"
    assert kinds.count("job_start") == 2 and kinds.count("job_end") == 2
    end = [e for e in ev if e["event"] == "job_end"][0]
    assert {"status", "seconds", "stages", "warnings", "outputs"} <= set(end)
    assert sorted(os.listdir(logs)) == ["0001-a.png.log", "0002-b.png.log"]
    assert "baked" in (logs / "0001-a.png.log").read_text()
    doc = json.loads(files.read_text())
    listed = {f["path"]: f for j in doc["jobs"] for f in j["files"]}
    assert {"out/a.png", "out/a.obj", "out/a.mtl", "out/b.png"} <= set(listed)
    import hashlib
    assert listed["out/a.png"]["sha256"] == hashlib.sha256(
        (tmp_path / "out" / "a.png").read_bytes()).hexdigest()
    # a re-run lists the skipped jobs' files too
    assert run_batch(manifest, output_manifest=files)["skipped"] == 2
    assert {f["path"] for j in json.loads(files.read_text())["jobs"] for f in j["files"]} \
        == set(listed)


def test_timeout_fails_its_job_alone_and_retries_count(tmp_path):
    """A real worker process running past its job's timeout is killed."""
    meshes(tmp_path, 2)
    write_grid_obj(tmp_path / "meshes" / "big.obj", n=60)
    jobs = [{"mesh": "meshes/big.obj", "out": "out/slow.png", "uv": "unwrap",
             "resolution": 2048, "aa": "ssaa:8", "timeout": 0.5, "retries": 1},
            {"mesh": "meshes/m0.obj", "out": "out/ok.png"}]
    manifest = make_manifest(tmp_path, jobs)
    rep = run_batch(manifest, jobs=2, cache=False)
    slow, ok = rep["jobs"]
    assert slow["status"] == "failed" and slow["error"] == "timed out after 0.5 s", slow
    assert slow["attempts"] == 2 and rep["retried"] == [slow["out"]]
    assert ok["status"] == "baked"
    assert not glob.glob(str(tmp_path / "out" / "slow*"))


def test_two_concurrent_batches_bake_each_job_once(tmp_path):
    meshes(tmp_path, 3)
    manifest = make_manifest(tmp_path, [{"mesh": f"meshes/m{i}.obj", "out": f"out/j{i}.png"}
                                        for i in range(3)])
    procs = [subprocess.Popen(BAKE + ["batch", manifest, "--json"], stdout=subprocess.PIPE,
                              stderr=subprocess.DEVNULL, text=True) for _ in range(2)]
    reps = [json.loads(p.communicate(timeout=180)[0]) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert sum(r["baked"] for r in reps) == 3, reps  # each job baked by one batch
    assert sum(r["skipped"] for r in reps) == 3


@pytest.mark.parametrize("ext", [".exr", ".tif", ".tx"])
def test_float_and_tiff_outputs_are_byte_identical_across_runs(tmp_path, monkeypatch, ext):
    import OpenImageIO as oiio

    import baker

    meshes(tmp_path, 1)
    mesh = str(tmp_path / "meshes" / "m0.obj")
    digests = []
    for i in range(2):
        if i:
            time.sleep(1.1)  # DateTime has whole seconds
        out = str(tmp_path / f"r{i}{ext}")
        baker.bake(mesh, out, mesh_out="", resolution=RES, uv="keep")
        digests.append(open(out, "rb").read())
    assert digests[0] == digests[1]
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    baker.bake(mesh, str(tmp_path / f"e{ext}"), mesh_out="", resolution=RES, uv="keep")
    spec = oiio.ImageInput.open(str(tmp_path / f"e{ext}")).spec()
    assert spec.getattribute("DateTime") == "2023:11:14 22:13:20"


def bake_then_lose_the_worker(job, key):
    """Bake, then kill the Dask worker before its result reaches the client
    (once per job): the scheduler runs the task again elsewhere."""
    from baker.batch import run_job

    report = run_job(job, key)
    marker = job.out + ".lost"
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return report


def test_dask_recomputed_jobs_skip_and_the_report_says_so(tmp_path):
    distributed = pytest.importorskip("distributed")
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    meshes(tmp_path, 2)
    manifest = make_manifest(tmp_path, [{"mesh": "meshes/m0.obj", "out": "out/a.png"},
                                        {"mesh": "meshes/m1.obj", "out": "out/b.png"}])
    jobs = load_manifest(manifest)
    for job in jobs:
        job.run = "r1"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        from baker.batch import run_dask
        from baker.batch.jobs import check_job, plan_job

        todo = [(j, plan_job(j, check_job(j))["key"]) for j in jobs]
        done = []
        run_dask(todo, cluster.scheduler_address, done.append, task=bake_then_lose_the_worker)
    assert len(done) == 2
    for r in done:
        assert r["status"] == "baked" and r.get("recomputed") is True, r
        assert r["retried"] >= 1
        assert r["outputs"] and r["warnings"] == []
