"""`bake bench --vs-blender`: the bench planes baked by Blender's Cycles and
by `bake`, as whole processes, in the same run, against the same truth.

Blender runs in its own interpreter (``import bpy`` there; ``pip install
bpy`` gives Blender 5.x as a module, which pins its own NumPy): the one
``--blender-python`` names, else ``$BAKER_BLENDER_PYTHON``, else this one if
bpy is importable here. It runs baker/bench/blender_worker.py: the book's brick
from Blender's Brick Texture node, an EMIT bake of K*N texels with S
samples, the mean of each K x K block (see that file).

For each bench plane (``plane``, ``plane-rotated``) and resolution N, the
bench mesh with its UVs is written as an OBJ; `bake` reads that OBJ
(``--uv keep --lighting none --no-cache --float --raw``: 32-bit display
values, the numbers the truth is in) and Blender the same loaded arrays.
The truth (baker/reference/truth.py, the 1-texel box filter) is computed once per
plane and resolution from the OBJ as `bake` loads it. Errors are over the
covered texels, in 8-bit code values, as the sweep's; for Blender over the
covered texels it baked (its rasterization leaves a few border texels out:
``texels_unbaked``, not counted as error). Seconds are whole
processes (interpreter start, imports, mesh, bake, image written or saved),
the median of ``runs`` after one untimed warm-up of each tool.
"""

from __future__ import annotations

import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..errors import BakeInputError
from . import compile_package

PLANES = ("plane", "plane-rotated")
# K x S: bake K times larger with S samples, average K x K blocks
CONFIGS_DEFAULT = ((1, 1), (1, 16), (2, 16), (4, 16))
WORKER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_worker.py")


def blender_python(explicit: str | None) -> str:
    """The interpreter that imports bpy (see the module docstring)."""
    path = explicit or os.environ.get("BAKER_BLENDER_PYTHON")
    if path:
        probe = subprocess.run([path, "-c", "import bpy"], capture_output=True, text=True)
        if probe.returncode != 0:
            raise BakeInputError(f"--vs-blender: {path} cannot import bpy "
                                 "(pip install bpy there: Blender 5.x as a module)")
        return path
    if importlib.util.find_spec("bpy") is not None:
        return sys.executable
    raise BakeInputError("--vs-blender needs Blender's bpy: pip install bpy (Python 3.11) in "
                         "some environment, then --blender-python PATH/TO/ITS/python")


def parse_configs(text: str | None) -> list[tuple[int, int]]:
    """'1x1,4x16' -> [(1, 1), (4, 16)] (scale x samples)."""
    if not text:
        return list(CONFIGS_DEFAULT)
    out = []
    for item in (t.strip() for t in text.split(",") if t.strip()):
        try:
            k, s = (int(v) for v in item.lower().split("x"))
        except ValueError:
            raise BakeInputError(f"--blender-configs: {item!r} is not KxS, e.g. 4x16") from None
        if not (1 <= k <= 16 and 1 <= s <= 4096):
            raise BakeInputError(f"--blender-configs: {item!r} needs 1 <= K <= 16, "
                                 "1 <= S <= 4096")
        out.append((k, s))
    return out


def timed_process(cmd: list[str], runs: int) -> tuple[float, str]:
    """Median wall seconds of `runs` runs of cmd after one untimed warm-up;
    the last run's stdout. A failing run raises RuntimeError with its stderr."""
    seconds, out = [], ""
    for i in range(runs + 1):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd[:3])} ...: exit {proc.returncode}: "
                               f"{proc.stderr.strip()[-400:]}")
        if i:
            seconds.append(time.perf_counter() - t0)
        out = proc.stdout
    return statistics.median(seconds), out


def plane_case(name: str, res: int, meshes: str, tmp: str) -> dict:
    """The OBJ of bench plane `name` at `res`, the arrays `bake` loads from
    it (as an .npz for Blender), its covered texels and their truth."""
    from ..bake import bake
    from ..io.mesh import load_mesh
    from ..io.mesh_writers import obj_text
    from ..reference.truth import truth_color
    from .cases import load_bench_mesh

    obj = os.path.join(tmp, f"{name}-{res}.obj")
    with open(obj, "w", encoding="utf-8") as fh:
        fh.write(obj_text(load_bench_mesh(name, res, meshes), None))
    first = bake(load_mesh(obj), resolution=res, lighting="none", aa="none", uv="keep",
                 pattern="brick")
    um = first.uvmesh
    npz = os.path.join(tmp, f"{name}-{res}.npz")
    np.savez(npz, positions=um.positions, faces=um.faces, uvs=um.uvs)
    p = first.params
    return {"obj": obj, "npz": npz, "mask": first.ids > 0,
            "truth": truth_color(um, first.ids, p),
            "colors": ",".join(repr(float(c)) for c in (*p.brick_color, *p.mortar_color))}


