"""Re-packs of cached charts at a texel density: the unwrap stage of
``bake MESH --texel-density T`` once the mesh's charts are in the cache.

    python scripts/bench_repack.py [--runs 3] [MESH ...]

For each mesh: one bake fills a fresh cache's charts, then ``--runs`` bakes
(each a whole process: a density bake keys no raster entry, so each packs
the cached charts again) report their unwrap stage (``--json`` timings);
the median is printed with the charts' count and the packer that won.  The
meshes: generated bent strips (1,500 and 3,000 charts of 4 faces: the
latter past XATLAS_MAX_CHARTS) and, where ../shared/meshes has them, the
skull and nefertiti (partitioned charts) and CesiumMilkTruck.glb.  T is
chosen so that each texture is about 2048 a side.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "meshes")


def strips(count: int, path: str) -> str:
    """`count` disjoint bent strips (two quads at an angle, 4 faces each),
    randomly sized and turned, as an OBJ without UVs: one chart each."""
    rng = np.random.default_rng(1)
    lines, base = [], 1
    for _ in range(count):
        s = rng.uniform(0.02, 0.1)
        w = rng.uniform(0.3, 1.0) * s
        a = rng.uniform(0.2, 0.6)
        v = np.array([[0, 0, 0], [s, 0, 0], [0, w, 0], [s, w, 0],
                      [0, w + w * math.cos(a), w * math.sin(a)],
                      [0.7 * s, w + w * math.cos(a), w * math.sin(a)]])
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        v = v @ q.T + rng.uniform(-3, 3, 3)
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v]
        lines += [f"f {base + i} {base + j} {base + k}"
                  for i, j, k in ((0, 1, 3), (0, 3, 2), (2, 3, 5), (2, 5, 4))]
        base += 6
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path


def area(mesh: str) -> float:
    sys.path.insert(0, ROOT)
    from baker.io.mesh import load_mesh
    from baker.unwrap.density import surface_area

    md = load_mesh(mesh)
    return surface_area(md.positions, md.faces)


def bake(mesh: str, density: float, out: str, cache: str) -> dict:
    cmd = [sys.executable, "-m", "baker.cli", mesh, "--out", out, "--texel-density",
           f"{density:.6g}", "--lighting", "none", "--cache-dir", cache, "--quiet", "--json"]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True,
                                     cwd=ROOT).stdout)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("meshes", nargs="*")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-repack-") as tmp:
        meshes = args.meshes or [strips(1500, os.path.join(tmp, "strips-1500.obj")),
                                 strips(3000, os.path.join(tmp, "strips-3000.obj"))] + [
            p for p in (os.path.join(SHARED, n) for n in
                        ("skull.obj", "nefertiti-lowres.obj", "CesiumMilkTruck.glb"))
            if os.path.exists(p)]
        print("| mesh | charts | side | packer | unwrap stage s (median) | runs |")
        print("|---|---:|---:|---|---:|---|")
        for mesh in meshes:
            density = 2048 * math.sqrt(0.5 / area(mesh))
            cache = os.path.join(tmp, "cache-" + os.path.basename(mesh))
            out = os.path.join(tmp, "x.png")
            bake(mesh, density, out, cache)  # charts into the cache
            reports = [bake(mesh, density, out, cache) for _ in range(args.runs)]
            secs = [r["timings"]["unwrap"] for r in reports]
            u = reports[-1]["unwrap"]
            assert u.get("charts_cached"), f"{mesh}: the charts were not cached"
            print(f"| {os.path.basename(mesh)} | {u['charts']} | {u['resolution'][0]} | "
                  f"{u['packer']} | {statistics.median(secs):.2f} | "
                  f"{', '.join(f'{s:.2f}' for s in secs)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
