"""Throughput benchmark: each stage against what the device and the encoder allow.

    python scripts/bench_throughput.py [--resolution 4096] [--repeat 3] [--device SPEC]
                                       [--json PATH] [--against REV]

One run measures, on the chosen OpenCL device, at N x N on the bundled torus
(its xatlas atlas, from a geometry cache under --work):

- ``fill``: a float4 fill of the N x N image (kernels/throughput.cl), the
  yardstick: 16 bytes written per texel, the least a shade kernel writes;
- ``shade <lighting>/<aa>``: the shade kernel alone (Shader.launch, ids
  already on the device) over the bake's bands, for lighting none / vertex /
  texel x aa none / analytic;
- ``raster`` and ``gutter``: a cold bake's two geometry stages over its bands;
- ``oiio exr`` / ``oiio png``: OpenImageIO writing the same, precomputed
  pixels alone (half RGBA zip EXR; 8-bit RGB PNG at the bake's zlib level
  and filter, as a bake writes them);
- ``bake exr`` / ``bake png``: a warm bake (geometry cached, kernels built)
  through the Python API, the stages it reports; ``... streamed``: the same
  with ``keep_arrays=False`` (no whole-image arrays returned: what a bake
  above 4096 x 4096 does by default);
- ``process 256``: a whole ``bake`` process for a warm 256 x 256 bake
  (bytecode caches written, as an installed package has them).

Every figure is the best of --repeat runs after a warm-up (the machine may
be shared: the best run is the one least disturbed); the ratios that the
throughput issue sets targets for are printed against those targets.
``--against REV`` also runs REV's own copy of this script (in a temporary
git worktree) in the same invocation and prints both side by side.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TORUS = os.path.join(ROOT, "meshes", "torus.obj")
VARIANTS = [(lit, aa) for lit in ("none", "vertex", "texel") for aa in ("none", "analytic")]
# (name, numerator, denominator, target): the ratios
RATIOS = [
    ("unlit none / fill", "shade none/none", "fill", 3.0),
    ("vertex analytic / fill", "shade vertex/analytic", "fill", 6.0),
    ("texel analytic / fill", "shade texel/analytic", "fill", 10.0),
    ("bake exr / oiio exr", "bake exr", "oiio exr", 1.3),
    ("bake png / oiio png", "bake png", "oiio png", 1.3),
    ("streamed exr / oiio exr", "bake exr streamed", "oiio exr", 1.3),
    ("streamed png / oiio png", "bake png streamed", "oiio png", 1.3),
]


def best_of(fn, repeat: int) -> float:
    """Best wall seconds of `repeat` calls of fn() after one warm-up call."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def geometry(res: int, cache_dir: str, device: str | None, mesh: str = TORUS,
             uv: str = "auto"):
    """(uvmesh, ext (res, res) int32) of the mesh (the torus), baked once into
    the cache; uv "keep" takes the mesh's own UVs (bench_shade --uvs: two trees
    then shade the same texels)."""
    from baker import bake
    from baker.cache import GeometryLookup, open_cache
    from baker.params import make_params

    params = make_params(resolution=res, device=device, uv=uv)
    lookup = GeometryLookup(open_cache(True, cache_dir), params)
    geom = lookup.lookup(mesh)
    if geom is None:
        bake(mesh, None, cache_dir=cache_dir, resolution=res, device=device, uv=uv)
        geom = GeometryLookup(open_cache(True, cache_dir), params).lookup(mesh)
    return geom.uvmesh, np.array(geom.ext)


def time_fill(dev, res: int, repeat: int) -> float:
    cl = dev.cl
    n = res * res
    buf = cl.Buffer(dev.context, cl.mem_flags.WRITE_ONLY, 16 * n)
    k = dev.kernel("throughput.cl", "fill_float4")
    value = np.array([0.5, 0.25, 0.125, 1.0], np.float32)

    def run():
        k(dev.queue, (n,), None, buf, value, np.int32(n))
        dev.queue.finish()

    return best_of(run, repeat)


