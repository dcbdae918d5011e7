"""Peak memory of a large bake: runs `bake` in a child process and prints its
peak resident set size and stage timings.

    python scripts/bench_memory.py [--resolution 16384] [--mesh meshes/torus.obj]
    BAKER_NO_CACHE=1 python scripts/bench_memory.py --resolution 2048,4096,8192,16384

With several resolutions (comma-separated) each is baked in its own child
process, in turn, and a table of every stage's time per texel (ns) follows,
with each stage's spread over the sizes (max / min - 1 of its ns a texel).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

PER_TEXEL = ("raster", "shade", "gutter", "write")


def bake_once(mesh: str, resolution: str, out: str | None) -> dict | None:
    """One bake in a child process: {"wall", "peak_mib", "mib", "timings"},
    or None (its stderr printed) when it failed."""
    with tempfile.TemporaryDirectory() as tmp:
        out = out or os.path.join(tmp, "big.exr")
        cmd = [sys.executable, "-m", "baker.cli", mesh, "--out", out, "--resolution",
               resolution, "--json", "--quiet"]
        t0 = time.perf_counter()
        with tempfile.TemporaryFile("w+") as err:
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
            stdout = proc.stdout.read()
            # reaped here, for this child's own peak (RUSAGE_CHILDREN keeps
            # the largest of every child so far)
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
            proc.stdout.close()
            wall = time.perf_counter() - t0
            if proc.returncode != 0:
                err.seek(0)
                print(err.read(), file=sys.stderr)
                return None
        size = os.path.getsize(out) / 2**20
    peak = usage.ru_maxrss
    return {"wall": wall, "peak_mib": peak / 1024, "mib": size,
            "timings": json.loads(stdout)["timings"]}


def per_texel_table(runs: dict[str, dict]) -> str:
    """ns a texel of each stage at each resolution, and each stage's spread."""
    sizes = list(runs)
    lines = [f"{'ns / texel':10s}" + "".join(f"{s:>10s}" for s in sizes) + f"{'spread':>10s}"]
    for stage in PER_TEXEL:
        ns = [runs[s]["timings"].get(stage, 0.0) * 1e9 / texels(s) for s in sizes]
        spread = max(ns) / min(ns) - 1 if min(ns) > 0 else float("nan")
        lines.append(f"{stage:10s}" + "".join(f"{v:10.2f}" for v in ns) + f"{spread:10.0%}")
    return "\n".join(lines)


def texels(resolution: str) -> int:
    w, _, h = resolution.partition("x")
    return int(w) * int(h or w)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--mesh", default=os.path.join(here, "meshes", "torus.obj"))
    ap.add_argument("--resolution", default="16384",
                    help="N, WxH, or several comma-separated (a per-texel table follows)")
    ap.add_argument("--out", default=None, help="texture path (default: a temp .exr)")
    args = ap.parse_args()
    runs = {}
    for res in args.resolution.split(","):
        r = bake_once(args.mesh, res, args.out)
        if r is None:
            return 1
        runs[res] = r
        print(f"resolution {res}: peak RSS {r['peak_mib']:.0f} MiB, wall {r['wall']:.1f} s, "
              f"texture {r['mib']:.0f} MiB")
        print("stage seconds:", json.dumps(r["timings"]), flush=True)
    if len(runs) > 1:
        print(per_texel_table(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
