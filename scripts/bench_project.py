"""Projection charting (baker/unwrap/project.py) beside the partitioned xatlas
charting (atlas.charts_for: the bake's, crowded rule included), one mesh,
each at the resolutions given, packed by pack.pack_charts, measured by
baker/unwrap/quality.py.

    python scripts/bench_project.py MESH [--res 1024 2048 4096] [--margin 8]
        [--which xatlas project] [--angle 45] [--subdiv 1]

Prints one JSON line per (method, resolution): wall and CPU seconds (this
process and its workers) of charting and of packing, charts, covered texels,
density spread, anisotropy, texels claimed twice (at up to 4096^2).
"""

from __future__ import annotations

import argparse
import json
import resource
import time


def cpu() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("mesh")
    ap.add_argument("--res", type=int, nargs="+", default=[1024, 2048, 4096])
    ap.add_argument("--margin", type=int, default=8)
    ap.add_argument("--which", nargs="+", default=["xatlas", "project"])
    ap.add_argument("--angle", type=float, default=45.0)
    ap.add_argument("--subdiv", type=int, default=1)
    ap.add_argument("--small", type=int, default=8)
    ap.add_argument("--no-quality", action="store_true")
    a = ap.parse_args()
    from baker.io.mesh import load_mesh
    from baker.reference.kernels import raster_coverage_count
    from baker.unwrap.atlas import charts_for
    from baker.unwrap.pack import pack_charts
    from baker.unwrap.project import project_charts
    from baker.unwrap.quality import covered_fraction, density_spread, mean_anisotropy

    mesh = load_mesh(a.mesh)
    proj = None
    for res in a.res:
        for which in a.which:
            w0, c0 = time.perf_counter(), cpu()
            if which == "xatlas":
                charts, _ = charts_for(mesh, res, res, a.margin, 300.0, None, None)
            else:
                if proj is None:
                    proj = project_charts(mesh, a.subdiv, a.angle, a.small)
                charts = proj
            w1, c1 = time.perf_counter(), cpu()
            charts.skyline = None if which == "project" else charts.skyline
            packed = pack_charts(charts, res, res, a.margin)
            w2, c2 = time.perf_counter(), cpu()
            row = {"mesh": a.mesh.split("/")[-1], "method": which, "res": res,
                   "chart_wall": round(w1 - w0, 2), "chart_cpu": round(c1 - c0, 2),
                   "pack_wall": round(w2 - w1, 2), "pack_cpu": round(c2 - c1, 2),
                   "pieces": charts.pieces, "charts": charts.n_charts, "packer": packed.packer}
            if not a.no_quality:
                pos = mesh.positions[charts.vmapping]
                q = min(res, 4096)
                row.update(
                    covered=round(covered_fraction(packed.uvs, charts.faces, res, res), 4),
                    spread=round(density_spread(packed.uvs, charts.faces, pos, res, res), 3),
                    aniso=round(mean_anisotropy(packed.uvs, charts.faces, pos), 4),
                    twice=int((raster_coverage_count(packed.uvs, charts.faces, q, q) > 1).sum()))
            print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
