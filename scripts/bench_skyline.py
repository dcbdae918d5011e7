"""A skyline search's seconds on a mesh's charts: the layout kernel
(kernels/skyline.cl) against its NumPy twin, and whether they agree.

    python scripts/bench_skyline.py [--resolution 2048] [--margin 8] [--runs 3] [MESH ...]

Each mesh (default: ../shared/meshes/chair_model.obj, else the bundled
torus) is charted as a bake at --resolution charts it (without the
crowded texture's second charting), then ``layouts._skyline_search`` (two
density searches, the charts as they lie and turned: some forty layouts)
runs --runs times on the process' CPU device and --runs times with the
NumPy twin.  Prints the charts' count, the medians and whether the two
searches gave the same UVs and density (exit 1 if not).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "meshes")


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("meshes", nargs="*")
    ap.add_argument("--resolution", type=int, default=2048)
    ap.add_argument("--margin", type=int, default=8)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    sys.path.insert(0, ROOT)
    from baker.device import cpu_device
    from baker.io.mesh import load_mesh
    from baker.unwrap import atlas, layouts, skyline
    from baker.unwrap.pack import gutter_for

    if cpu_device() is None or skyline.layout_device() is None:
        print("no OpenCL CPU device: nothing to compare", file=sys.stderr)
        return 2
    chair = os.path.join(SHARED, "chair_model.obj")
    meshes = args.meshes or [chair if os.path.exists(chair)
                             else os.path.join(ROOT, "meshes", "torus.obj")]
    res, same = args.resolution, True
    print("| mesh | charts | kernel s (median) | NumPy twin s (median) | same |")
    print("|---|---:|---:|---:|---|")
    for mesh in meshes:
        charts, _ = atlas.charts_for(load_mesh(mesh), res, res, args.margin, 300.0, None,
                                     None, crowding=False)
        gutter = gutter_for(charts.n_charts, res, res, args.margin)
        seconds, answers = {}, {}
        for name, device in (("kernel", skyline.layout_device), ("numpy", lambda boxes=0: None)):
            skyline_device, skyline.layout_device = skyline.layout_device, device
            try:
                runs = []
                for _ in range(args.runs):
                    t0 = time.perf_counter()
                    answers[name] = layouts._skyline_search(charts, res, res, gutter)
                    runs.append(time.perf_counter() - t0)
            finally:
                skyline.layout_device = skyline_device
            seconds[name] = statistics.median(runs)
        agree = (np.array_equal(answers["kernel"][0], answers["numpy"][0])
                 and answers["kernel"][1] == answers["numpy"][1])
        same &= agree
        print(f"| {os.path.basename(mesh)} | {charts.n_charts} | {seconds['kernel']:.3f} | "
              f"{seconds['numpy']:.3f} | {'yes' if agree else 'NO'} |")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
