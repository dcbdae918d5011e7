"""`bake bench --cold`: cold bakes of meshes without UVs, whole process against
whole process, with the charts' quality beside the seconds.

A cold bake of a mesh without UVs is mostly its unwrap, and what a user
would pick instead is Blender: OBJ import, Smart UV Project at its defaults,
a Cycles EMIT bake of the same brick at one sample, a PNG
(baker/bench/blender_worker.py ``cold``).  Ours is
``bake MESH --out x.png --resolution R --lighting none --aa analytic --no-cache``.
Both read the same OBJ (no UVs), both are timed as whole processes (start,
imports, load, unwrap, bake, files written), after one untimed process of
each, the median of ``--runs`` (the tools alternating), and each's peak RSS
is the largest of the process and the workers it waited for (``os.wait4``).

The meshes: the shared skull (``../shared/meshes/skull.obj``, left out when
absent), a displaced icosphere of 1,310,720 triangles and a torus of
102,400, both generated.  Each atlas is measured the same way
(baker/unwrap/quality.py): area-weighted mean anisotropy, covered texel
centres at R^2, density spread (90th / 10th area-weighted percentile of
texels per unit area) and the texel centres claimed by two triangles.
Smart UV's coverage is also measured at our gutter (island margin
(2 * margin + 1) / R, FRACTION): "coverage at the same margin".
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from ..errors import BakeInputError
from . import compile_package

COLD_MESHES = ("skull", "icosphere-1.3m", "torus-102k")
COLD_RESOLUTIONS = (1024, 2048, 4096)
MARGIN = 8  # the bake's default --margin
SHARED = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__))))), "shared", "meshes")


def displaced_icosphere(subdivisions: int = 8):
    """(positions (V, 3) float64, faces (F, 3) int64): an icosphere displaced
    along its normals by 0.05 sin 7x sin 9y sin 5z + 0.02 sin(23x + 11z), a
    scan-like surface of 1,310,720 triangles at subdivision 8."""
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.asarray(s.vertices, np.float64)
    x, y, z = v.T
    d = 0.05 * np.sin(7 * x) * np.sin(9 * y) * np.sin(5 * z) + 0.02 * np.sin(23 * x + 11 * z)
    return v + d[:, None] * v / np.linalg.norm(v, axis=1, keepdims=True), np.asarray(s.faces)


def is_mesh_path(name: str) -> bool:
    """Whether a cold mesh name is a mesh file of the user's (any format
    `bake` reads) rather than one of COLD_MESHES."""
    return name not in COLD_MESHES and os.path.isfile(name)


def mesh_file(name: str, tmp: str) -> str | None:
    """The OBJ (no UVs) both tools read for cold mesh `name`; None when the
    shared skull is absent.  A mesh file of the user's is written as `bake`
    loads it (positions and triangles only, no UVs or normals), so both
    tools unwrap the same triangles."""
    if is_mesh_path(name):
        from ..io.mesh import load_mesh

        md = load_mesh(name)
        path = os.path.join(tmp, f"{len(os.listdir(tmp))}-"
                                 f"{os.path.splitext(os.path.basename(name))[0]}.obj")
        with open(path, "w", encoding="ascii") as fh:
            fh.writelines(f"v {x!r} {y!r} {z!r}\n" for x, y, z in md.positions.tolist())
            fh.writelines(f"f {a} {b} {c}\n" for a, b, c in (md.faces + 1).tolist())
        return path
    if name == "skull":
        path = os.path.join(SHARED, "skull.obj")
        return path if os.path.exists(path) else None
    import trimesh

    if name == "torus-102k":
        from ..samples import torus

        positions, _, faces = torus(320, 160)
    else:
        positions, faces = displaced_icosphere()
    path = os.path.join(tmp, f"{name}.obj")
    trimesh.Trimesh(positions, faces, process=False).export(
        path, include_normals=False, include_texture=False)
    return path


# Run by a small interpreter of its own: a child's peak RSS (ru_maxrss) starts
# at its parent's RSS when it forks (the copied address space counts until
# exec), so a process started straight from this bench, which holds meshes of
# a GB, would report the bench's memory.  Started from this launcher, whose
# RSS is a few MB, the figure is the command's own (and that of the workers
# it waited for).  argv: REPORT.json CMD...; the report has the command's
# wall seconds, peak RSS in KB and exit code.
_LAUNCHER = """
import json, os, subprocess, sys, time
t0 = time.perf_counter()
proc = subprocess.Popen(sys.argv[2:])
_, status, usage = os.wait4(proc.pid, 0)
json.dump({"wall": time.perf_counter() - t0, "maxrss_kb": usage.ru_maxrss,
           "rc": os.waitstatus_to_exitcode(status)}, open(sys.argv[1], "w"))
