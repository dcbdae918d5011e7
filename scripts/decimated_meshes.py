"""Mid-size test meshes (10,000-50,000 faces) made from the shared scans by
Blender's Decimate modifier (collapse, triangulated), written as plain OBJ
files without UVs or normals: the meshes behind docs/unwrap.md's and
docs/performance.md's mid-size figures.  Run it with Blender's Python:

    BPY/bin/python scripts/decimated_meshes.py --meshes ../shared/meshes --out DIR

(`python3 -m venv BPY && BPY/bin/pip install bpy` gives Blender 5.x as a
module.)  Decimation is deterministic for a given Blender, so the same
version writes the same files.
"""

from __future__ import annotations

import argparse
import os
import sys

# (source in the shared meshes, Decimate ratio, file written)
MESHES = (
    ("skull.obj", 0.15, "skull15k.obj"),
    ("skull.obj", 0.35, "skull35k.obj"),
    ("stanford-bunny.obj", 0.2, "bunny14k.obj"),
    ("stanford-bunny.obj", 0.45, "bunny31k.obj"),
    ("nefertiti-lowres.obj", 0.3, "nef21k.obj"),
    ("nefertiti-lowres.obj", 0.6, "nef42k.obj"),
)


def decimate(src: str, dst: str, ratio: float) -> int:
    """Write `src` decimated to `ratio` of its faces as `dst`; its face count."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.obj_import(filepath=src)
    ob = bpy.context.selected_objects[0]
    bpy.context.view_layer.objects.active = ob
    mod = ob.modifiers.new("decimate", "DECIMATE")
    mod.ratio = ratio
    mod.use_collapse_triangulate = True
    bpy.ops.object.modifier_apply(modifier=mod.name)
    bpy.ops.wm.obj_export(filepath=dst, export_uv=False, export_normals=False,
                          export_materials=False, export_triangulated_mesh=True)
    return len(ob.data.polygons)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--meshes", required=True, help="the shared meshes' folder")
    ap.add_argument("--out", required=True, help="folder to write the meshes to")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    for src, ratio, name in MESHES:
        path = os.path.join(a.meshes, src)
        if not os.path.exists(path):
            print(f"{src} not found in {a.meshes}: {name} left out", file=sys.stderr)
            continue
        faces = decimate(path, os.path.join(a.out, name), ratio)
        print(f"{name}: {faces} faces")
    return 0


if __name__ == "__main__":
    sys.exit(main())
