"""The UV mesh's OBJ lines made by the device's kernel against Python's
formatting (the reference), one part at a time, on a UV mesh a bake wrote:

    bake MESH --out DIR/x.png --no-cache      # writes DIR/x.obj
    python scripts/bench_obj.py DIR/x.obj [--rounds 3]

Prints each part's lines (v, vt, vn, f), best-of-rounds seconds of each
way, and whether the bytes are the same (they must be).  Wall seconds on a
quiet process: in a bake the Python formatting also holds the GIL the
bake's own threads need.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from baker.device import get_device  # noqa: E402
from baker.io import mesh_writers, obj_lines  # noqa: E402
from baker.io.mesh import load_mesh  # noqa: E402


def best(fn, rounds: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(rounds):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("obj", help="an OBJ with UVs and normals (a bake's UV mesh)")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    md = load_mesh(args.obj)
    device = get_device(None)
    obj_lines.face_lines(device, md.faces[:1] + 1)  # the program built (or loaded) first
    parts = [("v", md.positions, "g", 17), ("vt", md.uvs, "f", 9),
             ("vn", md.normals, "g", 9)]
    print(f"{args.obj}: {md.positions.shape[0]:,} vertices, {md.faces.shape[0]:,} faces; "
          f"{device.name}")
    print("| lines | count | kernel s | Python s | ratio | same bytes |")
    print("|---|---:|---:|---:|---:|---|")
    for head, arr, kind, precision in parts:
        k, got = best(lambda a=arr, h=head, kd=kind, p=precision:
                      obj_lines.number_lines(device, h, a, kd, p), args.rounds)

        def python(a=arr, h=head, kd=kind, p=precision):
            buf = io.StringIO()
            mesh_writers._rows(buf, h + f" %.{p}{kd}" * a.shape[1], a)
            return buf.getvalue()

        py, want = best(python, args.rounds)
        print(f"| {head} | {arr.shape[0]:,} | {k:.3f} | {py:.3f} | {k / py:.2f} | "
              f"{'yes' if got.decode('ascii') == want else 'NO'} |")
    k, got = best(lambda: obj_lines.face_lines(device, md.faces + 1), args.rounds)

    def numpy_faces():
        buf = io.StringIO()
        mesh_writers._face_rows(buf, md.faces + 1)
        return buf.getvalue()

    py, want = best(numpy_faces, args.rounds)
    print(f"| f (Python: NumPy's) | {md.faces.shape[0]:,} | {k:.3f} | {py:.3f} | {k / py:.2f} | "
          f"{'yes' if got.decode('ascii') == want else 'NO'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