"""


def peak_rss(cmd: list[str]) -> tuple[float, float, str]:
    """(wall seconds, peak RSS in GB, stdout) of a whole process: its own
    peak, the children it reaped included (see _LAUNCHER)."""
    with tempfile.TemporaryDirectory(prefix="bench-cold-run-") as tmp:
        report = os.path.join(tmp, "report.json")
        with open(os.path.join(tmp, "out"), "w+") as out, \
                open(os.path.join(tmp, "err"), "w+") as err:
            subprocess.run([sys.executable, "-c", _LAUNCHER, report, *cmd], stdout=out,
                           stderr=err, check=False)
            out.seek(0)
            err.seek(0)
            stdout, stderr = out.read(), err.read()
        try:
            with open(report) as fh:
                r = json.load(fh)
        except (OSError, ValueError):
            r = {"rc": -1}
    if r["rc"] != 0:
        tail = stderr.strip().splitlines()[-1:] or ["no message"]
        raise BakeInputError(f"bench --cold: {os.path.basename(cmd[2])} ... exited "
                             f"{r['rc']}: {tail[0]}")
    return r["wall"], r["maxrss_kb"] / 1e6, stdout


def atlas_quality(uvs: np.ndarray, faces: np.ndarray, positions: np.ndarray,
                  res: int) -> dict:
    """The quality figures of an atlas at res^2 (see the module docstring).
    uvs (V, 2) float64 in [0, 1], faces (F, 3) int64, positions (V, 3) float64."""
    from ..reference.kernels import raster_coverage_count
    from ..unwrap.quality import density_spread, mean_anisotropy

    count = raster_coverage_count(uvs, faces, res, res)
    return {"anisotropy": mean_anisotropy(uvs, faces, positions),
            "coverage": float((count > 0).mean()),
            "density_spread": density_spread(uvs, faces, positions, res, res),
            "overlapped_texels": int((count > 1).sum())}


def ours(mesh: str, res: int, tmp: str) -> dict:
    """One cold `bake` process of `mesh` at res^2 and its atlas' quality."""
    from ..io.mesh import load_mesh

    out = os.path.join(tmp, f"ours-{res}.png")
    cmd = [sys.executable, "-m", "baker.cli", mesh, "--out", out, "--resolution", str(res),
           "--lighting", "none", "--aa", "analytic", "--no-cache", "--quiet", "--json"]
    wall, peak, stdout = peak_rss(cmd)
    report = json.loads(stdout)
    um = load_mesh(os.path.splitext(out)[0] + ".obj")
    return {"tool": "bake", "seconds": wall, "peak_gb": peak,
            "unwrap_seconds": report["timings"].get("unwrap"), "triangles": len(um.faces),
            **atlas_quality(um.uvs, um.faces, um.positions, res)}


def mesh_arrays(mesh: str, tmp: str) -> str:
    """An .npz of `mesh` as `bake` loads it (positions, faces: its triangles
    joined as in the file), for Smart UV's runs at our gutter; made once a mesh."""
    from ..io.mesh import load_mesh

    md = load_mesh(mesh)
    npz = os.path.join(tmp, "mesh.npz")
    np.savez(npz, positions=md.positions, faces=md.faces)
    return npz


