"""The partitioned unwrap's pack, this tree against a git revision, one run.

    python scripts/bench_pack.py --against main [MESH ...] [--resolution 2048] [--margin 8]
    python scripts/bench_pack.py --against main --pack-times [MESH ...]

Default: for every mesh of ../shared/meshes (or the ones named), one
``scripts/bench_unwrap.py --one MESH partitioned RES MARGIN`` process per
tree, REV's first, then this tree's (cold, each a fresh process; REV is
checked out into a temporary git worktree, as compare_outputs.py does),
printed side by side: covered texels, texels per unit, the packer that won,
seconds of packing.  Coverage is deterministic; seconds depend on the load.

``--pack-times``: the charts made once per tree, then ``pack.pack_charts``
alone at 2048^2, 4096^2, 8192^2 and 16384^2 (does packing grow with the
resolution?).  Mesh names are files of ../shared/meshes or paths.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from compare_outputs import checked_out

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "meshes")
RESOLUTIONS = (2048, 4096, 8192, 16384)

PACK_TIMES = r"""
import sys, time
from baker.io.mesh import load_mesh
from baker.unwrap.atlas import charts_for
from baker.unwrap.pack import pack_charts
mesh = load_mesh(sys.argv[1])
charts, _ = charts_for(mesh, 2048, 2048, int(sys.argv[2]), 300.0, None, None)
for res in map(int, sys.argv[3:]):
    charts.skyline = None  # each resolution's whole pack: no search kept from charts_for
    t0 = time.perf_counter()
    p = pack_charts(charts, res, res, int(sys.argv[2]))
    print(res, charts.n_charts, p.packer, p.texels_per_unit, time.perf_counter() - t0)
"""


def env_for(tree: str) -> dict:
    return dict(os.environ, PYTHONPATH=tree)


def unwrap_row(tree: str, mesh: str, res: int, margin: int) -> dict:
    """bench_unwrap.py's measurement of `mesh` with `tree`'s baker."""
    proc = subprocess.run([sys.executable, os.path.join(tree, "scripts", "bench_unwrap.py"),
                           "--one", mesh, "partitioned", str(res), str(margin)],
                          capture_output=True, text=True, cwd=tree, env=env_for(tree))
    if proc.returncode != 0:
        return {"error": (proc.stderr.strip().splitlines() or ["?"])[-1][:120]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def coverage_table(trees: dict, meshes: list[str], res: int, margin: int) -> None:
    print(f"{'mesh':<26} {'charts':>6}  {'covered (rev -> this)':>22}  {'texels/unit':>21}  "
          f"{'packer':>17}  {'pack s':>11}")
    for mesh in meshes:
        a, b = (unwrap_row(t, mesh, res, margin) for t in trees.values())
        if "error" in a or "error" in b:
            print(f"{mesh:<26} failed: {a.get('error') or b.get('error')}")
            continue
        print(f"{mesh:<26} {b['charts']:>6}  {100 * a['covered']:>8.2f} -> "
              f"{100 * b['covered']:6.2f} %  {a['texel_density']:>9.4g} -> "
              f"{b['texel_density']:<9.4g}  {a['packer']:>7} -> {b['packer']:<7}  "
              f"{a['packing']:4.2f} -> {b['packing']:4.2f}", flush=True)


def pack_times(trees: dict, meshes: list[str], margin: int) -> None:
    for mesh in meshes:
        path = mesh if os.path.sep in mesh else os.path.join(SHARED, mesh)
        for name, tree in trees.items():
            proc = subprocess.run([sys.executable, "-c", PACK_TIMES, path, str(margin),
                                   *map(str, RESOLUTIONS)], capture_output=True, text=True,
                                  env=env_for(tree), cwd=tree)
            for line in proc.stdout.split("\n"):
                if line:
                    res, n, packer, tpu, secs = line.split()
                    print(f"{os.path.basename(path):<22} {name:<8} {res:>6}² {n:>6} charts "
                          f"{packer:<8} {float(tpu):>9.4g} texels/unit  pack {float(secs):5.2f} s",
                          flush=True)
            if proc.returncode != 0:
                print(f"{mesh} {name}: failed: {proc.stderr.strip()[-120:]}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="*")
    ap.add_argument("--against", required=True, help="git revision to compare with")
    ap.add_argument("--resolution", type=int, default=2048)
    ap.add_argument("--margin", type=int, default=8)
    ap.add_argument("--pack-times", action="store_true")
    a = ap.parse_args(argv)
    meshes = a.meshes or sorted(
        f for f in os.listdir(SHARED)
        if f.lower().endswith((".obj", ".ply", ".stl", ".off", ".glb", ".gltf")))
    with checked_out(a.against) as other:
        # the other tree's bench_unwrap.py finds meshes in ../shared/meshes
        os.symlink(os.path.dirname(SHARED), os.path.join(os.path.dirname(other), "shared"))
        trees = {a.against: other, "this": ROOT}
        if a.pack_times:
            pack_times(trees, meshes, a.margin)
        else:
            coverage_table(trees, meshes, a.resolution, a.margin)
    return 0


if __name__ == "__main__":
    sys.exit(main())