def shade_run(dev, uvmesh, ext: np.ndarray, res: int, lighting: str, aa: str):
    """(run, tiles): run() launches the shade kernel alone over the bake's
    bands, ids already on the device; tiles are (r0, rows, id buffer,
    {"color": buffer}), the colour readable for a digest (bench_shade.py)."""
    from baker.bands import BAND_TEXELS, bands
    from baker.params import make_params
    from baker.shade import Shader

    cl = dev.cl
    mf = cl.mem_flags
    params = make_params(resolution=res, lighting=lighting, aa=aa)
    shader = Shader(dev, uvmesh, res, res, params, ())
    tiles = []
    for r0, rows in bands(res, res, BAND_TEXELS):
        ids = np.ascontiguousarray(ext[r0 : r0 + rows])
        id_buf = cl.Buffer(dev.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=ids)
        color = cl.Buffer(dev.context, mf.READ_WRITE, 16 * ids.size)
        tiles.append((r0, rows, id_buf, {"color": color}))

    def run():
        for r0, rows, id_buf, bufs in tiles:
            shader.launch(id_buf, 0, r0, res, rows, bufs)
        dev.queue.finish()

    return run, tiles


def time_shade(dev, uvmesh, ext: np.ndarray, res: int, lighting: str, aa: str,
               repeat: int) -> float:
    """The shade kernel alone over the bake's bands (ids already on the device)."""
    return best_of(shade_run(dev, uvmesh, ext, res, lighting, aa)[0], repeat)


def time_geometry(dev, uvmesh, res: int, margin: int, repeat: int) -> dict[str, float]:
    """Best raster and gutter seconds of a cold bake's band loop."""
    from baker.bands import BAND_TEXELS, bands
    from baker.geometry import RasterizedIds
    from baker.timing import StageClock

    best = {"raster": np.inf, "gutter": np.inf}
    for _ in range(repeat + 1):
        clock = StageClock(("raster", "gutter"))
        source = RasterizedIds(dev, uvmesh, res, res, margin, None, clock)
        for r0, rows in bands(res, res, BAND_TEXELS):
            source.band(r0, rows)
        for k in best:
            best[k] = min(best[k], clock.seconds[k])
    return best


def oiio_write(path: str, pixels: np.ndarray, fmt, channels: tuple[str, ...],
               attrs: dict) -> None:
    """Write (H, W, C) pixels (already in the file's type) with OpenImageIO alone."""
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.channelnames = channels
    for k, v in attrs.items():
        spec.attribute(k, v)
    out = oiio.ImageOutput.create(path)
    if not out.open(path, spec) or not out.write_image(pixels) or not out.close():
        raise SystemExit(f"OpenImageIO failed on {path}: {oiio.geterror()}")


def time_writes(color: np.ndarray, work: str, repeat: int) -> dict[str, float]:
    """OpenImageIO writing a bake's final pixels, precomputed, as the bake writes them."""
    import OpenImageIO as oiio

    from baker.colour import encode_display, srgb_to_linear
    from baker.io.textures import png_attributes
    from baker.params import PNG_COMPRESSION

    exr = np.empty(color.shape, np.float16)
    exr[..., :3] = srgb_to_linear(color[..., :3])
    exr[..., 3] = color[..., 3]
    png = encode_display(color[..., :3], 8)
    p_exr, p_png = os.path.join(work, "oiio.exr"), os.path.join(work, "oiio.png")
    return {
        "oiio exr": best_of(lambda: oiio_write(p_exr, exr, oiio.HALF, ("R", "G", "B", "A"),
                                               {"compression": "zip"}), repeat),
        "oiio png": best_of(lambda: oiio_write(p_png, png, oiio.UINT8, ("R", "G", "B"),
                                               png_attributes(PNG_COMPRESSION)), repeat),
    }


def time_bakes(res: int, work: str, cache_dir: str, device: str | None,
               repeat: int) -> tuple[dict[str, float], np.ndarray]:
    """Warm in-process bakes to EXR and PNG: best total and that run's stages;
    and the baked colour (H, W, 4) float32."""
    from baker import bake

    out: dict[str, float] = {}
    color = None
    for ext, keep in (("exr", None), ("png", None), ("exr", False), ("png", False)):
        runs = []
        for _ in range(repeat + 1):
            r = bake(TORUS, os.path.join(work, f"bake.{ext}"), mesh_out="", cache_dir=cache_dir,
                     resolution=res, aa="none", device=device, keep_arrays=keep)
            runs.append(r.timings)
            color = r.color if r.color is not None else color
        best = min(runs[1:], key=lambda t: t["total"])
        name = f"bake {ext}" + (" streamed" if keep is False else "")
        out[name] = best["total"]
        for stage in ("shade", "write", "cache"):
            out[f"{name}: {stage}"] = best[stage]
    return out, color


