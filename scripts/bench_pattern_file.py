"""The built-in brick against the same brick as a pattern file
(examples/patterns/brickwork.cl): warm bakes of the torus, interleaved,
median shade seconds of each, and whether their pixels are equal.

    python scripts/bench_pattern_file.py [--resolution 2048] [--aa none] [--runs 9]
"""

import argparse
import os
import statistics
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402

from baker import bake  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=2048)
    ap.add_argument("--aa", default="none")
    ap.add_argument("--runs", type=int, default=9)
    args = ap.parse_args()
    mesh = os.path.join(ROOT, "meshes", "torus.obj")
    patterns = {"brick (built-in)": "brick",
                "brickwork.cl (file)": os.path.join(ROOT, "examples", "patterns",
                                                    "brickwork.cl")}
    with tempfile.TemporaryDirectory() as tmp:
        kw = dict(aa=args.aa, resolution=args.resolution, cache_dir=os.path.join(tmp, "cache"))
        seconds = {k: [] for k in patterns}
        pixels = {}
        for k, p in patterns.items():  # warm: kernels built, geometry cached
            bake(mesh, os.path.join(tmp, "warm.png"), pattern=p, **kw)
            pixels[k] = bake(mesh, None, pattern=p, **{**kw, "resolution": 256}).color
        for _ in range(args.runs):
            for k, p in patterns.items():
                r = bake(mesh, os.path.join(tmp, "t.png"), pattern=p, **kw)
                seconds[k].append(r.timings["shade"])
    base = statistics.median(seconds["brick (built-in)"])
    for k, v in seconds.items():
        m = statistics.median(v)
        print(f"{k:22s} shade median {m:.3f} s ({m / base:.2f}x)")
    same = np.array_equal(*pixels.values())
    print("pixels (256^2):", "identical" if same else "differ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
