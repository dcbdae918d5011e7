"""Chart quality of the projection unwrap (baker/unwrap/project.py) beside
the partitioned xatlas unwrap and Blender's Smart UV Project at the same
gutter, on every mesh given (those without usable UVs), at 1024^2 and
2048^2, margin 8.

    python scripts/quality_project.py MESH... [--blender-python PY] [--res 1024 2048]

Prints one JSON line per (mesh, resolution, method): CPU seconds of the
unwrap (this process and its workers, ended after each unwrap so that
theirs count), charts, area-weighted anisotropy,
covered fraction, density spread, and texel centres claimed by two
triangles at 1024^2, 2048^2 and 4096^2 (the same UVs rasterized at each).
Smart UV runs with island margin (2 * margin + 1) / R (FRACTION), so its
charts keep our gutter; its figures are measured the same way.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import tempfile

import numpy as np

MARGIN = 8


def cpu() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def figures(uvs: np.ndarray, faces: np.ndarray, pos: np.ndarray, res: int) -> dict:
    """Quality of uvs (V, 2) float64, faces (F, 3) int64, pos (V, 3) float64 at res^2."""
    from baker.reference.kernels import raster_coverage_count
    from baker.unwrap.quality import density_spread, mean_anisotropy

    twice = {f"twice_{q}": int((raster_coverage_count(uvs, faces, q, q) > 1).sum())
             for q in (1024, 2048, 4096)}
    count = raster_coverage_count(uvs, faces, res, res)
    return {"anisotropy": round(mean_anisotropy(uvs, faces, pos), 4),
            "coverage": round(float((count > 0).mean()), 4),
            "spread": round(density_spread(uvs, faces, pos, res, res), 3), **twice}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--res", type=int, nargs="+", default=[1024, 2048])
    ap.add_argument("--methods", nargs="+", default=["project", "partitioned"])
    ap.add_argument("--blender-python")
    a = ap.parse_args()
    from baker.bench.blender import WORKER
    from baker.io.mesh import load_mesh
    from baker.unwrap import warm
    from baker.unwrap.atlas import choose_uvs

    for path in a.meshes:
        mesh = load_mesh(path)
        name = os.path.basename(path)
        for res in a.res:
            for method in a.methods:
                c0 = cpu()
                uvm = choose_uvs(mesh, "unwrap", res, res, MARGIN, 300.0, [], method=method)
                # the warm workers ended and waited for, so their CPU counts
                # among this process' children's
                warm.clear()
                row = {"mesh": name, "faces": mesh.n_faces, "res": res, "method": method,
                       "cpu_s": round(cpu() - c0, 2), "charts": uvm.charts,
                       **figures(uvm.uvs, uvm.faces, uvm.positions, res)}
                print(json.dumps(row), flush=True)
            if a.blender_python:
                with tempfile.TemporaryDirectory() as tmp:
                    src, dst = os.path.join(tmp, "m.npz"), os.path.join(tmp, "uv.npz")
                    np.savez(src, positions=mesh.positions, faces=mesh.faces)
                    subprocess.run([a.blender_python, WORKER, "smart-uv", src, dst,
                                    "--island-margin", repr((2 * MARGIN + 1) / res)],
                                   check=True, capture_output=True)
                    with np.load(dst) as f:
                        uvs = f["loop_uvs"].reshape(-1, 2)
                pos = mesh.positions[mesh.faces].reshape(-1, 3)
                corners = np.arange(uvs.shape[0]).reshape(-1, 3)
                row = {"mesh": name, "faces": mesh.n_faces, "res": res, "method": "smart-uv",
                       **figures(uvs, corners, pos, res)}
                print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
