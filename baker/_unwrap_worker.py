"""Runs one xatlas unwrap in its own process (see baker/unwrap.py).

xatlas is native code that can abort or crash on some inputs; running it
here means a crash costs this process only.  Usage (internal):
``python -m baker._unwrap_worker IN.npz OUT.npz``.
"""

import sys
import time

import numpy as np


def main(argv: list[str]) -> int:
    from baker.lifeline import die_with_parent

    die_with_parent()  # a killed bake (or batch worker) takes its unwrap with it
    import xatlas

    src, dst = argv
    data = np.load(src)
    opts = {k[4:]: data[k].item() for k in data.files if k.startswith("opt_")}
    positions = np.asarray(data["positions"], np.float64)
    jitter = float(opts.get("jitter", 0.0))
    if jitter > 0:
        # xatlas-python 0.0.11 segfaults in PackCharts on very regular meshes
        # (icosphere(6)); a tiny deterministic perturbation of the copy xatlas
        # sees avoids it.  The bake keeps the real positions (via vmapping).
        extent = float(np.ptp(positions, axis=0).max()) or 1.0
        rng = np.random.default_rng(0)
        positions = positions + rng.uniform(-1.0, 1.0, positions.shape) * jitter * extent
    atlas = xatlas.Atlas()
    atlas.add_mesh(positions.astype(np.float32), data["faces"], normals=data["normals"])
    chart = xatlas.ChartOptions()
    for k in ("max_iterations", "max_cost", "normal_deviation_weight"):
        if k in opts:
            setattr(chart, k, opts[k])
    width, height = int(opts["width"]), int(opts["height"])

    def generate(resolution: int, texels_per_unit: float) -> None:
        pack = xatlas.PackOptions()
        pack.padding = int(opts["padding"])
        pack.resolution = resolution
        pack.bilinear = True
        pack.bruteForce = bool(opts.get("brute_force", False))
        pack.blockAlign = bool(opts.get("block_align", False))
        if texels_per_unit > 0:
            pack.texels_per_unit = texels_per_unit
        atlas.generate(chart, pack)

    # Charting dominates xatlas' time and every generate() redoes it (minutes
    # on 100k faces), so aim to pack once: xatlas' own density estimate
    # overshoots `resolution` by up to ~1.5x, and the caller scales the atlas
    # down uniformly to fit, so pad by 1.5x margin up front; the scaled
    # padding then still covers the margin.  Only if it does not is the
    # density lowered and the atlas redone, and only while the time budget
    # allows another pass (else the caller scales this one: less padding,
    # with a warning, instead of a time-out).
    budget = float(opts.get("budget", 0.0))  # seconds; 0 = no limit
    start = time.monotonic()
    margin = int(opts["padding"])
    opts["padding"] = -(-3 * margin // 2)
    generate(max(width, height), 0.0)
    last = time.monotonic() - start
    for _ in range(6):
        scale = min(width / atlas.width, height / atlas.height, 1.0)
        if opts["padding"] * scale >= margin and atlas.atlas_count == 1:
            break
        elapsed = time.monotonic() - start
        if atlas.atlas_count == 1 and budget > 0 and elapsed + 1.5 * last > budget:
            break
        t0 = time.monotonic()
        shrink = min(scale, 1.0) * 0.92
        if atlas.atlas_count > 1:
            shrink = min(shrink, 0.9)
        opts["padding"] = margin
        generate(0, atlas.texels_per_unit * shrink)
        last = time.monotonic() - t0
    vmapping, indices, uvs = atlas[0]
    np.savez(
        dst,
        vmapping=np.asarray(vmapping, np.int64),
        faces=np.asarray(indices, np.int64),
        uvs=np.asarray(uvs, np.float64),
        width=atlas.width,
        height=atlas.height,
        atlas_count=atlas.atlas_count,
        chart_count=atlas.chart_count,
        texels_per_unit=atlas.texels_per_unit,
        padding=opts["padding"],
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
