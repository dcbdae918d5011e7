"""Whole cold `bake` processes of this tree against REV's, alternating, on
the same mesh files: before and after a change, in one run.

    python scripts/bench_process.py --against REV MESH... [--resolution 1024]
        [--rounds 5] [--flags "--lighting none --aa analytic"]

MESH: a mesh file, or one of `bake bench --cold`'s names (skull,
icosphere-1.3m, torus-102k), written as that bench writes them (triangles
only, no UVs, so both trees unwrap them).  Each round runs REV then this
tree on every mesh (the order flipped every other round, so a drift of the
machine's speed falls on both alike), `--no-cache`, after one untimed run
of each.  Prints each tree's median seconds, the ratio (this tree / REV)
and whether the two trees wrote the same files (the UV mesh compared past
its `mtllib` line, which names the file).
"""

from __future__ import annotations

import argparse
import filecmp
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare_outputs import ROOT, checked_out  # noqa: E402


def one_bake(tree: str, mesh: str, out: str, res: int, flags: list[str]) -> float:
    """Wall seconds of one `bake` process of `tree`."""
    cmd = [sys.executable, "-m", "baker.cli", mesh, "--out", out, "--resolution", str(res),
           "--no-cache", "--quiet", *flags]
    t0 = time.perf_counter()
    run = subprocess.run(cmd, cwd=tree, env=dict(os.environ, PYTHONPATH=tree),
                         capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - t0
    if run.returncode:
        raise SystemExit(f"{tree}: {' '.join(cmd)}: {run.stderr.strip()}")
    return seconds


def same_outputs(a: str, b: str) -> bool:
    """Whether bakes a and b (texture paths) wrote the same texture and UV mesh."""
    if not filecmp.cmp(a, b, shallow=False):
        return False
    obj_a, obj_b = (os.path.splitext(p)[0] + ".obj" for p in (a, b))
    with open(obj_a, "rb") as fa, open(obj_b, "rb") as fb:
        return [ln for ln in fa if not ln.startswith(b"mtllib")] == \
            [ln for ln in fb if not ln.startswith(b"mtllib")]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, help="git revision to compare this tree with")
    ap.add_argument("meshes", nargs="+", help="mesh files or bench --cold names")
    ap.add_argument("--resolution", type=int, default=1024)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--flags", default="--lighting none --aa analytic",
                    help="bake flags of every run, one string")
    args = ap.parse_args()
    flags = shlex.split(args.flags)
    sys.path.insert(0, ROOT)
    from baker.bench.cold import mesh_file

    with tempfile.TemporaryDirectory(prefix="bench-process-") as tmp, \
            checked_out(args.against) as other:
        meshes = [(os.path.basename(m), mesh_file(m, tmp)) for m in args.meshes]
        missing = [name for name, path in meshes if path is None]
        if missing:
            raise SystemExit(f"not found: {', '.join(missing)}")
        trees = {"rev": other, "here": ROOT}
        times = {(name, t): [] for name, _ in meshes for t in trees}
        outs = {(name, t): os.path.join(tmp, f"{i}-{t}.png") for i, (name, _) in
                enumerate(meshes) for t in trees}
        for r in range(args.rounds + 1):
            order = list(trees) if r % 2 == 0 else list(trees)[::-1]
            for name, path in meshes:
                for t in order:
                    s = one_bake(trees[t], path, outs[name, t], args.resolution, flags)
                    if r:  # round 0: untimed (the files and kernels read from disk once)
                        times[name, t].append(s)
        print(f"{args.resolution}², {args.rounds} rounds, flags: {args.flags}; "
              f"REV = {args.against}")
        print("| mesh | REV s (median) | this tree s | ratio | same files |")
        print("|---|---:|---:|---:|---|")
        for name, _ in meshes:
            a, b = (statistics.median(times[name, t]) for t in trees)
            same = same_outputs(outs[name, "rev"], outs[name, "here"])
            print(f"| {name} | {a:.2f} | {b:.2f} | {b / a:.2f} | {'yes' if same else 'NO'} |")
            print(f"|   runs | {' '.join(f'{s:.2f}' for s in times[name, 'rev'])} | "
                  f"{' '.join(f'{s:.2f}' for s in times[name, 'here'])} | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
