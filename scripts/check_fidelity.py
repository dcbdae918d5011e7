"""The book-fidelity check of issue 2 at a chosen resolution: bake the bundled
sphere and torus (xatlas), re-bake their exported OBJs with --uv keep
--aa none, and compare PNG and linear EXR (in display values) with an
independent float64 render of the book's formulas in UV space
(baker/reference/book.py, which shares no code with the baker).  Prints the fraction within 1/255.

    python scripts/check_fidelity.py [RESOLUTION]
"""

import os
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("BAKER_NO_CACHE", "1")

import OpenImageIO as oiio  # noqa: E402

from baker.cli import main  # noqa: E402
from baker.colour import linear_to_srgb  # noqa: E402
from baker.params import make_params  # noqa: E402
from baker.reference import book  # noqa: E402


def run(res: int, tmp: str) -> None:
    for name in ("sphere", "torus"):
        tex = os.path.join(tmp, f"{name}.png")
        assert main([os.path.join(ROOT, "meshes", f"{name}.obj"), "--out", tex,
                     "--resolution", str(res), "--quiet"]) == 0
        obj = os.path.join(tmp, f"{name}.obj")
        for lighting in ("vertex", "texel"):
            ref, covered_ref, far = book.render_obj(obj, res, make_params(lighting=lighting))
            for ext in ("png", "exr"):
                out = os.path.join(tmp, f"re_{name}_{lighting}.{ext}")
                assert main([obj, "--out", out, "--uv", "keep", "--lighting", lighting,
                             "--aa", "none", "--resolution", str(res), "--no-mesh-out",
                             "--quiet"]) == 0
                px = oiio.ImageBuf(out).get_pixels(oiio.FLOAT)
                rgb = px[..., :3] if ext == "png" else linear_to_srgb(px[..., :3])
                err = np.abs(rgb - ref[..., :3]).max(-1) * 255
                interior = err[covered_ref & far]
                covered = err[covered_ref]
                print(f"{name:6s} {lighting:6s} {ext}: "
                      f"{100 * (interior <= 1.0001).mean():.3f}% of {interior.size} interior "
                      f"texels within 1/255 (max {interior.max():.2f}/255); "
                      f"all covered texels: {100 * (covered <= 1.0001).mean():.3f}%")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        run(int(sys.argv[1]) if len(sys.argv) > 1 else 512, tmp)
