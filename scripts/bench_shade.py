"""The shade kernel alone, this tree against another revision, runs interleaved.

    python scripts/bench_shade.py [--against REV [--with REV ...]] [--uvs MESH]
                                  [--resolution 4096] [--rounds 7]
                                  [--variants none/none,vertex/analytic,...]

scripts/bench_throughput.py --against runs the two trees one after the
other, which on a shared machine compares two different loads.  Here each
tree gets a worker process (its own ``baker`` on PYTHONPATH) that sets up
the fill and every shade variant once (bench_throughput's time_fill and
time_shade set-up: the bake's bands, ids on the device), then the parent
asks the workers for one timed run at a time, alternating trees (and which
goes first) within every round.  Best of --rounds per tree and variant, and
each tree's colour output hashed per variant, so a kernel change that moves
a bit at 4096^2 shows here too (compare_outputs.py covers the other options);
where the hashes differ, both colours are dumped and compared: how many
texels differ, by how much in display and in linear (sRGB-decoded) values,
and in the files' code values (half for EXR, 8 and 16 bits for PNG/TIFF).
Each tree unwraps the torus itself, so trees whose unwraps differ shade
different texels (their ratios then mix in coverage); ``--uvs MESH`` has
both shade MESH with its own UVs (``--uv keep``), e.g. the torus as ``bake
meshes/torus.obj --out DIR/torus.png --resolution R`` exports it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
VARIANTS = [f"{lit}/{aa}" for lit in ("none", "vertex", "texel") for aa in ("none", "analytic")]


def _setup(res: int, work: str, device: str | None, variants: list[str],
           uvs: str | None = None) -> dict:
    """name -> (run(), colour digest()) for the fill and each shade variant."""
    sys.path.insert(0, HERE)
    import bench_throughput as bt  # this tree's copy: bands, geometry, set-up

    from baker.device import get_device

    dev = get_device(device)
    if uvs:
        uvmesh, ext = bt.geometry(res, os.path.join(work, "cache"), device, uvs, "keep")
    else:
        uvmesh, ext = bt.geometry(res, os.path.join(work, "cache"), device)
    jobs = {"fill": _fill_job(dev, res)}
    for v in variants:
        jobs[v] = _shade_job(bt, dev, uvmesh, ext, res, *v.split("/"))
    return jobs


def _fill_job(dev, res: int):
    n = res * res
    buf = dev.cl.Buffer(dev.context, dev.cl.mem_flags.WRITE_ONLY, 16 * n)
    k = dev.kernel("throughput.cl", "fill_float4")
    value = np.array([0.5, 0.25, 0.125, 1.0], np.float32)

    def run():
        k(dev.queue, (n,), None, buf, value, np.int32(n))
        dev.queue.finish()

    return run, lambda: "", None


def _shade_job(bt, dev, uvmesh, ext, res: int, lighting: str, aa: str):
    run, tiles = bt.shade_run(dev, uvmesh, ext, res, lighting, aa)
    cl = dev.cl

    def digest():
        h = hashlib.sha256()
        for _, rows, _, bufs in tiles:
            host = np.empty(rows * res * 4, np.float32)
            cl.enqueue_copy(dev.queue, host, bufs["color"])
            h.update(host.tobytes())
        return h.hexdigest()[:16]

    def dump(path):
        """The colour, (res, res, 4) float32, into a .npy file at path."""
        out = np.lib.format.open_memmap(path, "w+", np.float32, (res, res, 4))
        for r0, rows, _, bufs in tiles:
            host = np.empty((rows, res, 4), np.float32)
            cl.enqueue_copy(dev.queue, host, bufs["color"])
            out[r0:r0 + rows] = host
        out.flush()
        return path

    return run, digest, dump


def serve(args) -> int:
    """Worker: set up, say 'ready', then answer 'time NAME' / 'digest NAME' lines."""
    jobs = _setup(args.resolution, args.work, args.device, args.variants.split(","), args.uvs)
    for run, *_ in jobs.values():
        run()  # warm-up: first touch of every buffer, kernels built
    print("ready", flush=True)
    for line in sys.stdin:
        cmd, name, *path = line.split()
        run, digest, dump = jobs[name]
        if cmd == "time":
            t0 = time.perf_counter()
            run()
            print(time.perf_counter() - t0, flush=True)
        else:
            run()
            print(digest() if cmd == "digest" else dump(*path), flush=True)
    return 0


class Worker:
    def __init__(self, tree: str, args):
        # this tree's copy serves both trees (the other's may predate it); the
        # baker it times is the one on PYTHONPATH
        cmd = [sys.executable, os.path.join(HERE, "bench_shade.py"), "--serve",
               "--resolution", str(args.resolution), "--variants", args.variants,
               "--work", os.path.join(args.work, os.path.basename(tree))]
        if args.device:
            cmd += ["--device", args.device]
        if args.uvs:
            cmd += ["--uvs", os.path.abspath(args.uvs)]
        self.p = subprocess.Popen(cmd, cwd=tree, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  text=True, env=dict(os.environ, PYTHONPATH=tree))
        if self.p.stdout.readline().strip() != "ready":
            raise SystemExit(f"worker for {tree} failed")

    def ask(self, cmd: str, name: str, *rest: str) -> str:
        self.p.stdin.write(" ".join((cmd, name) + rest) + "\n")
        self.p.stdin.flush()
        return self.p.stdout.readline().strip()

    def close(self):
        self.p.stdin.close()
        self.p.wait()


def compare(args, trees: dict[str, str]) -> dict:
    workers = {label: Worker(tree, args) for label, tree in trees.items()}
    names = ["fill"] + args.variants.split(",")
    times = {label: {n: [] for n in names} for label in trees}
    labels = list(trees)
    for r in range(args.rounds):
        for n in names:
            order = labels if r % 2 == 0 else labels[::-1]
            for label in order:
                times[label][n].append(float(workers[label].ask("time", n)))
    best = {label: {n: min(t) for n, t in d.items()} for label, d in times.items()}
    median = {label: {n: float(np.median(t)) for n, t in d.items()} for label, d in times.items()}
    digests = {label: {n: w.ask("digest", n) for n in names[1:]} for label, w in workers.items()}
    diffs = {}
    if len(labels) == 2:
        for n in names[1:]:
            if digests[labels[0]][n] != digests[labels[1]][n]:
                paths = [w.ask("dump", n, os.path.join(args.work, f"colour-{i}.npy"))
                         for i, w in enumerate(workers.values())]
                diffs[n] = colour_diff(*paths)
                for path in paths:
                    os.remove(path)
    for w in workers.values():
        w.close()
    return {"best": best, "median": median, "times": times, "digests": digests, "diffs": diffs}


def colour_diff(path_a: str, path_b: str, chunk: int = 256) -> dict:
    """How two (H, W, 4) float32 colour dumps differ, in their RGB: texels
    that differ (and how many of them are covered, A = 1), the largest
    difference in display and in linear (sRGB-decoded, float64) values, and
    in the files' code values: texels whose half (EXR) of the linear value,
    or 8/16-bit sRGB code (PNG, TIFF) of the display value, differ, and by
    at most how many steps."""
    from baker.colour import encode_display, srgb_to_linear

    a, b = np.load(path_a, mmap_mode="r"), np.load(path_b, mmap_mode="r")
    d = dict.fromkeys(("texels", "covered", "display", "linear", "half", "half_steps",
                       "code8", "code8_steps", "code16", "code16_steps"), 0)
    d["display"] = d["linear"] = 0.0
    for r in range(0, a.shape[0], chunk):
        ca, cb = np.asarray(a[r:r + chunk]), np.asarray(b[r:r + chunk])
        x, y = ca[..., :3], cb[..., :3]
        texel = (x != y).any(-1)
        d["texels"] += int(texel.sum())
        d["covered"] += int((texel & (ca[..., 3] > 0)).sum())
        d["display"] = max(d["display"], float(np.abs(x.astype(np.float64) - y).max()))
        la, lb = srgb_to_linear(x.astype(np.float64)), srgb_to_linear(y.astype(np.float64))
        d["linear"] = max(d["linear"], float(np.abs(la - lb).max()))
        # EXR: half of the float32 linear value, as the encoder makes it
        steps = np.abs(srgb_to_linear(x).astype(np.float16).view(np.int16).astype(np.int32)
                       - srgb_to_linear(y).astype(np.float16).view(np.int16))
        d["half"] += int((steps > 0).any(-1).sum())
        d["half_steps"] = max(d["half_steps"], int(steps.max()))
        for bits in (8, 16):
            steps = np.abs(encode_display(x, bits).astype(np.int32) - encode_display(y, bits))
            d[f"code{bits}"] += int((steps > 0).any(-1).sum())
            d[f"code{bits}_steps"] = max(d[f"code{bits}_steps"], int(steps.max()))
    return d


def report(res: dict, args) -> str:
    labels = list(res["best"])
    mesh = f"{os.path.basename(args.uvs)} (its UVs)" if args.uvs else "torus"
    lines = [f"{args.resolution}^2 {mesh}, shade kernel alone, best of {args.rounds} interleaved"
             " rounds (machine shared)",
             f"{'ms':18s}" + "".join(f"{k:>14s}" for k in labels)
             + "".join(f"{'x fill ' + k:>18s}" for k in labels)]
    # the fill kernel is the same in both trees: the ratios share its best time
    fill = min(res["best"][k]["fill"] for k in labels)
    for n in res["best"][labels[0]]:
        ms = "".join(f"{res['best'][k][n] * 1e3:14.1f}" for k in labels)
        ratio = "".join(f"{res['best'][k][n] / fill:18.2f}" for k in labels)
        lines.append(f"{n:18s}{ms}{ratio}")
    lines.append(f"median of {args.rounds} (ms)" + (", this tree / the other: ratio of"
                                                    " medians, median of the rounds' ratios"
                                                    if len(labels) > 1 else ""))
    for n in res["median"][labels[0]]:
        ms = "".join(f"{res['median'][k][n] * 1e3:14.1f}" for k in labels)
        if len(labels) > 1:
            a, b = labels
            pairs = np.median(np.array(res["times"][b][n]) / np.array(res["times"][a][n]))
            ms += f"{res['median'][b][n] / res['median'][a][n]:10.3f}{pairs:10.3f}"
        lines.append(f"{n:18s}{ms}")
    lines.append(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if len(labels) > 1:
        a, b = labels
        same = [n for n in res["digests"][a] if res["digests"][a][n] == res["digests"][b][n]]
        lines.append(f"colour identical in {len(same)} of {len(res['digests'][a])} variants")
        for n in res["digests"][a]:
            if n not in same:
                lines.append(f"  differs: {n}" + _diff_line(res["diffs"].get(n)))
    return "\n".join(lines)


def _diff_line(d: dict | None) -> str:
    if not d:
        return ""
    return (f": {d['texels']} texels ({d['covered']} covered), max |d| display"
            f" {d['display']:.3g}, linear {d['linear']:.3g}; codes differ: half"
            f" {d['half']} texels (<= {d['half_steps']} steps), 8-bit {d['code8']}"
            f" (<= {d['code8_steps']}), 16-bit {d['code16']} (<= {d['code16_steps']})")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=4096)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--device")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--against", help="git revision to interleave with this tree")
    ap.add_argument("--with", dest="picks", action="append", default=[], metavar="REV",
                    help="a commit applied to the --against tree first (repeatable): e.g. "
                         "a fix that tree needs to build on this machine")
    ap.add_argument("--work", default=os.path.join("bench-out", "shade"))
    ap.add_argument("--json", help="also write the figures to this JSON file")
    ap.add_argument("--uvs", metavar="MESH",
                    help="shade this mesh with its own UVs (--uv keep) in both trees, e.g. "
                         "the torus as this tree's bake exported it, so that trees whose "
                         "unwraps differ shade the same texels (default: the torus, unwrapped "
                         "by each tree)")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    args.work = os.path.abspath(args.work)
    if args.serve:
        return serve(args)
    os.makedirs(args.work, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"this tree": ROOT}
        if args.against:
            sys.path.insert(0, HERE)
            from compare_outputs import checkout

            other = checkout(args.against, os.path.join(tmp, "tree"))
            for rev in args.picks:  # applied to its files only: no commit made
                subprocess.run(["git", "-C", other, "cherry-pick", "--no-commit", rev],
                               check=True, stdout=subprocess.DEVNULL)
            trees = {args.against: other, **trees}
        try:
            res = compare(args, trees)
        finally:
            if args.against:
                subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force",
                                trees[args.against]], check=False)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(res, fh, indent=1)
    print(report(res, args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
