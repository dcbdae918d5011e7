"""Blender's Smart UV Project beside the baker's unwraps, same meshes, one run.

    python scripts/bench_smartuv.py --blender-python PATH [--shared] [--resolution 2048]
        [--margin 8] [--no-whole] [--json OUT.json]

What users pick instead of xatlas (issue 9): Smart UV Project, run by
baker/bench/blender_worker.py in Blender's own interpreter (one where ``import
bpy`` works: ``pip install bpy`` gives Blender 5.x as a module; default
$BAKER_BLENDER_PYTHON). Its defaults (angle limit 66 degrees), twice:
island margin 0 (its default, no gutter) and (2 * margin + 1) / resolution
(``margin_method="FRACTION"``: the same empty gap between charts as the
baker's gutter rule). Blender gets the arrays the baker loads.

Per mesh: the seconds of Smart UV Project's operator alone and of its whole
process; the baker's unwrap (auto, the default; partitioned; and with
--no-whole left out, the whole-mesh xatlas), each a cold ``bake --uv unwrap
--unwrap-method M --no-cache`` process, its
unwrap stage as the process reports it (``timings.unwrap``). The atlases
are measured the same way (baker/unwrap/quality.py): covered texel centres at
resolution², density spread (90th / 10th area-weighted percentile of
texels per unit area), area-weighted mean anisotropy.

Meshes: the generated 102,400-triangle torus, the shared skull and the
bundled torus; --shared adds every mesh of ../shared/meshes (skipped when
that folder is absent).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(HERE), "shared", "meshes")
WORKER = os.path.join(HERE, "baker", "bench", "blender_worker.py")
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")


def mesh_files(tmp: str, shared: bool) -> list[tuple[str, str]]:
    """(name, path) of the meshes to measure; the generated torus is written
    to tmp as a PLY (exact float64 is not needed: both tools read the file)."""
    import trimesh

    from baker.samples import torus

    p, _, f = torus(320, 160)
    gen = os.path.join(tmp, "torus-102k.ply")
    trimesh.Trimesh(p, f, process=False).export(gen)
    out = [("torus-102k", gen), ("torus-9k", os.path.join(HERE, "meshes", "torus.obj"))]
    if os.path.isdir(SHARED):
        out.insert(1, ("skull", os.path.join(SHARED, "skull.obj")))
        if shared:
            out += [(n, os.path.join(SHARED, n)) for n in sorted(os.listdir(SHARED))
                    if n.endswith(MESH_SUFFIXES) and n != "skull.obj"]
    return out


def quality(uvs: np.ndarray, faces: np.ndarray, positions: np.ndarray, res: int) -> dict:
    from baker.unwrap.quality import covered_fraction, density_spread, mean_anisotropy

    return {"covered": covered_fraction(uvs, faces, res, res),
            "spread": density_spread(uvs, faces, positions, res, res),
            "aniso": mean_anisotropy(uvs, faces, positions)}


def smart_uv(python: str, path: str, res: int, margin: float, tmp: str) -> dict:
    """Smart UV Project with an island margin of `margin` texels at `res`."""
    from baker.io.mesh import load_mesh

    md = load_mesh(path)
    npz, out = os.path.join(tmp, "in.npz"), os.path.join(tmp, "uv.npz")
    np.savez(npz, positions=md.positions, faces=md.faces)
    t0 = time.perf_counter()
    proc = subprocess.run([python, WORKER, "smart-uv", npz, out, "--island-margin",
                           repr(margin / res)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return {"error": (proc.stderr.strip().splitlines() or ["?"])[-1][:200]}
    with np.load(out) as f:
        loop_uvs, seconds = f["loop_uvs"], float(f["seconds"])
    # one vertex per corner: the metrics need no shared vertices
    corners = np.arange(3 * md.n_faces).reshape(-1, 3)
    row = quality(loop_uvs.reshape(-1, 2), corners, md.positions[md.faces].reshape(-1, 3), res)
    return {**row, "seconds": seconds, "seconds_process": wall, "triangles": md.n_faces}


def baker_unwrap(method: str, path: str, res: int, margin: int, tmp: str) -> dict:
    from baker.io.mesh import load_mesh

    obj = os.path.join(tmp, "uv.obj")
    cmd = [sys.executable, "-m", "baker.cli", path, "--out", os.path.join(tmp, "t.png"),
           "--mesh-out", obj, "--uv", "unwrap", "--unwrap-method", method, "--resolution",
           str(res), "--margin", str(margin), "--no-cache", "--json", "--quiet",
           "--lighting", "none"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return {"error": (proc.stderr.strip().splitlines() or ["?"])[-1][:200]}
    report = json.loads(proc.stdout)
    um = load_mesh(obj)
    return {**quality(um.uvs, um.faces, um.positions, res),
            "seconds": report["timings"]["unwrap"], "seconds_process": wall,
            "charts": report["unwrap"].get("charts"), "triangles": report["triangles"]}


def line(name: str, tool: str, r: dict) -> str:
    if "error" in r:
        return f"| {name} | {tool} | failed: {r['error']} | | | | |"
    return (f"| {name} | {tool} | {r['seconds']:.2f} | {r['seconds_process']:.2f} | "
            f"{100 * r['covered']:.1f} % | {r['spread']:.3f} | {r['aniso']:.3f} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blender-python", default=os.environ.get("BAKER_BLENDER_PYTHON"))
    ap.add_argument("--shared", action="store_true", help="also every mesh of ../shared/meshes")
    ap.add_argument("--resolution", type=int, default=2048)
    ap.add_argument("--margin", type=int, default=8)
    ap.add_argument("--no-whole", action="store_true", help="skip whole-mesh xatlas")
    ap.add_argument("--only", help="comma list of mesh names to measure (e.g. torus-9k)")
    ap.add_argument("--json", help="write the rows here")
    a = ap.parse_args(argv)
    if not a.blender_python:
        print("needs --blender-python (an interpreter with bpy: pip install bpy)",
              file=sys.stderr)
        return 2
    # auto is what a bake without --unwrap-method runs (projection past
    # atlas.PROJECT_FACES faces, else partitioned)
    methods = ["auto", "partitioned"] + ([] if a.no_whole else ["whole"])
    rows = []
    print("| mesh | unwrap | seconds (op / stage) | whole process s | covered | spread | "
          "aniso |\n|---|---|---:|---:|---:|---:|---:|", flush=True)
    with tempfile.TemporaryDirectory(prefix="smartuv-") as tmp:
        only = set(a.only.split(",")) if a.only else None
        for name, path in mesh_files(tmp, a.shared or bool(only)):
            if only and name not in only:
                continue
            gap = 2 * a.margin + 1
            results = {
                "smart uv, margin 0": smart_uv(a.blender_python, path, a.resolution, 0, tmp),
                f"smart uv, {gap}-texel gap": smart_uv(a.blender_python, path, a.resolution,
                                                       gap, tmp),
            }
            for m in methods:
                results[f"bake {m}"] = baker_unwrap(m, path, a.resolution, a.margin, tmp)
            for tool, r in results.items():
                print(line(name, tool, r), flush=True)
                rows.append({"mesh": name, "tool": tool, **r})
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump({"resolution": a.resolution, "margin": a.margin, "rows": rows}, fh,
                      indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
