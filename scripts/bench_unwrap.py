"""Whole-mesh against partitioned unwrap, cold, side by side; prints a table.

    python scripts/bench_unwrap.py [--quick] [--jobs N] [--json OUT.json]
    python scripts/bench_unwrap.py --quality [--resolution 2048] [--margin 8]

Targets (issue 9): each run is its own process (cold: nothing cached, the
interpreter and xatlas loaded fresh), the unwrap alone timed (``choose_uvs``
with --uv unwrap), then the atlas measured:

- torus-102k: baker.samples.torus(320, 160), 102,400 triangles, 2048^2, margin 8
- skull: /work/shared/meshes/skull.obj (100,002 triangles), 2048^2, margin 8
- torus-9k: the bundled meshes/torus.obj (9,216 triangles) at 16384^2, margin 8
- torus-1m: baker.samples.torus(1000, 500), 1,000,000 triangles, 4096^2,
  margin 8, partitioned only (a whole-mesh xatlas run of it segfaults with
  the default options and its retry times out after 300 s: issue 9)

Columns: seconds of the unwrap; covered: fraction of texel centres inside a
UV triangle (at 16384^2 the UV area, see baker.unwrap.quality.covered_fraction);
spread: 90th / 10th area-weighted percentile of per-triangle texels per unit
area; aniso: area-weighted mean ratio of the singular values of each
triangle's UV -> 3D Jacobian; rss: peak resident memory of the largest
process (the bake process or one worker), GB.

``--quality`` runs both methods on every mesh of /work/shared/meshes at one
resolution (skipped when that folder is absent).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(HERE), "shared", "meshes")
TARGETS = (  # name, resolution, methods
    ("torus-102k", 2048, ("whole", "partitioned")),
    ("skull", 2048, ("whole", "partitioned")),
    ("torus-9k", 16384, ("whole", "partitioned")),
    ("torus-1m", 4096, ("partitioned",)),
)


def load(name: str):
    """The named benchmark mesh as a MeshData."""
    from baker.io.mesh import build_mesh, load_mesh
    from baker.samples import torus

    if name == "torus-102k":
        p, n, f = torus(320, 160)
        return build_mesh(p, f, n)
    if name == "torus-1m":
        p, n, f = torus(1000, 500)
        return build_mesh(p, f, n)
    if name == "torus-9k":
        return load_mesh(os.path.join(HERE, "meshes", "torus.obj"))
    if name == "skull":
        return load_mesh(os.path.join(SHARED, "skull.obj"))
    return load_mesh(os.path.join(SHARED, name))


def run_one(name: str, method: str, res: int, margin: int, jobs: int | None) -> dict:
    """In this (fresh) process: unwrap, time it, measure the atlas."""
    from baker.unwrap.atlas import choose_uvs
    from baker.unwrap.quality import covered_fraction, density_spread, mean_anisotropy

    mesh = load(name)
    notes: list[str] = []
    t0 = time.perf_counter()
    uvm = choose_uvs(mesh, "unwrap", res, res, margin, 300.0, notes, method=method, jobs=jobs)
    seconds = time.perf_counter() - t0
    rss = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
              resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1e6
    rep = uvm.report
    return {
        "mesh": name, "method": method, "triangles": mesh.n_faces, "resolution": res,
        "seconds": seconds, "charting": rep.get("seconds_charting"),
        "packing": rep.get("seconds_packing"), "pieces": rep.get("pieces"),
        "charts": uvm.charts, "packer": rep.get("packer", "xatlas"),
        "covered": covered_fraction(uvm.uvs, uvm.faces, res, res),
        "spread": density_spread(uvm.uvs, uvm.faces, uvm.positions, res, res),
        "aniso": mean_anisotropy(uvm.uvs, uvm.faces, uvm.positions),
        "texel_density": rep.get("texel_density"), "rss_gb": rss, "notes": notes,
    }


def spawn(name: str, method: str, res: int, margin: int, jobs: int | None) -> dict:
    cmd = [sys.executable, __file__, "--one", name, method, str(res), str(margin)]
    if jobs:
        cmd += ["--jobs", str(jobs)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["?"])[-1]
        return {"mesh": name, "method": method, "resolution": res, "error": tail[:200]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def row(r: dict) -> str:
    if "error" in r:
        return f"{r['mesh']:<26} {r['method']:<12} {r['resolution']:>6}  failed: {r['error']}"
    return (f"{r['mesh']:<26} {r['method']:<12} {r['resolution']:>6} {r['triangles']:>9,} "
            f"{r['seconds']:>8.2f} {r['charts']:>7} {r['covered']:>8.3f} {r['spread']:>7.3f} "
            f"{r['aniso']:>6.3f} {r['rss_gb']:>6.2f}")


HEADER = (f"{'mesh':<26} {'method':<12} {'res':>6} {'triangles':>9} {'seconds':>8} "
          f"{'charts':>7} {'covered':>8} {'spread':>7} {'aniso':>6} {'rss GB':>6}")


def speedups(results: list[dict]) -> list[str]:
    by = {(r["mesh"], r["method"]): r for r in results if "error" not in r}
    out = []
    for (mesh, method), r in by.items():
        w = by.get((mesh, "whole"))
        if method == "partitioned" and w:
            out.append(f"{mesh}: partitioned {w['seconds'] / r['seconds']:.1f}x faster; covered "
                       f"{100 * (r['covered'] - w['covered']):+.1f} points; spread "
                       f"{r['spread'] / w['spread']:.2f}x whole's; aniso {r['aniso']:.3f} "
                       f"(whole {w['aniso']:.3f})")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--one", nargs=4, metavar=("MESH", "METHOD", "RES", "MARGIN"),
                    help=argparse.SUPPRESS)
    ap.add_argument("--quality", action="store_true", help="every mesh of ../shared/meshes")
    ap.add_argument("--quick", action="store_true", help="skip the 1M-triangle mesh")
    ap.add_argument("--resolution", type=int, default=2048, help="for --quality")
    ap.add_argument("--margin", type=int, default=8)
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--json", help="also write the results here")
    a = ap.parse_args(argv)
    if a.one:
        name, method, res, margin = a.one
        print(json.dumps(run_one(name, method, int(res), int(margin), a.jobs)))
        return 0
    if a.quality:
        if not os.path.isdir(SHARED):
            print(f"no {SHARED}: nothing to measure")
            return 0
        names = sorted(f for f in os.listdir(SHARED)
                       if f.lower().endswith((".obj", ".ply", ".stl", ".off", ".glb", ".gltf")))
        plan = [(n, a.resolution, ("whole", "partitioned")) for n in names]
    else:
        plan = [t for t in TARGETS if not (a.quick and t[0] == "torus-1m")
                and (t[0] != "skull" or os.path.isdir(SHARED))]
    print(f"{os.cpu_count()} CPUs, margin {a.margin}, each run a fresh process")
    print(HEADER)
    results = []
    for name, res, methods in plan:
        for method in methods:
            results.append(spawn(name, method, res, a.margin, a.jobs))
            print(row(results[-1]), flush=True)
    for line in speedups(results):
        print(line)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(results, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
