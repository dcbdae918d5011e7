"""A batch contact sheet of five small jobs, whole processes, this tree
against a git revision, alternating.

    python scripts/bench_sheet.py [--against REV] [--rounds 5] [--jobs 1]

The manifest: the bundled torus, sphere and plane, and suzanne.ply and
spot_triangulated.obj of ../shared/meshes (left out when that folder is
absent), each unwrapped (``uv = "unwrap"``) at 1024².  Each round runs
``bake batch jobs.toml --contact-sheet sheet.png --no-cache [--jobs N]``
once per tree (REV first in odd rounds, this tree first in even ones), in a
fresh output folder, and prints the whole process' seconds and the jobs' own
(the report's ``seconds`` of each job, summed); then each tree's median.
REV is checked out into a temporary git worktree (as compare_outputs.py
does).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from compare_outputs import checkout

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "meshes")
MESHES = [os.path.join(ROOT, "meshes", f"{n}.obj") for n in ("torus", "sphere", "plane")]
SHARED_MESHES = ("suzanne.ply", "spot_triangulated.obj")


def write_manifest(folder: str) -> str:
    meshes = MESHES + [os.path.join(SHARED, n) for n in SHARED_MESHES
                       if os.path.exists(os.path.join(SHARED, n))]
    lines = ['[defaults]', 'uv = "unwrap"', 'resolution = 1024', '']
    for m in meshes:
        stem = os.path.splitext(os.path.basename(m))[0]
        lines += ["[[job]]", f"mesh = {json.dumps(m)}", f'out = "out/{stem}.png"', ""]
    path = os.path.join(folder, "jobs.toml")
    with open(path, "w") as f:
        f.write("\n".join(lines))
    return path


def one_run(tree: str, folder: str, jobs: int) -> tuple[float, float]:
    """(whole process seconds, the jobs' seconds summed) of one batch."""
    shutil.rmtree(os.path.join(folder, "out"), ignore_errors=True)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "baker.cli", "batch", "jobs.toml",
                           "--contact-sheet", "sheet.png", "--no-cache", "--json",
                           "--jobs", str(jobs)],
                          cwd=folder, capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=tree))
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: {(proc.stderr.strip().splitlines() or ['?'])[-1]}")
    report = json.loads(proc.stdout)
    return wall, sum(j["seconds"] for j in report["jobs"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", help="git revision to compare this tree with")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = os.path.join(tmp, "sheet")
        os.makedirs(folder)
        write_manifest(folder)
        trees = {"this tree": ROOT}
        if args.against:
            trees = {args.against: checkout(args.against, os.path.join(tmp, "tree")), **trees}
        try:
            times: dict[str, list[float]] = {name: [] for name in trees}
            for r in range(args.rounds):
                order = list(trees) if r % 2 == 0 else list(reversed(trees))
                for name in order:
                    wall, job_s = one_run(trees[name], folder, args.jobs)
                    times[name].append(wall)
                    print(f"round {r + 1} {name}: {wall:.2f} s whole process, "
                          f"jobs {job_s:.2f} s", flush=True)
            for name, t in times.items():
                print(f"{name}: median {statistics.median(t):.2f} s "
                      f"({min(t):.2f}-{max(t):.2f}) over {len(t)} runs, --jobs {args.jobs}")
        finally:
            if args.against:
                subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force",
                                trees[args.against]], check=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
