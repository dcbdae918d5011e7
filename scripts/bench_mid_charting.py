"""The chartings and packs of mid-size meshes (10,000-50,000 faces), the
figures behind `partition.MID_MESH_FACES` (one merged charting) and
`pack.coarse_factor` (xatlas' search on half the side up to 2048²).

    python scripts/bench_mid_charting.py MESH... [--res 1024 2048] [--margin 8]

For each mesh and resolution, the two chartings `atlas.charts_for` could
make (``plain``: pieces of `piece_faces`, `charts.CHART_OPTIONS`;
``merged``: pieces given `CROWDED_ROOM`, `atlas.CROWDED_OPTIONS`), each
charted by the warm workers (an untimed charting first starts them):
seconds, charts, the share of the texture their gutters would take
(`partition.gutter_share`), the skyline's texels per unit and
`pack.pack_charts`' (winning packer, seconds).  Then the merged charts
packed by xatlas on the full grid and on `coarse_factor`'s (``grid``:
factor, texels per unit, seconds), the NumPy packers' answer the same in
both.  One JSON line each.  scripts/decimated_meshes.py makes mid-size
meshes from the shared scans.
"""

from __future__ import annotations

import argparse
import json
import os
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--res", type=int, nargs="+", default=[1024, 2048])
    ap.add_argument("--margin", type=int, default=8)
    a = ap.parse_args(argv)

    from baker.io.mesh import load_mesh
    from baker.unwrap import pack
    from baker.unwrap.atlas import CROWDED_OPTIONS
    from baker.unwrap.charts import CHART_OPTIONS, PIECE_FACES, chart_mesh
    from baker.unwrap.layouts import skyline_pack
    from baker.unwrap.partition import CROWDED_ROOM, gutter_share, piece_faces

    m = a.margin
    for path in a.meshes:
        mesh = load_mesh(path)
        name = os.path.basename(path)
        chart_mesh(mesh, piece_faces=PIECE_FACES, timeout=300.0)  # the workers started
        for res in a.res:
            merged = None
            for kind, options, room in (("plain", CHART_OPTIONS, 16),
                                        ("merged", CROWDED_OPTIONS, CROWDED_ROOM)):
                size = piece_faces(mesh.n_faces, res, res, m, PIECE_FACES, room)
                t0 = time.perf_counter()
                charts = chart_mesh(mesh, piece_faces=size, options=options, timeout=300.0)
                seconds = time.perf_counter() - t0
                gutter = pack.gutter_for(charts.n_charts, res, res, m)
                sky = skyline_pack(charts, res, res, gutter)[1]
                t0 = time.perf_counter()
                packed = pack.pack_charts(charts, res, res, m)
                print(json.dumps({
                    "mesh": name, "faces": mesh.n_faces, "res": res, "charting": kind,
                    "piece_faces": size, "seconds": round(seconds, 3),
                    "charts": charts.n_charts,
                    "gutter_share": round(gutter_share(charts.n_charts, res, res, m), 4),
                    "skyline_tpu": round(sky, 4), "packed_tpu": round(packed.texels_per_unit, 4),
                    "packer": packed.packer, "pack_seconds": round(time.perf_counter() - t0, 3),
                }), flush=True)
                merged = charts
            grids = {}
            real = pack.coarse_factor
            for label, factor in (("full", lambda *_: 1), ("coarse", real)):
                pack.coarse_factor = factor
                try:
                    t0 = time.perf_counter()
                    packed = pack.pack_charts(merged, res, res, m)
                    grids[label] = {"factor": factor(merged, res, res, m),
                                    "tpu": round(packed.texels_per_unit, 4),
                                    "packer": packed.packer,
                                    "seconds": round(time.perf_counter() - t0, 3)}
                finally:
                    pack.coarse_factor = real
            print(json.dumps({"mesh": name, "res": res, "grid": grids}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
