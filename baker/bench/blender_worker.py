"""What Blender does with the same inputs, for `bake bench --vs-blender` and
`scripts/bench_unwrap.py --vs-blender`.

Run by path with an interpreter where ``import bpy`` works (``pip install
bpy`` gives Blender 5.x as a module; it pins its own NumPy, so it usually
lives in a virtual environment of its own). Imports only bpy and NumPy,
never the baker: this process is what a Blender user would run.

    python blender_worker.py bake IN.npz OUT.npy --resolution N --scale K --samples S
        --colors BR,BG,BB,MR,MG,MB
    python blender_worker.py smart-uv IN.npz OUT.npz [--angle-limit DEG] [--island-margin M]
    python blender_worker.py cold MESH.obj OUT.png UVS.npz --resolution N --colors ...

IN.npz holds ``positions`` (V, 3) float64, ``faces`` (F, 3) int64 and, for
``bake``, ``uvs`` (V, 2) float64 (one UV per vertex, v up).

``bake``: an EMIT bake with Cycles on the CPU of the book's brick built from
Blender's Brick Texture node, which reproduces Listing 6.2's pattern exactly
(tests/test_bench_blender.py checks it): Object coordinates -> Mapping (Point) scale (1, 4/3, 1),
location (-0.135, 0.015, 0) -> Brick Texture (brick width 0.30, row height
0.20, mortar size 0.015, smooth 0, bias 0, scale 1, offset 0.5 every 2
rows, squash 1; Color1 = Color2 = BrickColor, Mortar = MortarColor) ->
Emission, into a K*N square float image (colour space Non-Color: the
colours' numbers are baked as they are), margin 0, S samples, no denoising;
then the mean of each K x K block's baked pixels. OUT.npy: (N, N, 4)
float32, row 0 at the top (the baker's row order): RGB, the display values
the node emits, and the fraction of the block's pixels Blender baked (0:
none, a texel Blender's rasterization left out).

``smart-uv``: Smart UV Project (UV > Smart UV Project, defaults: angle limit
66 degrees; the island margin given as a fraction of the UV square) over
the whole mesh, timed alone. OUT.npz:
``loop_uvs`` (F, 3, 2) float64 (corner c of face f), ``seconds`` ().

Prints one JSON line: {"seconds_op": ..., "seconds_setup": ...}.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import bpy
import numpy as np

BOOK_MAPPING_SCALE = (1.0, 4.0 / 3.0, 1.0)
BOOK_MAPPING_LOCATION = (-0.135, 0.015, 0.0)


def empty_scene() -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)


def add_mesh(positions: np.ndarray, faces: np.ndarray, uvs: np.ndarray | None):
    """A linked, selected, active object of the triangles; its UV map from
    per-vertex uvs (V, 2) when given."""
    me = bpy.data.meshes.new("baked")
    me.from_pydata(positions.tolist(), [], faces.tolist())
    if uvs is not None:
        layer = me.uv_layers.new(name="UVMap")
        # from_pydata keeps each triangle's corner order: loop 3f + c is faces[f, c]
        layer.data.foreach_set("uv", uvs[faces.reshape(-1)].astype(np.float32).ravel())
    me.update()
    ob = bpy.data.objects.new("baked", me)
    bpy.context.scene.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    ob.select_set(True)
    return ob


def brick_material(colors: list[float], image):
    """The book's brick as Blender nodes (see the module docstring)."""
    mat = bpy.data.materials.new("brick")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    coords = nodes.new("ShaderNodeTexCoord")
    mapping = nodes.new("ShaderNodeMapping")
    mapping.vector_type = "POINT"
    mapping.inputs["Location"].default_value = BOOK_MAPPING_LOCATION
    mapping.inputs["Scale"].default_value = BOOK_MAPPING_SCALE
    brick = nodes.new("ShaderNodeTexBrick")
    brick.offset, brick.offset_frequency = 0.5, 2
    brick.squash, brick.squash_frequency = 1.0, 2
    brick_rgba = (*colors[:3], 1.0)
    for name, value in (("Color1", brick_rgba), ("Color2", brick_rgba),
                        ("Mortar", (*colors[3:6], 1.0)), ("Scale", 1.0),
                        ("Mortar Size", 0.015), ("Mortar Smooth", 0.0), ("Bias", 0.0),
                        ("Brick Width", 0.30), ("Row Height", 0.20)):
        brick.inputs[name].default_value = value
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    output = nodes.new("ShaderNodeOutputMaterial")
    links.new(coords.outputs["Object"], mapping.inputs["Vector"])
    links.new(mapping.outputs["Vector"], brick.inputs["Vector"])
    links.new(brick.outputs["Color"], emission.inputs["Color"])
    links.new(emission.outputs["Emission"], output.inputs["Surface"])
    target = nodes.new("ShaderNodeTexImage")  # the bake writes the active image node
    target.image = image
    nodes.active = target
    return mat


def read_pixels(image) -> np.ndarray:
    """(side, side, 4) float64 RGBA of a square image, row 0 at the top."""
    side = image.size[0]
    px = np.empty(side * side * 4, np.float32)
    image.pixels.foreach_get(px)
    return px.reshape(side, side, 4)[::-1].astype(np.float64)


def block_mean(rgba: np.ndarray, k: int) -> np.ndarray:
    """(N, N, 4) float32 of a (kN, kN, 4) bake, row 0 at the top: each k x k
    block's mean RGB over its baked pixels (alpha > 0.5), and the fraction
    baked. Only baked pixels count, so a texel on a chart's border is not
    darkened by the unbaked pixels of its block past the border."""
    n = rgba.shape[0] // k
    baked = rgba[..., 3:] > 0.5
    count = baked.reshape(n, k, n, k, 1).sum(axis=(1, 3))
    total = (rgba[..., :3] * baked).reshape(n, k, n, k, 3).sum(axis=(1, 3))
    rgb = total / np.maximum(count, 1)
    return np.concatenate([rgb, count / (k * k)], axis=2).astype(np.float32)


