"""Benchmark the geometry cache and incremental batches; prints figures.

    python scripts/bench_cache.py [--resolution 2048] [--work bench-out/cache] [--repeat 3]

1. A ~100k-triangle mesh (a jittered 320 x 160 torus grid, 102,400 faces, no
   UVs, so the cold bake runs the xatlas unwrap) is baked cold (empty cache),
   then warm (new brick, colour and light parameters; geometry from the
   cache), each as a `bake ... --json` command in a fresh process (wall time,
   interpreter start-up included) and the warm one also through the Python
   API in a warm process (bake time only).  Kernel build time is reported
   apart.
2. A batch of small jobs is run, then re-run unchanged: the re-run's time
   over the first run's is the batch re-run ratio.

Results go to stdout (a table) and <work>/bench_cache.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from make_meshes import write_obj  # noqa: E402

from baker.samples import grid_faces, torus  # noqa: E402

BAKE = [sys.executable, "-m", "baker.cli"]


def big_mesh(path: str) -> int:
    pos, nrm, faces = torus(320, 160)
    rng = np.random.default_rng(1)
    # a little jitter: xatlas-python 0.0.11 can crash on perfectly regular grids
    pos = pos + rng.normal(scale=2e-4, size=pos.shape)
    write_obj(path, pos, nrm, faces, "jittered torus, 102400 triangles")
    return int(faces.shape[0])


def grid_with_uvs(path: str, n: int, seed: int) -> None:
    t = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(t, t)
    rng = np.random.default_rng(seed)
    z = 0.05 * rng.standard_normal(x.shape)
    pos = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    uv = (np.stack([x.ravel(), y.ravel()], 1) + 1) * 0.45 + 0.05
    f = grid_faces(n, n, False, False) + 1
    with open(path, "w") as fh:
        fh.write("".join(f"v {a:.9f} {b:.9f} {c:.9f}\n" for a, b, c in pos))
        fh.write("".join(f"vt {a:.9f} {b:.9f}\n" for a, b in uv))
        fh.write("".join(f"f {a}/{a} {b}/{b} {c}/{c}\n" for a, b, c in f))


def run_cli(args: list[str]) -> tuple[float, dict]:
    t0 = time.perf_counter()
    proc = subprocess.run(BAKE + args, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"bake {' '.join(args)} failed: {proc.stderr.strip()}")
    return wall, json.loads(proc.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="2048")
    ap.add_argument("--work", default=os.path.join("bench-out", "cache"))
    ap.add_argument("--repeat", type=int, default=3, help="warm runs (median reported)")
    ap.add_argument("--out-ext", default="exr", help="texture format of the bakes")
    ap.add_argument("--batch-jobs", type=int, default=8)
    ap.add_argument("--batch-resolution", default="256")
    ap.add_argument("--skip-big", action="store_true", help="only the batch figures")
    ap.add_argument("--reuse-cache", action="store_true",
                    help="keep <work>/geometry-cache and skip the cold bake if it holds the "
                    "mesh (to re-measure warm bakes without minutes of unwrapping)")
    args = ap.parse_args()
    work = os.path.abspath(args.work)
    os.makedirs(work, exist_ok=True)
    figures: dict = {"resolution": args.resolution, "cpu_count": os.cpu_count()}
    try:
        figures["load_average"] = os.getloadavg()[0]
    except OSError:
        pass

    if not args.skip_big:
        mesh = os.path.join(work, "torus100k.obj")
        figures["triangles"] = big_mesh(mesh)
        cache = os.path.join(work, "geometry-cache")
        common = ["--resolution", args.resolution, "--cache-dir", cache, "--json"]
        out = os.path.join(work, f"brick.{args.out_ext}")
        cold_json = os.path.join(work, "cold.json")
        if args.reuse_cache and os.path.exists(cold_json):
            with open(cold_json) as fh:
                figures["cold"] = json.load(fh)
            print("cold bake: reusing the cache and the cold figures of an earlier run")
        else:
            shutil.rmtree(cache, ignore_errors=True)
            print(f"cold bake of {figures['triangles']} triangles at {args.resolution}^2 "
                  "(runs the xatlas unwrap; minutes) ...", flush=True)
            wall, rep = run_cli([mesh, "--out", out] + common)
            assert rep["cache"]["stored"], rep["cache"]
            figures["cold"] = {"wall_s": wall, "bake_s": rep["timings"]["total"],
                               "timings": rep["timings"],
                               "kernel_build_s": rep["kernel_build_seconds"]}
            with open(cold_json, "w") as fh:
                json.dump(figures["cold"], fh)
        warm = []
        for i in range(args.repeat):
            wall, rep = run_cli([mesh, "--out", out, "--brick-color", f"0.{i + 2},0.4,0.8",
                                 "--light-position", "1,1,4"] + common)
            assert rep["cache"]["hit"], rep["cache"]
            warm.append({"wall_s": wall, "bake_s": rep["timings"]["total"],
                         "timings": rep["timings"],
                         "kernel_build_s": rep["kernel_build_seconds"]})
        figures["warm_cli"] = warm
        # the Python API in a warm process (device and kernels ready)
        import baker

        api = []
        for i in range(args.repeat + 1):
            t0, c0 = time.perf_counter(), time.process_time()
            r = baker.bake(mesh, out, resolution=args.resolution, cache_dir=cache,
                           brick_size=f"0.{i + 2},0.1")
            assert r.cache["hit"]
            api.append({"wall_s": time.perf_counter() - t0, "timings": r.timings,
                        "cpu_s": time.process_time() - c0, "kernel_build_s": r.build_seconds})
        figures["warm_api"] = api[1:]  # the first call pays device start-up

    # --- batch re-run ratio
    bdir = os.path.join(work, "batch")
    shutil.rmtree(bdir, ignore_errors=True)
    os.makedirs(os.path.join(bdir, "meshes"))
    lines = ['cache_dir = "cache"', "[defaults]", f'resolution = "{args.batch_resolution}"',
             'uv = "keep"']
    for i in range(args.batch_jobs):
        grid_with_uvs(os.path.join(bdir, "meshes", f"g{i}.obj"), 8 + i, i)
        lines += ["[[job]]", f'mesh = "meshes/g{i}.obj"', f'out = "out/g{i}.{args.out_ext}"',
                  f"brick_color = [0.{i % 9 + 1}, 0.3, 0.2]"]
    manifest = os.path.join(bdir, "jobs.toml")
    with open(manifest, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    os.makedirs(os.path.join(bdir, "out"))
    runs = []
    for _ in range(2):
        wall, rep = run_cli(["batch", manifest, "--jobs", "2", "--json"])
        runs.append((wall, rep))
    first, rerun = runs
    assert first[1]["baked"] == args.batch_jobs and rerun[1]["skipped"] == args.batch_jobs
    figures["batch"] = {"jobs": args.batch_jobs, "first_wall_s": first[0],
                        "rerun_wall_s": rerun[0], "ratio": rerun[0] / first[0],
                        "first_report_s": first[1]["seconds"],
                        "rerun_report_s": rerun[1]["seconds"]}

    # --- table
    print(f"\nmachine: {os.cpu_count()} CPUs, load average {figures.get('load_average', 0):.1f}")
    if not args.skip_big:
        c = figures["cold"]
        wc = figures["warm_cli"]
        wa = figures["warm_api"]
        med = statistics.median
        print(f"{'':34s} {'wall s':>9s} {'bake s':>9s} {'build s':>8s}")
        print(f"{'cold bake (CLI, empty cache)':34s} {c['wall_s']:9.2f} {c['bake_s']:9.2f} "
              f"{c['kernel_build_s']:8.2f}")
        print(f"{'warm bake (CLI, new process)':34s} {med(w['wall_s'] for w in wc):9.2f} "
              f"{med(w['bake_s'] for w in wc):9.2f} {med(w['kernel_build_s'] for w in wc):8.2f}")
        print(f"{'warm bake (Python API, warm proc)':34s} {med(w['wall_s'] for w in wa):9.2f} "
              f"{med(w['timings']['total'] for w in wa):9.2f} "
              f"{med(w['kernel_build_s'] for w in wa):8.2f}")
        speed = c["bake_s"] / med(w["timings"]["total"] for w in wa)
        speed_cli = c["wall_s"] / med(w["wall_s"] for w in wc)
        print(f"cold / warm: {speed:.0f}x (bake time), {speed_cli:.0f}x (CLI wall time); "
              f"warm CPU time (all threads) {med(w['cpu_s'] for w in wa):.2f} s")
        t = wa[len(wa) // 2]["timings"]
        print("warm stages (s): " + ", ".join(f"{k} {v:.3f}" for k, v in t.items()))
        figures["speedup_bake"] = speed
        figures["speedup_cli_wall"] = speed_cli
    b = figures["batch"]
    print(f"batch of {b['jobs']} jobs at {args.batch_resolution}^2, --jobs 2: first run "
          f"{b['first_wall_s']:.2f} s, unchanged re-run {b['rerun_wall_s']:.2f} s "
          f"(ratio {b['ratio']:.3f}; in-run {b['first_report_s']:.2f} s vs "
          f"{b['rerun_report_s']:.3f} s)")
    with open(os.path.join(work, "bench_cache.json"), "w") as fh:
        json.dump(figures, fh, indent=1)


if __name__ == "__main__":
    main()