def blender(mesh: str, res: int, tmp: str, python: str, arrays: str) -> dict:
    """One cold Blender process (import, Smart UV, bake, PNG) of `mesh` at
    res^2, its atlas' quality, and Smart UV's coverage at our gutter on
    `arrays` (``mesh_arrays``)."""
    from ..params import make_params
    from ..reference.kernels import raster_reference
    from .blender import WORKER

    out = os.path.join(tmp, f"blender-{res}.png")
    uv_out = os.path.join(tmp, f"blender-{res}.npz")

    p = make_params()  # the book's BrickColor and MortarColor, as `bake` bakes by default
    colors = ",".join(repr(float(c)) for c in (*p.brick_color, *p.mortar_color))
    cmd = [python, WORKER, "cold", mesh, out, uv_out, "--resolution", str(res),
           "--colors", colors]
    wall, peak, stdout = peak_rss(cmd)
    report = json.loads(stdout.strip().splitlines()[-1])
    with np.load(uv_out) as f:
        loop_uvs, loop_pos = f["loop_uvs"].reshape(-1, 2), f["loop_positions"].reshape(-1, 3)
    faces = np.arange(loop_uvs.shape[0]).reshape(-1, 3)
    row = {"tool": "blender", "seconds": wall, "peak_gb": peak,
           "unwrap_seconds": report["seconds_smart_uv"], "triangles": len(faces),
           **atlas_quality(loop_uvs, faces, loop_pos, res)}
    # Smart UV at our gutter (the same empty gap between charts), for coverage
    same = os.path.join(tmp, "same-margin.npz")
    subprocess.run([python, WORKER, "smart-uv", arrays, same, "--island-margin",
                    repr((2 * MARGIN + 1) / res)], check=True, capture_output=True)
    with np.load(same) as f:
        uvs = f["loop_uvs"].reshape(-1, 2)
    corners = np.arange(uvs.shape[0]).reshape(-1, 3)
    row["coverage_same_margin"] = float((raster_reference(uvs, corners, res, res) > 0).mean())
    return row


def cold_rows(meshes: list[str], resolutions: list[int], python: str | None,
              log=print, runs: int = 1, keep=None) -> list[dict]:
    """One row per (mesh, resolution, tool): see the module docstring.

    Each tool first runs once untimed (the first mesh at the smallest
    resolution): the first process after a while reads its interpreter,
    libraries and kernels from disk, up to a second more than the next one
    for either tool, which would fall on whichever row comes first.  Each
    row is then the median of `runs` processes, the two tools alternating
    and each round running every resolution of the mesh (in reverse order
    every other round); the seconds of every run are kept
    (``runs_seconds``, in the order they ran).  `keep`, if given, is
    called with the rows so far after each mesh: a bench of an hour on a
    shared machine that is stopped part way keeps what it measured."""
    bad = [m for m in meshes if m not in COLD_MESHES and not is_mesh_path(m)]
    if bad:
        raise BakeInputError(f"unknown cold mesh(es) {', '.join(bad)}: use "
                             f"{', '.join(COLD_MESHES)} or paths of mesh files")
    if runs < 1:
        raise BakeInputError(f"--runs must be at least 1, got {runs}")
    compile_package()  # the processes timed import baker as installed
    rows = []
    warm = False
    with tempfile.TemporaryDirectory(prefix="bench-cold-") as tmp:
        for name in meshes:
            path = mesh_file(name, tmp)
            if path is None:
                log(f"bench --cold: {name} left out ({SHARED} has no skull.obj)")
                continue
            label = os.path.basename(name) if is_mesh_path(name) else name
            arrays = mesh_arrays(path, tmp) if python else None
            if not warm:  # untimed: see above
                ours(path, min(resolutions), tmp)
                if python:
                    blender(path, min(resolutions), tmp, python, arrays)
                warm = True
            tried = {res: {"bake": [], "blender": []} for res in resolutions}
            for k in range(runs):
                # every resolution in each round, the order reversed every
                # other round: a machine whose speed drifts during the runs
                # moves each resolution's median alike, so the comparison
                # across resolutions (monotone) is not the drift's
                for res in resolutions if k % 2 == 0 else resolutions[::-1]:
                    tried[res]["bake"].append(ours(path, res, tmp))
                    if python:
                        tried[res]["blender"].append(blender(path, res, tmp, python, arrays))
            for res in resolutions:
                for tool_runs in tried[res].values():
                    if not tool_runs:
                        continue
                    seconds = [r["seconds"] for r in tool_runs]
                    row = {"mesh": label, "resolution": res, **tool_runs[-1],
                           "seconds": float(np.median(seconds)),
                           "peak_gb": max(r["peak_gb"] for r in tool_runs),
                           "unwrap_seconds": _median(r["unwrap_seconds"] for r in tool_runs),
                           "runs_seconds": seconds}
                    rows.append(row)
                    log(line(row))
            if keep is not None:
                keep(rows)
    return rows


