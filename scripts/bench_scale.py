"""The unwrap of one mesh at many scales: charts, coverage and density.

    python scripts/bench_scale.py [--mesh PATH] [--resolution 512]
        [--method partitioned|whole] [SCALE ...]

xatlas works in float32 with absolute epsilons; what it sees is scaled by a
power of two into [1, 2) across when it lies outside [2^-6, 2^24]
(baker.unwrap.partition.xatlas_scale).  Each row unwraps the mesh (default: the
bundled torus) with its positions multiplied by SCALE, cold, in this
process, margin 8: charts, covered fraction of the texture, texels per unit
times SCALE (the same at every scale when the unwrap is scale-free),
fallback pieces and notes.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, HERE)

SCALES = (1.0, 0.03, 0.01, 0.003, 1e-3, 1e-6, 1e-9, 1e8, 1e9, 1e10, 1e12)


def main(argv: list[str]) -> int:
    from baker.io.mesh import build_mesh, load_mesh
    from baker.unwrap.atlas import choose_uvs
    from baker.unwrap.quality import covered_fraction

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scales", nargs="*", type=float, default=list(SCALES))
    p.add_argument("--mesh", default=os.path.join(HERE, "meshes", "torus.obj"))
    p.add_argument("--resolution", type=int, default=512)
    p.add_argument("--method", default="partitioned", choices=("partitioned", "whole"))
    args = p.parse_args(argv)
    mesh = load_mesh(args.mesh)
    res = args.resolution
    print(f"{os.path.basename(args.mesh)}, {args.method}, {res}^2, margin 8")
    print(f"{'scale':>8} {'seconds':>8} {'charts':>7} {'covered':>8} {'tpu*scale':>10} "
          f"{'fallbacks':>9}  notes")
    for scale in args.scales:
        scaled = build_mesh(mesh.positions * scale, mesh.faces, mesh.normals)
        notes: list[str] = []
        t0 = time.perf_counter()
        try:
            uvm = choose_uvs(scaled, "unwrap", res, res, 8, 300.0, notes, method=args.method)
        except Exception as exc:  # noqa: BLE001 - a row per scale, whatever happens
            print(f"{scale:8.3g} {time.perf_counter() - t0:8.2f}  failed: {exc}"[:160])
            continue
        r = uvm.report
        print(f"{scale:8.3g} {time.perf_counter() - t0:8.2f} {uvm.charts:7d} "
              f"{covered_fraction(uvm.uvs, uvm.faces, res, res):8.3f} "
              f"{r['texel_density'] * scale:10.4g} {len(r.get('fallbacks', [])):9d}  "
              f"{'; '.join(n[:50] for n in notes)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
