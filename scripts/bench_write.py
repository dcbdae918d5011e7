"""Warm bakes against OpenImageIO writing the same pixels, two trees side by side.

    python scripts/bench_write.py [--against REV] [--resolution 4096] [--rounds 5]

One worker process per tree (this one, and REV's in a temporary git
worktree with ``--against``) and one that runs OpenImageIO alone, each
asked for one run at a time in turn, round after round, so a shared
machine's load falls on every column alike; the best of --rounds (after a
warm-up round) is kept.  The bakes are bench_throughput.py's: the bundled
torus, geometry cached, kernels built, ``--aa none``, to EXR (half RGBA
zip) and PNG (8-bit RGB), with the whole-image arrays kept (the Python
API's default at 4096 x 4096) and streamed (``keep_arrays=False``).
OpenImageIO alone writes the bake's own pixels (precomputed from this
tree's colour as the bake stores them) with the bake's settings (EXR zip;
PNG at the bake's zlib level and filter).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TORUS = os.path.join(ROOT, "meshes", "torus.obj")
KINDS = ("exr", "png", "exr streamed", "png streamed")

# a worker: reads one kind a line, runs it, prints its timings as JSON
WORKER = r'''
import json, os, sys, time
import numpy as np
mesh, res, cache, work, pixels = sys.argv[1:6]
res = int(res)

def oiio_write(kind):
    import OpenImageIO as oiio
    with np.load(pixels) as data:
        px = data[kind]
    from baker.io.textures import png_attributes
    from baker.params import PNG_COMPRESSION
    fmt, ch, attrs = ((oiio.HALF, ("R", "G", "B", "A"), {"compression": "zip"}) if kind == "exr"
                      else (oiio.UINT8, ("R", "G", "B"), png_attributes(PNG_COMPRESSION)))
    h, w, c = px.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.channelnames = ch
    for k, v in attrs.items():
        spec.attribute(k, v)
    path = os.path.join(work, "oiio." + kind)
    t0 = time.perf_counter()
    out = oiio.ImageOutput.create(path)
    if not out.open(path, spec) or not out.write_image(px) or not out.close():
        raise SystemExit(oiio.geterror())
    return {"total": time.perf_counter() - t0}

def bake_run(kind):
    from baker import bake
    ext, _, streamed = kind.partition(" ")
    r = bake(mesh, os.path.join(work, "bake." + ext), mesh_out="", cache_dir=cache,
             resolution=res, aa="none", keep_arrays=False if streamed else None)
    return r.timings

alone = "oiio" in sys.argv[6:]  # this worker runs OpenImageIO alone
print("ready", flush=True)
for line in sys.stdin:
    kind = line.strip()
    print(json.dumps(oiio_write(kind.split()[0]) if alone else bake_run(kind)), flush=True)
'''


def precompute_pixels(res: int, cache: str, path: str) -> None:
    """The bake's pixels, as it stores them, for OpenImageIO alone (.npz)."""
    import numpy as np

    from baker import bake
    from baker.colour import encode_display, srgb_to_linear

    color = bake(TORUS, None, cache_dir=cache, resolution=res, aa="none").color
    exr = np.empty(color.shape, np.float16)
    exr[..., :3] = srgb_to_linear(color[..., :3])
    exr[..., 3] = color[..., 3]
    np.savez(path, exr=exr, png=encode_display(color[..., :3], 8))


def start(tree: str, res: int, tmp: str, label: str, oiio: bool = False) -> subprocess.Popen:
    work = os.path.join(tmp, label)
    os.makedirs(work, exist_ok=True)
    cmd = [sys.executable, "-c", WORKER, TORUS, str(res), os.path.join(tmp, f"cache-{label}"),
           work, os.path.join(tmp, "pixels.npz")] + (["oiio"] if oiio else [])
    proc = subprocess.Popen(cmd, cwd=tree, env=dict(os.environ, PYTHONPATH=tree),
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    return proc


def ask(proc: subprocess.Popen, kind: str) -> dict:
    proc.stdin.write(kind + "\n")
    proc.stdin.flush()
    return json.loads(proc.stdout.readline())


def measure(trees: dict[str, str], res: int, rounds: int, tmp: str) -> dict:
    """{(column, kind): best timings}: columns are the trees and "oiio"."""
    precompute_pixels(res, os.path.join(tmp, "cache-pixels"), os.path.join(tmp, "pixels.npz"))
    procs = {label: start(tree, res, tmp, label) for label, tree in trees.items()}
    procs["oiio"] = start(ROOT, res, tmp, "oiio", oiio=True)
    best: dict = {}
    try:
        for r in range(rounds + 1):  # round 0 warms the cache and the kernels
            for kind in KINDS:
                for label, proc in procs.items():
                    if label == "oiio" and "streamed" in kind:
                        continue
                    t = ask(proc, kind)
                    key = (label, kind)
                    if r and (key not in best or t["total"] < best[key]["total"]):
                        best[key] = t
    finally:
        for proc in procs.values():
            proc.stdin.close()
            proc.wait()
    return best


def report(best: dict, labels: list[str], res: int, rounds: int) -> str:
    lines = [f"warm {res}^2 torus bakes, best of {rounds} interleaved rounds (seconds)",
             f"{'':28s}" + "".join(f"{k:>14s}" for k in labels)]
    for kind in KINDS:
        for stage in ("total", "shade", "write", "cache"):
            vals = [best.get((k, kind), {}).get(stage, float("nan")) for k in labels]
            label = f"bake {kind} {stage}"
            lines.append(f"{label:28s}" + "".join(f"{v:14.3f}" for v in vals))
    for fmt in ("exr", "png"):
        oiio = best[("oiio", fmt)]["total"]
        lines.append(f"{'oiio alone ' + fmt:28s}{oiio:14.3f}")
        for kind in (fmt, fmt + " streamed"):
            vals = [best[(k, kind)]["total"] / oiio for k in labels]
            lines.append(f"{kind + ' / oiio (<= 1.3)':28s}" + "".join(f"{v:14.2f}" for v in vals))
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", help="git revision to run side by side")
    ap.add_argument("--resolution", type=int, default=4096)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    sys.path.insert(0, HERE)
    from compare_outputs import checkout

    with tempfile.TemporaryDirectory() as tmp:
        trees = {}
        if args.against:
            trees[args.against] = checkout(args.against, os.path.join(tmp, "tree"))
        trees["this tree"] = ROOT
        try:
            best = measure(trees, args.resolution, args.rounds, tmp)
        finally:
            if args.against:
                subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force",
                                trees[args.against]], check=False)
    print(report(best, list(trees), args.resolution, args.rounds))
    return 0


if __name__ == "__main__":
    sys.exit(main())
