"""Peak memory of a large bake: runs `bake` in a child process and prints its
peak resident set size and stage timings.

    python scripts/bench_memory.py [--resolution 16384] [--mesh meshes/torus.obj]
    BAKER_NO_CACHE=1 python scripts/bench_memory.py --resolution 2048,4096,8192,16384
    python scripts/bench_memory.py --options [--resolution 2048] [--runs 2]

With several resolutions (comma-separated) each is baked in its own child
process, in turn, and a table of every stage's time per texel (ns) follows,
with each stage's spread over the sizes (max / min - 1 of its ns a texel).

--options bakes a 12-triangle cube at one size with more and more options
(the shading options, then each extra output, the preview, then as .tx),
no cache, each in its own child process, and prints every variant's peak
RSS beside the plain bake's: what the options cost over the image.  The
child runs this tree's `baker` (PYTHONPATH=OTHER/TREE measures another
tree's).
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
TREE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def child_env() -> dict[str, str]:
    """The children's environment: they run from a temporary folder, so
    that `-m` imports the baker of PYTHONPATH (default: this tree), not one
    in the caller's folder."""
    return {**os.environ, "PYTHONPATH": os.environ.get("PYTHONPATH") or TREE}


# the shading options of the --options table, then its extra outputs one by one
SHADING = ["--aa", "analytic", "--lighting", "texel", "--pattern", "brick3d", "--frame", "auto"]
OUTPUTS = ("mask", "light", "normal", "position")


def bake_once(mesh: str, resolution: str, out: str | None,
              flags: list[str] | tuple[str, ...] = ()) -> dict | None:
    """One bake in a child process: {"wall", "peak_mib", "mib", "timings"},
    or None (its stderr printed) when it failed.  flags: more bake flags
    ("{tmp}" in one is the child's temporary folder)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.abspath(out) if out else os.path.join(tmp, "big.exr")
        cmd = [sys.executable, "-m", "baker.cli", os.path.abspath(mesh), "--out", out,
               "--resolution",
               resolution, "--json", "--quiet"] + [f.replace("{tmp}", tmp) for f in flags]
        t0 = time.perf_counter()
        with tempfile.TemporaryFile("w+") as err:
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True,
                                    cwd=tmp, env=child_env())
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


def option_variants() -> list[tuple[str, str, list[str]]]:
    """(name, texture extension, flags) of the --options table, in order."""
    rows = [("plain", ".exr", []), ("+ shading options", ".exr", SHADING)]
    for k in range(1, len(OUTPUTS) + 1):
        rows.append((f"+ outputs {','.join(OUTPUTS[:k])}", ".exr",
                     SHADING + ["--outputs", ",".join(OUTPUTS[:k])]))
    full = SHADING + ["--outputs", ",".join(OUTPUTS)]
    rows += [("+ preview", ".exr", full + ["--preview", "{tmp}/p.png"]),
             ("plain .tx", ".tx", []),
             (".tx + options, outputs, preview", ".tx", full + ["--preview", "{tmp}/p.png"])]
    return rows


def options_table(resolution: str, runs: int) -> int:
    """The --options table: each variant's peak RSS (the least of `runs`
    runs) and its difference from the plain bake's of the same texture type."""
    import trimesh

    with tempfile.TemporaryDirectory() as tmp:
        cube = os.path.join(tmp, "cube.ply")
        trimesh.creation.box().export(cube)
        where = subprocess.run([sys.executable, "-c", "import baker; print(baker.__file__)"],
                               capture_output=True, text=True, cwd=tmp, env=child_env())
        print(f"12-triangle cube, {resolution}, no cache, peak RSS the least of {runs} "
              f"run(s), baker of {os.path.dirname(os.path.dirname(where.stdout.strip()))}")
        print(f"{'variant':34s}{'channels':>9s}{'peak MiB':>10s}{'over plain':>12s}")
        plain: dict[str, float] = {}
        for name, ext, flags in option_variants():
            peaks = []
            for _ in range(runs):
                out = os.path.join(tmp, "t" + ext)
                r = bake_once(cube, resolution, out, flags + ["--no-cache"])
                if r is None:
                    return 1
                peaks.append(r["peak_mib"])
            peak = min(peaks)
            plain.setdefault(ext, peak)
            outputs = flags[flags.index("--outputs") + 1].split(",") if "--outputs" in flags else []
            channels = 4 + sum(1 if o in ("mask", "light") else 3 for o in outputs)
            print(f"{name:34s}{channels:9d}{peak:10.0f}{peak - plain[ext]:+12.0f}", flush=True)
    return 0


def texels(resolution: str) -> int:
    w, _, h = resolution.partition("x")
    return int(w) * int(h or w)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", default=os.path.join(TREE, "meshes", "torus.obj"))
    ap.add_argument("--resolution", default=None,
                    help="N, WxH, or several comma-separated (a per-texel table follows); "
                    "default 16384, with --options 2048")
    ap.add_argument("--out", default=None, help="texture path (default: a temp .exr)")
    ap.add_argument("--options", action="store_true",
                    help="peak RSS of a cube with more and more options (default size 2048)")
    ap.add_argument("--runs", type=int, default=1, help="--options: runs a variant (the least)")
    args = ap.parse_args()
    if args.options:
        return options_table(args.resolution or "2048", args.runs)
    runs = {}
    for res in (args.resolution or "16384").split(","):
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
