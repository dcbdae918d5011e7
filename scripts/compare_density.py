"""The ``--texel-density`` pack of this tree beside another revision's, mesh
by mesh, in one run.

    python scripts/compare_density.py --against REV MESH... [--side 1024] [--udim]

REV is checked out in a temporary git worktree; for each mesh a process of
each tree (REV first, then this one) unwraps it as ``bake MESH
--texel-density D`` does (``choose_uvs``, ``--uv unwrap``, the default
method, margin 8), D the density whose first guess of the side is about
--side texels (0.6 * side / sqrt(surface area)).  Prints a table: charts,
the square side the pack found, the packer that won (skyline or xatlas), the
share of the square the charts' area covers at D, and the unwrap's
seconds.  With ``--udim``, as ``bake MESH --udim --texel-density D
--resolution SIDE`` does, D the density at which the charts' area would
fill about three tiles at the single-texture pack's 45 %: the number of
tiles (and the filled share of them) instead of the side.
"""

from __future__ import annotations

import argparse
import os
import sys

from compare_outputs import checked_out, run_in_tree

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# run in each tree's interpreter path: one mesh, one JSON line
WORKER = r'''
import json, math, sys, time
from baker.errors import BakeInputError
from baker.io.mesh import load_mesh
from baker.unwrap.atlas import choose_uvs
from baker.unwrap.density import surface_area
path, side, udim = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "udim"
mesh = load_mesh(path)
area = surface_area(mesh.positions, mesh.faces)
density = (side * math.sqrt(3 * 0.45 / area) if udim else 0.6 * side / math.sqrt(area))
report = {}
t0 = time.perf_counter()
try:
    uvm = choose_uvs(mesh, "unwrap", side, side, 8, 120.0, [], method="auto",
                     texel_density=density, report=report, udim=udim)
except BakeInputError as exc:  # e.g. a chart larger than a tile: the row says so
    print(json.dumps({"refused": str(exc), "density": density}))
    sys.exit(0)
print(json.dumps({"seconds": time.perf_counter() - t0, "side": report["resolution"][0],
                  "tiles": len(report.get("tiles", [])),
                  "charts": report.get("charts"), "packer": report.get("packer"),
                  "utilization": report.get("utilization"), "density": density}))
'''


def measure(tree: str, mesh: str, side: int, udim: bool = False) -> dict:
    return run_in_tree(tree, WORKER, mesh, str(side), "udim" if udim else "one")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", required=True, help="the other revision (git)")
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--side", type=int, default=1024)
    ap.add_argument("--udim", action="store_true", help="UDIM tiles of --side a side")
    args = ap.parse_args(argv)
    # (compare_outputs' checkout gives the other tree its own kernels/)
    with checked_out(args.against) as other:
        what = "tiles" if args.udim else "side"
        print(f"| mesh | density | charts | tree | {what} | packer | area / {what} | "
              "unwrap s |")
        print("|---|---:|---:|---|---:|---|---:|---:|")
        for mesh in args.meshes:
            name = os.path.basename(mesh)
            for label, tree in ((args.against, other), ("this tree", ROOT)):
                row = measure(tree, os.path.abspath(mesh), args.side, args.udim)
                if "refused" in row:
                    print(f"| {name} | {row['density']:.1f} | | {label} | refused: "
                          f"{row['refused']} | | | |", flush=True)
                    continue
                util = row["utilization"]
                util = f"{100 * util:.1f} %" if util is not None else "-"
                size = row["tiles"] if args.udim else row["side"]
                print(f"| {name} | {row['density']:.1f} | {row['charts']} | {label} | "
                      f"{size} | {row['packer']} | {util} | {row['seconds']:.2f} |",
                      flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
