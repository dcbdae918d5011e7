"""Chart options and piece sizes against charting CPU and the pack they give.

    python scripts/bench_chart_options.py [--mesh PATH] [--drop-tiny]
        [--resolution 2048] [--margin 8] [CONFIG ...]

Each CONFIG is a JSON object: xatlas ChartOptions fields (``max_cost``,
``max_chart_area_rel`` = max_chart_area as a multiple of the mesh's mean
chart area with the defaults, 520 charts on the skull, ...), ``piece``
(faces per piece, default 2000) and ``smooth`` (Taubin passes on the copy
xatlas sees; the bake keeps the real positions).  ``{}`` is today's
charting.  The mesh (default ../shared/meshes/skull.obj) is cut as the
bake cuts it, every piece charted in this process on one CPU (so CPU
seconds are not the machine's load; the pack's workers inherit that CPU,
so pack seconds are one CPU's too), then packed by ``pack.pack_charts``
at --resolution (2048) squared, --margin (8), and measured.  ``--drop-tiny``
removes the charts of at
most 2 faces before packing: how much could merging them into their
neighbours gain?

Prints one JSON line per config: CPU seconds of charting, pieces, charts
(``le2``: of at most 2 faces), the winning packer and its texels per unit
(``sky_tpu``: the skyline's alone), pack seconds, covered texels, density
spread and mean anisotropy (baker.unwrap.quality).  docs/unwrap.md "Open" has a
run on the skull.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SKULL = os.path.join(os.path.dirname(HERE), "shared", "meshes", "skull.obj")


def smoothed(mesh, passes: int):
    """A copy of `mesh` after `passes` Taubin passes (lambda 0.5, mu -0.53)."""
    import scipy.sparse as sp

    f, p = mesh.faces, mesh.positions.copy()
    n = p.shape[0]
    i = np.concatenate([f[:, 0], f[:, 1], f[:, 2], f[:, 1], f[:, 2], f[:, 0]])
    j = np.concatenate([f[:, 1], f[:, 2], f[:, 0], f[:, 0], f[:, 1], f[:, 2]])
    adj = sp.csr_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    adj.data[:] = 1.0
    deg = np.maximum(np.asarray(adj.sum(axis=1)).ravel(), 1.0)[:, None]
    for _ in range(passes):
        p = p + 0.5 * (adj @ p / deg - p)
        p = p - 0.53 * (adj @ p / deg - p)
    return dataclasses.replace(mesh, positions=p)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="*", default=["{}"])
    ap.add_argument("--mesh", default=SKULL)
    ap.add_argument("--drop-tiny", action="store_true")
    ap.add_argument("--resolution", type=int, default=2048)
    ap.add_argument("--margin", type=int, default=8)
    a = ap.parse_args(argv)
    if not os.path.exists(a.mesh):
        print(f"no mesh at {a.mesh}", file=sys.stderr)
        return 2
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    import xatlas

    import baker.unwrap.worker as worker
    from baker.io.mesh import load_mesh
    from baker.unwrap import charts as charts_mod
    from baker.unwrap.layouts import skyline_pack
    from baker.unwrap.pack import pack_charts
    from baker.unwrap.partition import partition_faces
    from baker.unwrap.quality import covered_fraction, density_spread, mean_anisotropy

    def chart_options(opts: dict):
        c = xatlas.ChartOptions()
        for k, v in opts.items():
            if hasattr(c, k):
                setattr(c, k, v)
        return c

    worker.chart_options = chart_options  # every ChartOptions field, not only the bake's
    mesh = load_mesh(a.mesh)
    tri = mesh.positions[mesh.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                axis=1).sum()
    for text in a.configs:
        cfg = json.loads(text)
        size, passes = int(cfg.pop("piece", 2000)), int(cfg.pop("smooth", 0))
        opts = {**charts_mod.CHART_OPTIONS, **cfg}
        if "max_chart_area_rel" in opts:
            opts["max_chart_area"] = float(opts.pop("max_chart_area_rel") * area / 520)
        seen = smoothed(mesh, passes) if passes else mesh
        pieces = partition_faces(mesh.positions, mesh.faces, size)
        inputs = {k: charts_mod._piece_input(seen, idx) for k, idx in enumerate(pieces)}
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        results = {k: worker.chart_one(d["positions"], d["faces"], d["normals"], opts)
                   for k, d in inputs.items()}
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu = r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime
        # the real positions: vmapping indexes the mesh either way
        charts = charts_mod._assemble(mesh, pieces, inputs, results)
        counts = np.bincount(charts.chart)
        tiny = int((counts <= 2).sum())
        if a.drop_tiny:
            keep = counts[charts.chart] > 2
            charts = charts_mod.Charts(uvs=charts.uvs, faces=charts.faces[keep],
                                       chart=(np.cumsum(counts > 2) - 1)[charts.chart[keep]],
                                       vmapping=charts.vmapping, pieces=charts.pieces)
        t0 = time.perf_counter()
        res, margin = a.resolution, a.margin
        packed = pack_charts(charts, res, res, margin)
        seconds = time.perf_counter() - t0
        pos = mesh.positions[charts.vmapping]
        print(json.dumps({
            "piece": size, "smooth": passes, **cfg, "cpu": round(cpu, 2),
            "pieces": len(pieces), "charts": charts.n_charts, "le2": tiny,
            "packer": packed.packer, "tpu": round(packed.texels_per_unit, 2),
            "sky_tpu": round(skyline_pack(charts, res, res, margin)[1], 2),
            "pack_s": round(seconds, 2),
            "covered": round(covered_fraction(packed.uvs, charts.faces, res, res), 4),
            "spread": round(density_spread(packed.uvs, charts.faces, pos, res, res), 3),
            "aniso": round(mean_anisotropy(packed.uvs, charts.faces, pos), 4)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
