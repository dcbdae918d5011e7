"""Issue 9 item 6's reference: xatlas asked directly, on the whole mesh.

    python scripts/xatlas_reference.py [MESH ...] [--resolution 2048] [--margin 8]

For each mesh (default: /work/shared/meshes/chair_model.obj): one xatlas
Atlas over the whole mesh, ``ChartOptions()`` defaults,
``PackOptions(resolution=R, padding=margin)`` (xatlas' other defaults,
bilinear on), and ``texels_per_unit`` bisected (log scale) for the largest
value whose charts fit one atlas.  Prints that density, the UV area
(fraction of the unit square inside UV triangles) and the covered fraction
of texel centres (baker.unwrap.quality.covered_fraction, as bench_unwrap.py
measures ours).  Every try re-charts (xatlas' generate), so this takes a
while: it is a measurement, not part of the bake.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(HERE), "shared", "meshes")


def one_pack(mesh, res: int, margin: int, tpu: float):
    """The xatlas atlas of the whole mesh at `tpu` texels per unit."""
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(mesh.positions.astype(np.float32), mesh.faces.astype(np.uint32),
                   normals=mesh.normals.astype(np.float32))
    pack = xatlas.PackOptions()
    pack.resolution = res
    pack.padding = margin
    pack.texels_per_unit = tpu
    atlas.generate(xatlas.ChartOptions(), pack)
    return atlas


def reference(path: str, res: int, margin: int, steps: int) -> dict:
    """Bisect texels_per_unit; measure the densest one-atlas pack."""
    from baker.io.mesh import load_mesh
    from baker.unwrap.quality import covered_fraction

    mesh = load_mesh(path)
    t0 = time.perf_counter()
    p = mesh.positions[mesh.faces]
    area = float(0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]),
                                      axis=1).sum())
    hi = res / np.sqrt(area)  # the charts alone would fill the texture
    lo, best, packs = 0.0, None, 0
    tpu = 0.5 * hi
    for _ in range(steps):
        atlas = one_pack(mesh, res, margin, tpu)
        packs += 1
        if atlas.atlas_count == 1:
            lo, best = tpu, atlas
        else:
            hi = tpu
        tpu = np.sqrt(lo * hi) if lo > 0 else tpu / 2
    _, faces, uvs = best[0]
    faces = np.asarray(faces, np.int64).reshape(-1, 3)
    uvs = np.asarray(uvs, np.float64)
    t = uvs[faces]
    uv_area = float(0.5 * np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                                 - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])).sum())
    return {"mesh": os.path.basename(path), "texels_per_unit": lo, "charts": best.chart_count,
            "uv_area": uv_area, "covered": covered_fraction(uvs, faces, res, res),
            "packs": packs, "seconds": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="*", default=[os.path.join(SHARED, "chair_model.obj")])
    ap.add_argument("--resolution", type=int, default=2048)
    ap.add_argument("--margin", type=int, default=8)
    ap.add_argument("--steps", type=int, default=12, help="packs in the bisection")
    a = ap.parse_args(argv)
    for path in a.meshes:
        r = reference(path, a.resolution, a.margin, a.steps)
        print(f"{r['mesh']}: texels_per_unit {r['texels_per_unit']:.4g}, {r['charts']} charts, "
              f"UV area {100 * r['uv_area']:.2f} %, covered {100 * r['covered']:.2f} % "
              f"({r['packs']} packs, {r['seconds']:.1f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