def read_exr_rgb(path: str) -> np.ndarray:
    """(H, W, 3) float64 RGB of an image file (OpenImageIO)."""
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(path)
    return np.asarray(buf.get_pixels(oiio.FLOAT), np.float64)[..., :3]


def vs_rows(meshes: list[str], resolutions: list[int], methods: list[str],
            configs: list[tuple[int, int]], runs: int, mesh_dir: str, python: str,
            log=print) -> list[dict]:
    """One row per (plane, resolution, tool and method): see the module docstring."""
    from .cases import error_stats

    compile_package()  # the processes timed import baker as installed
    planes = [m for m in meshes if m in PLANES] or list(PLANES)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-blender-") as tmp:
        for res in resolutions:
            for name in planes:
                case = plane_case(name, res, mesh_dir, tmp)
                texels = int(case["mask"].sum())
                for method in methods:
                    out = os.path.join(tmp, "bake.exr")
                    cmd = [sys.executable, "-m", "baker.cli", case["obj"], "--out", out,
                           "--resolution", str(res), "--uv", "keep", "--lighting", "none",
                           "--aa", method, "--no-cache", "--no-mesh-out", "--float", "--raw",
                           "--quiet"]
                    secs, _ = timed_process(cmd, runs)
                    err = error_stats(read_exr_rgb(out), case["truth"], case["mask"])
                    rows.append(_row("bake", method, name, res, texels, runs, secs, err))
                    log(_line(rows[-1]))
                for k, s in configs:
                    out = os.path.join(tmp, "blender.npy")
                    cmd = [python, WORKER, "bake", case["npz"], out, "--resolution", str(res),
                           "--scale", str(k), "--samples", str(s), "--colors", case["colors"]]
                    secs, stdout = timed_process(cmd, runs)
                    baked = np.load(out)
                    both = case["mask"] & (baked[..., 3] > 0)
                    err = error_stats(baked[..., :3], case["truth"], both)
                    row = _row("blender", f"cycles {k}x{s}", name, res, int(both.sum()), runs,
                               secs, err)
                    row["texels_unbaked"] = texels - int(both.sum())
                    row["seconds_bake_op"] = json.loads(stdout.strip().splitlines()[-1])[
                        "seconds_op"]
                    rows.append(row)
                    log(_line(row))
    return rows


def _row(tool: str, method: str, mesh: str, res: int, texels: int, runs: int, secs: float,
         err: dict) -> dict:
    return {"tool": tool, "method": method, "mesh": mesh, "resolution": res,
            "texels": texels, "runs": runs, "seconds_process": secs, "error": err}


def _line(r: dict) -> str:
    return (f"vs-blender {r['method']:14s} {r['mesh']:13s} {r['resolution']:5d}  process "
            f"{r['seconds_process']:7.2f} s  rmse {r['error']['rmse']:9.3g}  "
            f"max {r['error']['max']:9.3g}")


def summarize(rows: list[dict], metric: str = "rmse") -> dict[str, tuple[float, float, float]]:
    """Per method ("bake M" / "cycles KxS"): summed process seconds over the
    planes and resolutions, pooled error, largest max (bench_cases.pooled_point)."""
    from .cases import pooled_point

    out = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        rs = [r for r in rows if r["method"] == method]
        label = method if rs[0]["tool"] == "blender" else f"bake {method}"
        out[label] = pooled_point(rs, metric, lambda r: r["seconds_process"])
    return out


def table(rows: list[dict]) -> str:
    """Markdown: every row, whole-process seconds and errors."""
    lines = ["| plane | res | tool | method | process s | RMSE | p99.9 | max | unbaked |",
             "|---|---:|---|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        e = r["error"]
        lines.append(f"| {r['mesh']} | {r['resolution']} | {r['tool']} | {r['method']} | "
                     f"{r['seconds_process']:.2f} | {e['rmse']:.3g} | {e['p99_9']:.3g} | "
                     f"{e['max']:.3g} | {r.get('texels_unbaked', 0)} |")
    return "\n".join(lines)