def _median(values) -> float | None:
    got = [v for v in values if v is not None]
    return float(np.median(got)) if got else None


def line(r: dict) -> str:
    return (f"cold {r['tool']:8s} {r['mesh']:15s} {r['resolution']:5d}  {r['seconds']:7.2f} s "
            f"(unwrap {r['unwrap_seconds'] or 0:6.2f} s)  peak {r['peak_gb']:5.2f} GB  "
            f"anisotropy {r['anisotropy']:.3f}  coverage {100 * r['coverage']:5.1f} %")


def table(rows: list[dict]) -> str:
    """Markdown: every row, with our time over Blender's where both ran."""
    blender_s = {(r["mesh"], r["resolution"]): r["seconds"] for r in rows
                 if r["tool"] == "blender"}
    lines = ["| mesh | triangles | R | tool | process s | unwrap s | ours / Blender | peak GB "
             "| anisotropy | coverage % | same-margin % | density spread | overlapped |",
             "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        key = (r["mesh"], r["resolution"])
        ratio = (f"{r['seconds'] / blender_s[key]:.2f}" if r["tool"] == "bake"
                 and key in blender_s else "")
        same = r.get("coverage_same_margin")
        lines.append(
            f"| {r['mesh']} | {r['triangles']:,} | {r['resolution']} | {r['tool']} | "
            f"{r['seconds']:.2f} | {r['unwrap_seconds'] or 0:.2f} | {ratio} | "
            f"{r['peak_gb']:.2f} | {r['anisotropy']:.3f} | {100 * r['coverage']:.1f} | "
            f"{'' if same is None else f'{100 * same:.1f}'} | {r['density_spread']:.2f} | "
            f"{r['overlapped_texels']} |")
    return "\n".join(lines)


def monotone(rows: list[dict]) -> dict[str, bool]:
    """Per mesh: whether our seconds never grow as the texture shrinks."""
    out = {}
    for mesh in dict.fromkeys(r["mesh"] for r in rows):
        secs = [r["seconds"] for r in sorted((r for r in rows if r["mesh"] == mesh
                                              and r["tool"] == "bake"),
                                             key=lambda r: r["resolution"])]
        out[mesh] = all(a <= b for a, b in zip(secs, secs[1:], strict=False))
    return out


def write(rows: list[dict], folder: str) -> list[str]:
    """cold.json and cold.md in `folder`, atomically."""
    from ..io.files import atomic_write

    os.makedirs(folder, exist_ok=True)
    doc = {"rows": rows, "monotone_in_resolution": monotone(rows)}
    paths = [atomic_write(os.path.join(folder, "cold.json"), json.dumps(doc, indent=1)),
             atomic_write(os.path.join(folder, "cold.md"), table(rows) + "\n")]
    return paths
