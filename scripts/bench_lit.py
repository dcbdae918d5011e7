"""Lit accuracy of ``--aa analytic`` on the bench's meshes against the float64
lit truth (baker/reference/truth.py), beside the light taken at the texel
centre alone (the albedo of the filtered weight times the centre light, what
``none`` and ``smooth`` do), on the same texels and truth.

    python scripts/bench_lit.py --resolution 256 --light-samples 16
    python scripts/bench_lit.py --resolution 1024 --light-samples 16 \\
        --patterns brick --lighting vertex --meshes sphere,torus

One JSON line per (mesh, pattern, lighting): the errors (max, p99.9, RMSE in
code values, covered texels) of both, the worst texel and its centre light,
and for texel lighting the max on the terminator (centre light below 0.05)
and elsewhere.  docs/accuracy.md, "Lit bakes against the lit truth".
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from baker.bake import bake
from baker.bench.cases import error_stats, load_bench_mesh, mesh_dir
from baker.reference.truth import truth_color


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolution", type=int, default=256)
    ap.add_argument("--light-samples", type=int, default=16)
    ap.add_argument("--patterns", default="brick,brick3d")
    ap.add_argument("--lighting", default="vertex,texel")
    ap.add_argument("--meshes", default="plane,sphere,torus,plane-rotated")
    args = ap.parse_args()
    res = args.resolution
    for name in args.meshes.split(","):
        md = load_bench_mesh(name, res, mesh_dir())
        for pattern in args.patterns.split(","):
            for lighting in args.lighting.split(","):
                kw = dict(resolution=res, lighting=lighting, aa="analytic", uv="keep",
                          pattern=pattern)
                r = bake(md, outputs="color,light", **kw)
                unlit = bake(md, **{**kw, "lighting": "none"})
                light = r.aovs["light"]
                centre = unlit.color[..., :3] * light[..., None]
                m = r.ids > 0
                t0 = time.perf_counter()
                truth = truth_color(r.uvmesh, r.ids, r.params, light_samples=args.light_samples)
                e = np.abs(r.color[..., :3] - truth).max(axis=2) * 255 * m
                worst = np.unravel_index(np.argmax(e), e.shape)
                row = dict(mesh=name, pattern=pattern, lighting=lighting, res=res,
                           S=args.light_samples, new=error_stats(r.color, truth, m),
                           centre=error_stats(centre, truth, m),
                           worst=[int(worst[0]), int(worst[1])],
                           light_at_worst=float(light[worst]),
                           truth_s=time.perf_counter() - t0)
                if lighting == "texel":
                    term = m & (light < 0.05)
                    row["max_terminator"] = float(e[term].max()) if term.any() else 0.0
                    row["max_elsewhere"] = float(e[m & ~term].max())
                print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