def bake(args, data) -> dict:
    t0 = time.perf_counter()
    empty_scene()
    ob = add_mesh(data["positions"], data["faces"], data["uvs"])
    side = args.resolution * args.scale
    image = bpy.data.images.new("bake", side, side, float_buffer=True, alpha=True)
    # transparent before the bake, which (use_clear off) makes what it bakes
    # opaque: alpha tells baked pixels (Blender's own clear is opaque black)
    image.colorspace_settings.name = "Non-Color"  # (setting it regenerates the pixels)
    image.pixels.foreach_set(np.zeros(side * side * 4, np.float32))
    ob.data.materials.append(brick_material([float(c) for c in args.colors.split(",")], image))
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.render.bake.margin = 0
    t1 = time.perf_counter()
    bpy.ops.object.bake(type="EMIT", margin=0, use_clear=False)
    t2 = time.perf_counter()
    np.save(args.out, block_mean(read_pixels(image), args.scale))
    return {"seconds_setup": t1 - t0, "seconds_op": t2 - t1}


def smart_uv(args, data) -> dict:
    t0 = time.perf_counter()
    empty_scene()
    ob = add_mesh(data["positions"], data["faces"], None)
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    t1 = time.perf_counter()
    # FRACTION: the margin is that fraction of the UV square, a fixed gap in
    # texels at a given resolution (the default, SCALED, scales it per island)
    bpy.ops.uv.smart_project(angle_limit=math.radians(args.angle_limit),
                             island_margin=args.island_margin, margin_method="FRACTION")
    t2 = time.perf_counter()
    bpy.ops.object.mode_set(mode="OBJECT")
    me = ob.data
    uv = np.empty(len(me.loops) * 2, np.float64)
    me.uv_layers.active.data.foreach_get("uv", uv)
    np.savez(args.out, loop_uvs=uv.reshape(-1, 3, 2), seconds=np.float64(t2 - t1))
    return {"seconds_setup": t1 - t0, "seconds_op": t2 - t1}


def cold(args) -> dict:
    """What a user does in Blender with a mesh without UVs: import the OBJ,
    Smart UV Project at its defaults, an EMIT bake of the brick at one
    sample (no margin), the PNG saved.  Also saves the atlas: loop_uvs
    (F, 3, 2) and loop_positions (F, 3, 3) float64 (the importer's own
    triangles and coordinates) to args.uv_out, after the timed work."""
    t0 = time.perf_counter()
    empty_scene()
    bpy.ops.wm.obj_import(filepath=args.mesh)
    ob = bpy.context.selected_objects[0]
    bpy.context.view_layer.objects.active = ob
    t1 = time.perf_counter()
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.uv.smart_project()
    bpy.ops.object.mode_set(mode="OBJECT")
    t2 = time.perf_counter()
    image = bpy.data.images.new("bake", args.resolution, args.resolution, alpha=True)
    ob.data.materials.clear()
    ob.data.materials.append(brick_material([float(c) for c in args.colors.split(",")], image))
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.render.bake.margin = 0
    bpy.ops.object.bake(type="EMIT", margin=0)
    t3 = time.perf_counter()
    image.filepath_raw = args.out
    image.file_format = "PNG"
    image.save()
    t4 = time.perf_counter()
    me = ob.data
    me.calc_loop_triangles()
    tris = np.empty(len(me.loop_triangles) * 3, np.int64)
    me.loop_triangles.foreach_get("loops", tris)
    uv = np.empty(len(me.loops) * 2, np.float64)
    me.uv_layers.active.data.foreach_get("uv", uv)
    vidx = np.empty(len(me.loops), np.int64)
    me.loops.foreach_get("vertex_index", vidx)
    co = np.empty(len(me.vertices) * 3, np.float64)
    me.vertices.foreach_get("co", co)
    np.savez(args.uv_out, loop_uvs=uv.reshape(-1, 2)[tris].reshape(-1, 3, 2),
             loop_positions=co.reshape(-1, 3)[vidx[tris]].reshape(-1, 3, 3))
    return {"seconds_import": t1 - t0, "seconds_smart_uv": t2 - t1, "seconds_bake": t3 - t2,
            "seconds_save": t4 - t3}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    b = sub.add_parser("bake")
    b.add_argument("mesh")
    b.add_argument("out")
    b.add_argument("--resolution", type=int, required=True)
    b.add_argument("--scale", type=int, default=1)
    b.add_argument("--samples", type=int, default=1)
    b.add_argument("--colors", required=True)
    s = sub.add_parser("smart-uv")
    s.add_argument("mesh")
    s.add_argument("out")
    s.add_argument("--angle-limit", type=float, default=66.0)
    s.add_argument("--island-margin", type=float, default=0.0)
    c = sub.add_parser("cold")
    c.add_argument("mesh")
    c.add_argument("out")
    c.add_argument("uv_out")
    c.add_argument("--resolution", type=int, required=True)
    c.add_argument("--colors", required=True)
    args = ap.parse_args(argv)
    if args.what == "cold":
        print(json.dumps(cold(args)))
        return 0
    with np.load(args.mesh) as f:
        data = {k: f[k] for k in f.files}
    data.setdefault("uvs", None)
    report = bake(args, data) if args.what == "bake" else smart_uv(args, data)
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
