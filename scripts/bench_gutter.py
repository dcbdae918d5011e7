"""Raster and gutter stage times of a cold bake, band by band as
geometry.RasterizedIds runs them: the raster split into triangle selection
(host), kernel and copy-back, and the gutter on the host (scipy,
gutter.gutter_ids) against the device (kernels/gutter.cl), alternating in one
run, best of N; checks both gutters give the same ext ids.

    python scripts/bench_gutter.py [--mesh meshes/torus.obj] [--sizes 2048 16384] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from baker.bands import BAND_TEXELS, bands
from baker.device import get_device
from baker.gutter import DeviceGutter
from baker.io.mesh import load_mesh
from baker.raster import Rasterizer, tile_triangles
from baker.reference.gutter import gutter_ids
from baker.unwrap.atlas import unwrap

MARGIN = 8


def one_pass(ras, gut, size, host_gutter):
    """Seconds per stage for one pass over the bands of a size x size image."""
    t = dict.fromkeys(("select", "kernel+copy", "gutter"), 0.0)
    for r0, rows in bands(size, size, BAND_TEXELS):
        h0, h1 = max(0, r0 - MARGIN), min(size, r0 + rows + MARGIN)
        c = time.perf_counter()
        tile_triangles(ras.bounds, size, 0, h0, size, h1 - h0)
        t["select"] += time.perf_counter() - c
        c = time.perf_counter()
        ids, buf = ras.tile_on_device(0, h0, size, h1 - h0)
        t["kernel+copy"] += time.perf_counter() - c  # (selects again, counted above)
        c = time.perf_counter()
        ext = gutter_ids(ids, MARGIN) if host_gutter else gut.ext(buf, h1 - h0, size, MARGIN)
        t["gutter"] += time.perf_counter() - c
        if r0 == 0:
            first = (ids, ext)
    t["kernel+copy"] -= t["select"]
    return t, first


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--mesh", default=os.path.join(here, "meshes", "torus.obj"))
    ap.add_argument("--sizes", type=int, nargs="+", default=[2048, 4096, 8192, 16384])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    dev = get_device()
    gut = DeviceGutter(dev)
    mesh = load_mesh(args.mesh)
    for size in args.sizes:
        uv = unwrap(mesh, size, size, MARGIN, 120.0, [])
        ras = Rasterizer(dev, uv.uvs, uv.faces, size, size)
        best = {}
        for _ in range(args.repeat):
            for host in (True, False):  # alternate: the machine is shared
                t, (ids, ext) = one_pass(ras, gut, size, host)
                key = "host" if host else "device"
                best[key] = {k: min(v, best.get(key, {}).get(k, 1e9)) for k, v in t.items()}
                if not host:
                    assert np.array_equal(ext, gutter_ids(ids, MARGIN))
        ns = 1e9 / size**2
        h, d = best["host"], best["device"]
        print(f"{size}: select {h['select']:.2f} s, raster kernel+copy {d['kernel+copy']:.2f} s, "
              f"gutter host {h['gutter']:.2f} s -> device {d['gutter']:.2f} s; raster+gutter "
              f"{(d['select'] + d['kernel+copy'] + d['gutter']) * ns:.2f} ns/texel (device)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
