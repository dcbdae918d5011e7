"""Draw docs/pattern-<name>.png: each pattern file of examples/patterns/ on
the bundled torus (meshes/torus.obj), baked at 512^2 with --aa adaptive:4
and texel lighting, previewed from the book's camera at 200x200.

    python scripts/make_pattern_pictures.py
"""

import os
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from baker.cli import main  # noqa: E402

# the --bricks-across each example is drawn with (its features across the torus)
ACROSS = {"checker": 16, "stripes": 12, "hex": 10, "planks": 30, "brickwork": 12}


def main_() -> int:
    folder = os.path.join(ROOT, "examples", "patterns")
    with tempfile.TemporaryDirectory() as tmp:
        for name in sorted(f[:-3] for f in os.listdir(folder) if f.endswith(".cl")):
            out = os.path.join(ROOT, "docs", f"pattern-{name}.png")
            code = main([os.path.join(ROOT, "meshes", "torus.obj"), "--out",
                         os.path.join(tmp, f"{name}.png"), "--pattern",
                         os.path.join(folder, f"{name}.cl"), "--aa", "adaptive:4",
                         "--lighting", "texel", "--resolution", "512", "--bricks-across",
                         str(ACROSS.get(name, 10)), "--preview", out, "--preview-size",
                         "200x200", "--quiet"])
            if code:
                return code
            print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main_())
