"""PNG writing: time and size for each --png-compression level, and whole
bakes at the default against libpng's default (level 6, filtered rows).

    python scripts/bench_png.py [--resolution 1024] [--rounds 3] [--meshes M.obj ...]

The cases: the bundled torus as `bake` bakes it by default (lit, smooth
light), the same with bricks 20 times smaller, unlit and `--aa analytic`
(a minified brick: the pattern far finer than the texels, as on a scan in
millimetres), and each --meshes file the way `bake bench --cold` bakes it
(`--lighting none --aa analytic`).  Each case is baked once; OpenImageIO
then writes its pixels at every level (best of --rounds, the file's size
beside), and whole `bake` processes (`--no-cache`) alternate between the
default level and 6, the medians kept with their write stage.  Level 6's
attributes are libpng's defaults, so its column is what `bake` wrote
before the level was chosen.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TORUS = os.path.join(ROOT, "meshes", "torus.obj")
LEVELS = (0, 1, 2, 3, 6, 9)
MINIFIED = ["--brick-size", "0.015,0.0075", "--lighting", "none", "--aa", "analytic"]
COLD = ["--lighting", "none", "--aa", "analytic"]


def bake_process(mesh: str, out: str, res: int, args: list[str]) -> tuple[float, dict]:
    """(whole-process seconds, the bake's --json timings)."""
    cmd = [sys.executable, "-m", "baker.cli", mesh, "--out", out, "--resolution", str(res),
           "--no-cache", "--json", *args]
    t0 = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - t0
    if run.returncode:
        raise SystemExit(f"bake failed: {run.stderr.strip()}")
    return seconds, json.loads(run.stdout)["timings"]


def write_seconds(pixels, path: str, level: int, rounds: int) -> tuple[float, int]:
    """Best seconds of OpenImageIO writing (H, W, C) uint8 `pixels` at
    `level` with bake's attributes, and the file's bytes."""
    import OpenImageIO as oiio

    from baker.io.textures import png_attributes

    best = float("inf")
    for _ in range(rounds):
        spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], oiio.UINT8)
        for k, v in png_attributes(level).items():
            spec.attribute(k, v)
        t0 = time.perf_counter()
        out = oiio.ImageOutput.create(path)
        if not out.open(path, spec) or not out.write_image(pixels) or not out.close():
            raise SystemExit(oiio.geterror())
        best = min(best, time.perf_counter() - t0)
    return best, os.path.getsize(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolution", type=int, default=1024)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--meshes", nargs="*", default=[])
    args = ap.parse_args(argv)
    import OpenImageIO as oiio

    from baker.params import PNG_COMPRESSION

    cases = [("torus, lit", TORUS, []), ("torus, minified brick", TORUS, MINIFIED)]
    cases += [(os.path.basename(m), m, COLD) for m in args.meshes]
    res = args.resolution
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "x.png")
        for name, mesh, extra in cases:
            bake_process(mesh, out, res, extra)  # warms the kernels and the files
            pixels = oiio.ImageBuf(out).get_pixels(oiio.UINT8)
            writes = {lv: write_seconds(pixels, os.path.join(tmp, "w.png"), lv, args.rounds)
                      for lv in LEVELS}
            whole: dict[int, list] = {PNG_COMPRESSION: [], 6: []}
            for r in range(args.rounds):
                order = list(whole) if r % 2 == 0 else list(whole)[::-1]
                for lv in order:
                    whole[lv].append(bake_process(mesh, out, res,
                                                  [*extra, "--png-compression", str(lv)]))
            rows.append((name, writes, {
                lv: (statistics.median(s for s, _ in runs),
                     statistics.median(t["write"] for _, t in runs))
                for lv, runs in whole.items()}))
    print(f"\nOpenImageIO writing each case's {res}x{res} pixels, best of {args.rounds}: "
          "seconds · MB")
    print("| case | " + " | ".join(f"level {lv}" for lv in LEVELS) + " |")
    print("|---|" + "---:|" * len(LEVELS))
    for name, writes, _ in rows:
        print(f"| {name} | " + " | ".join(f"{s:.3f} · {b / 1e6:.2f}"
                                          for s, b in (writes[lv] for lv in LEVELS)) + " |")
    print(f"\nWhole `bake` processes, medians of {args.rounds} alternating: seconds "
          f"(write stage), level {PNG_COMPRESSION} against 6")
    print(f"| case | level {PNG_COMPRESSION} | level 6 | ratio |")
    print("|---|---:|---:|---:|")
    for name, _, whole in rows:
        (a, wa), (b, wb) = whole[PNG_COMPRESSION], whole[6]
        print(f"| {name} | {a:.2f} ({wa:.3f}) | {b:.2f} ({wb:.3f}) | {a / b:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