def time_process(work: str, cache_dir: str, device: str | None, repeat: int) -> float:
    """A whole `bake` process for a warm 256 x 256 PNG bake, best wall seconds."""
    cmd = [sys.executable, "-m", "baker.cli", TORUS, "--out", os.path.join(work, "small.png"),
           "--resolution", "256", "--quiet", "--no-mesh-out", "--cache-dir", cache_dir]
    if device:
        cmd += ["--device", device]
    # with bytecode caches, as an installed package has them (pip compiles
    # them): PYTHONDONTWRITEBYTECODE would time the compilation of every module
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return best_of(lambda: subprocess.run(cmd, check=True, env=env), repeat)


def measure(res: int, repeat: int, work: str, device: str | None) -> dict:
    from baker.device import get_device

    cache_dir = os.path.join(work, "cache")
    dev = get_device(device)
    uvmesh, ext = geometry(res, cache_dir, device)
    fig: dict[str, float] = {"fill": time_fill(dev, res, repeat)}
    for lighting, aa in VARIANTS:
        fig[f"shade {lighting}/{aa}"] = time_shade(dev, uvmesh, ext, res, lighting, aa, repeat)
    fig.update(time_geometry(dev, uvmesh, res, 8, repeat))
    bakes, color = time_bakes(res, work, cache_dir, device, repeat)
    fig.update(time_writes(color, work, repeat))
    fig.update(bakes)
    fig["process 256"] = time_process(work, cache_dir, device, repeat)
    return {"device": dev.name, "resolution": res, "repeat": repeat, "seconds": fig}


def ratios(fig: dict[str, float]) -> dict[str, float]:
    """The issue's ratios (nan where a run lacks a figure: an older tree's)."""
    nan = float("nan")
    return {name: fig.get(a, nan) / fig.get(b, nan) for name, a, b, _ in RATIOS}


def report(runs: dict[str, dict]) -> str:
    """A table: one column per run (label -> measure() result)."""
    labels = list(runs)
    first = runs[labels[0]]
    lines = [f"{first['device']}, {first['resolution']}^2 torus, best of {first['repeat']}"
             " (a shared machine: absolute times are noisy, ratios less so)",
             f"{'seconds':32s}" + "".join(f"{k:>14s}" for k in labels)]
    keys = list(dict.fromkeys(k for r in runs.values() for k in r["seconds"]))
    for key in keys:
        lines.append(f"{key:32s}" + "".join(
            f"{runs[k]['seconds'].get(key, float('nan')):14.3f}" for k in labels))
    lines.append(f"{'ratio (target)':32s}")
    for name, _, _, target in RATIOS:
        vals = "".join(f"{ratios(runs[k]['seconds'])[name]:14.2f}" for k in labels)
        lines.append(f"{name + f' (<= {target:g})':32s}{vals}")
    lines.append(f"{'process 256 (<= 0.45 s)':32s}" + "".join(
        f"{runs[k]['seconds']['process 256']:14.3f}" for k in labels))
    return "\n".join(lines)


def run_other(rev: str, args: argparse.Namespace, tmp: str) -> dict:
    """REV's own copy of this script, in a temporary worktree, as JSON."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from compare_outputs import checkout

    tree = checkout(rev, os.path.join(tmp, "tree"))
    try:
        out = os.path.join(tmp, "other.json")
        cmd = [sys.executable, os.path.join(tree, "scripts", "bench_throughput.py"),
               "--resolution", str(args.resolution), "--repeat", str(args.repeat),
               "--work", os.path.join(tmp, "other"), "--json", out]
        if args.device:
            cmd += ["--device", args.device]
        subprocess.run(cmd, cwd=tree, check=True, env=dict(os.environ, PYTHONPATH=tree))
        with open(out, encoding="utf-8") as fh:
            return json.load(fh)
    finally:
        subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", tree], check=False)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--device", help="OpenCL device SPEC (as bake --device)")
    ap.add_argument("--work", default=os.path.join("bench-out", "throughput"))
    ap.add_argument("--json", help="also write the figures to this JSON file")
    ap.add_argument("--against", help="git revision to run side by side (its own copy)")
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        if args.against:
            runs[args.against] = run_other(args.against, args, tmp)
        runs["this tree"] = measure(args.resolution, args.repeat, args.work, args.device)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(runs["this tree"], fh, indent=1)
    print(report(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
