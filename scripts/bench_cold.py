"""Whole cold bakes of big meshes (issue 9's targets): a generated
102,400-triangle torus and the shared skull at 2048², a generated
1,000,000-triangle torus at 4096²; no cache, EXR + OBJ, default options.
Prints wall seconds, stage timings and peak RSS (this process and its
largest worker).

    python scripts/bench_cold.py [--skip-1m]
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time

import trimesh

import baker

SHARED = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "..",
                      "shared", "meshes", "skull.obj")


def cases(skip_1m: bool) -> list[tuple[str, object, int]]:
    out = [("torus-102k", trimesh.creation.torus(major_radius=1.0, minor_radius=0.4,
                                                 major_sections=320, minor_sections=160), 2048)]
    if os.path.exists(SHARED):
        out.append(("skull", SHARED, 2048))
    if not skip_1m:
        out.append(("torus-1m", trimesh.creation.torus(major_radius=1.0, minor_radius=0.4,
                                                       major_sections=1000, minor_sections=500),
                    4096))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-1m", action="store_true", help="leave out the 1M-triangle mesh")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name, mesh, res in cases(args.skip_1m):
            t0 = time.perf_counter()
            r = baker.bake(mesh, os.path.join(tmp, f"{name}.exr"), resolution=res, cache=False)
            wall = time.perf_counter() - t0
            stages = {k: round(v, 2) for k, v in r.timings.items()}
            print(f"{name}: {r.uvmesh.faces.shape[0]:,} triangles at {res}², {wall:.2f} s {stages}")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1e6
    print(f"peak RSS {peak:.2f} GB (largest worker {child:.2f} GB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
