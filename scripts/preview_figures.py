"""Issue 13's figures: the preview against the book's view (Figure 6.4 for
the mesh) for the bundled sphere and torus, baked --aa analytic at 2048^2,
and the README picture (docs/torus_preview.png: texture view | book view |
difference x8).

    python scripts/preview_figures.py [PREVIEW_SIZE] [--write-docs]

Prints, per mesh: render seconds, the share of object pixels within 2/255
(what --preview-compare prints) and within 4/255 on the object pixels at
least 2 px from a brick edge and from the silhouette (the test's rule).
Brick edges are found with the book's view of a black/white pattern.
"""

import dataclasses
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("BAKER_NO_CACHE", "1")

import baker  # noqa: E402
from baker.device import get_device  # noqa: E402
from baker.preview.draw import PreviewRequest, agreement, draw, render_views  # noqa: E402


def far_from(mask: np.ndarray, px: int = 2) -> np.ndarray:
    """(H, W) bool: pixels whose (2px+1)^2 neighbourhood agrees in mask."""
    pad = np.pad(mask, px, mode="edge")
    h, w = mask.shape
    same = np.ones(mask.shape, bool)
    for dy in range(2 * px + 1):
        for dx in range(2 * px + 1):
            same &= pad[dy:dy + h, dx:dx + w] == mask
    return same


def figures(name: str, size: tuple[int, int], docs: bool) -> None:
    r = baker.bake(os.path.join(ROOT, "meshes", f"{name}.obj"), None, resolution=2048,
                   aa="analytic")
    dev = get_device(None)
    t0 = time.perf_counter()
    v = render_views(dev, r.uvmesh, r.params, size, ("texture", "book"), r.color)
    seconds = time.perf_counter() - t0
    tex, book = v["texture"], v["book"]
    bw = dataclasses.replace(r.params, lighting="none", brick_color=(1.0, 1.0, 1.0),
                             mortar_color=(0.0, 0.0, 0.0))
    edges = render_views(dev, r.uvmesh, bw, size, ("book",), None)["book"][..., 0]
    solid = tex[..., 3] == 1
    inner = solid & far_from(solid) & far_from(edges > 0.5) & ((edges == 0) | (edges == 1))
    err = np.abs(tex[..., :3] - book[..., :3]).max(-1)[inner]
    share2, n = agreement(tex, book)
    print(f"{name}: {size[0]}x{size[1]} texture + book views in {seconds:.2f} s; "
          f"{100 * share2:.2f} % of {n} object pixels within 2/255; "
          f"{100 * (err <= 4 / 255).mean():.2f} % of {inner.sum()} interior pixels "
          f"within 4/255 (max {err.max() * 255:.1f}/255)")
    if docs:
        draw(dev, r.uvmesh, r.params,
             PreviewRequest(os.path.join(ROOT, "docs", f"{name}_preview.png"), size,
                            compare=True), r.color)


def main(argv: list[str]) -> None:
    side = int(next((a for a in argv if a.isdigit()), "512"))
    for name in ("sphere", "torus"):
        figures(name, (side, side), "--write-docs" in argv and name == "torus")


if __name__ == "__main__":
    main(sys.argv[1:])
