"""The projection charting of this tree beside another revision's, mesh by
mesh, in one run.

    python scripts/compare_projection.py --against REV MESH... [--rounds 3] [--lying]

REV is checked out in a temporary git worktree; for each mesh a process of
each tree (REV first, then this one) charts it by projection
(``project_charts``, best of --rounds seconds), packs the charts with the
NumPy packers (``pack_charts(..., xatlas=False)``, as a projection bake
does) at 1024², 2048² and 4096², margin 8, and rasterizes them exactly.
Prints a table: charts, area-weighted anisotropy, charting seconds and the
covered texels (%) with the pack's seconds at each size.  ``--lying`` adds
a row of this tree whose skyline lays the charts out as they lie only (not
also turned a quarter), to tell the charting's part from the packing's.
"""

from __future__ import annotations

import argparse
import os
import sys

from compare_outputs import checked_out, run_in_tree

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SIZES = (1024, 2048, 4096)

# run in each tree's interpreter path: one mesh, one JSON line
WORKER = r'''
import json, sys, time
from baker.io.mesh import load_mesh
from baker.reference.kernels import raster_reference
from baker.unwrap import quality
from baker.unwrap.pack import pack_charts
from baker.unwrap.project import project_charts
path, rounds, lying = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "lying"
sizes = [int(s) for s in sys.argv[4:]]
if lying:  # the skyline of the charts as they lie only, never turned
    from baker.unwrap import layouts

    def as_lying(c, w, h, m):
        uvs, density = layouts._skyline_fit(c, c.uvs, layouts.chart_sides(c)[0], w, h, m)
        return uvs, density, density

    layouts._skyline_search = as_lying
mesh = load_mesh(path)
best = float("inf")
for _ in range(rounds):
    t0 = time.perf_counter()
    charts = project_charts(mesh)
    best = min(best, time.perf_counter() - t0)
row = {"charts": charts.n_charts, "seconds": best,
       "anisotropy": quality.mean_anisotropy(charts.uvs, charts.faces,
                                             mesh.positions[charts.vmapping]),
       "covered": [], "pack_seconds": []}
for r in sizes:
    t0 = time.perf_counter()
    packed = pack_charts(charts, r, r, 8, xatlas=False)
    row["pack_seconds"].append(time.perf_counter() - t0)
    row["covered"].append(float((raster_reference(packed.uvs, charts.faces, r, r) > 0).mean()))
print(json.dumps(row))
'''


def measure(tree: str, mesh: str, rounds: int, lying: bool = False) -> dict:
    return run_in_tree(tree, WORKER, mesh, str(rounds), "lying" if lying else "both",
                       *map(str, SIZES))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", required=True, help="the other revision (git)")
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--lying", action="store_true",
                    help="also this tree with the skyline of the charts as they lie only")
    args = ap.parse_args(argv)
    # (compare_outputs' checkout gives the other tree its own kernels/)
    with checked_out(args.against) as other:
        print("| mesh | tree | charts | anisotropy | charting s | "
              + " | ".join(f"{r}² covered % (pack s)" for r in SIZES) + " |")
        print("|---|---|---:|---:|---:|" + "---:|" * len(SIZES))
        for mesh in args.meshes:
            name = os.path.basename(mesh)
            runs = [(args.against, other, False), ("this tree", ROOT, False)]
            if args.lying:
                runs.append(("this tree, as they lie", ROOT, True))
            for label, tree, lying in runs:
                row = measure(tree, os.path.abspath(mesh), args.rounds, lying)
                cells = " | ".join(f"{100 * c:.1f} ({s:.3f})" for c, s in
                                   zip(row["covered"], row["pack_seconds"], strict=True))
                print(f"| {name} | {label} | {row['charts']} | {row['anisotropy']:.3f} | "
                      f"{row['seconds']:.3f} | {cells} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
