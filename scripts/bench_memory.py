"""Peak memory of a large bake: runs `bake` in a child process and prints its
peak resident set size and stage timings.

    python scripts/bench_memory.py [--resolution 16384] [--mesh meshes/torus.obj]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--mesh", default=os.path.join(here, "meshes", "torus.obj"))
    ap.add_argument("--resolution", default="16384")
    ap.add_argument("--out", default=None, help="texture path (default: a temp .exr)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or os.path.join(tmp, "big.exr")
        cmd = [sys.executable, "-m", "baker.cli", args.mesh, "--out", out, "--resolution",
               args.resolution, "--json", "--quiet"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        peak_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return proc.returncode
        report = json.loads(proc.stdout)
        size = os.path.getsize(out) / 2**20
    print(f"resolution {args.resolution}: peak RSS {peak_mib:.0f} MiB, wall {wall:.1f} s, "
          f"texture {size:.0f} MiB")
    print("stage seconds:", json.dumps(report["timings"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
