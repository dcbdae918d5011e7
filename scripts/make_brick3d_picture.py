"""docs/brick3d.png: the same cube baked with --pattern brick (the book's:
bricks infinitely deep, so faces looking along x or y show stripes) and
--pattern brick3d, side by side; albedo (--lighting none), --aa analytic.
The cube is baker.samples.uv_cube (a 3 x 2 atlas, bottom row +x -x +y, top
row -y +z -z), 1.5 a side, placed so that no face lies in a joint.
Composed with OpenImageIO.

    python scripts/make_brick3d_picture.py [--size 384] [--out docs/brick3d.png]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))  # run from a checkout without installing

import OpenImageIO as oiio  # noqa: E402

from baker import bake  # noqa: E402
from baker.colour import encode_display  # noqa: E402
from baker.io.mesh import build_mesh  # noqa: E402
from baker.samples import uv_cube  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=384, help="texels a side per bake")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "docs", "brick3d.png"))
    args = ap.parse_args()
    pos, nrm, faces, uv = uv_cube(size=1.5, centre=(0.03, 0.02, 0.02))
    mesh = build_mesh(pos, faces, nrm, uv)
    gap = 8
    canvas = oiio.ImageBuf(oiio.ImageSpec(2 * args.size + gap, args.size, 3, oiio.UINT8))
    oiio.ImageBufAlgo.fill(canvas, (1.0, 1.0, 1.0))
    for k, pattern in enumerate(("brick", "brick3d")):
        r = bake(mesh, None, pattern=pattern, aa="analytic", lighting="none", uv="keep",
                 resolution=args.size, cache=False)
        rgb = np.ascontiguousarray(encode_display(r.color[..., :3], 8))
        oiio.ImageBufAlgo.paste(canvas, k * (args.size + gap), 0, 0, 0, oiio.ImageBuf(rgb))
    if not canvas.write(args.out):
        raise SystemExit(f"writing {args.out} failed: {canvas.geterror()}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
