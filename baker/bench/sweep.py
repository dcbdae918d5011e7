"""`bake bench`: run time against error, per AA method.

Sweeps AA modes x lighting x resolution over the bundled meshes (plane,
sphere, torus) and a plane whose UVs are rotated against the pattern, and
writes DIR/bench.json ({"rows": [...]}), DIR/bench.csv and DIR/bench.png.

Each row is one (method, pattern, lighting, mesh, resolution): the median over
``--runs`` bakes (after one warm-up bake that also builds the kernel, whose
build time is reported apart) of every stage's seconds and of the whole
bake, and the error of the baked colour against the ground truth
(baker/reference/truth.py) over the covered texels, in 8-bit code values: max (over
texels and channels), p99.9 (99.9th percentile of each texel's largest
channel error) and RMSE (over texels and channels).

The UVs are computed once per mesh and resolution (xatlas, or the rotated
plane's own) and handed to every bake as the mesh's own UVs, so all methods
shade the same texels and the unwrap is not what is timed.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import sys
import time

from ..errors import BakeInputError
from ..io.files import atomic_write
from ..io.mesh import MeshData
from ..params import make_params
from ..patterns import PATTERNS as registered_patterns
from ..patterns import is_file_pattern, is_package_pattern, pattern_of
from .cases import error_stats, load_bench_mesh, mesh_dir, pooled_point

METHODS_QUICK = ("none", "smooth", "analytic", "ssaa:2", "ssaa:4", "adaptive:2", "adaptive:4")
METHODS_FULL = METHODS_QUICK + ("ssaa:8", "adaptive:8")
LIGHTING_QUICK = ("none", "vertex")
LIGHTING_FULL = ("none", "vertex", "texel")
RES_QUICK = (256,)
RES_FULL = (256, 512, 1024)
MESHES = ("plane", "sphere", "torus", "plane-rotated")
STAGES = ("load", "unwrap", "raster", "shade", "gutter", "write")
# the package's own patterns by default (a registered plug-in is named with
# --patterns), so the help says the same in every process
PATTERNS = tuple(n for n, m in registered_patterns.items() if is_package_pattern(m))


def run_sweep(methods, lightings, resolutions, meshes, runs: int, mesh_path: str,
              light_samples: int, log=print, patterns=PATTERNS) -> list[dict]:
    """Bake every combination; returns the rows (see the module docstring)."""
    rows = []
    for res in resolutions:
        for name in meshes:
            md = load_bench_mesh(name, res, mesh_path)
            for pattern in patterns:
                for lighting in lightings:
                    rows += _method_rows(md, name, res, pattern, lighting, methods, runs,
                                         light_samples, log)
    return rows


def _method_rows(md: MeshData, name: str, res: int, pattern: str, lighting: str, methods,
                 runs: int, light_samples: int, log) -> list[dict]:
    """The rows of every method for one mesh, resolution, pattern and lighting
    (one ground truth for them all)."""
    from ..bake import bake
    from ..reference.truth import truth_color

    rows, truth = [], None
    for method in methods:
        kw = dict(resolution=res, lighting=lighting, aa=method, uv="keep", pattern=pattern)
        try:
            make_params(**kw)
        except BakeInputError as exc:  # a pattern file without this filter
            log(f"{method:12s} {os.path.basename(pattern):8s} skipped: {exc}")
            continue
        first = bake(md, **kw)  # warm-up: builds (or loads) the kernel
        if truth is None:
            t0 = time.perf_counter()
            truth = truth_color(first.uvmesh, first.ids, first.params,
                                light_samples=light_samples)
            log(f"  truth {name} {res} {os.path.basename(pattern)} {lighting}: "
                f"{time.perf_counter() - t0:.1f} s")
            mask = first.ids > 0
        timings = [bake(md, **kw).timings for _ in range(runs)]
        seconds = {k: statistics.median(t[k] for t in timings) for k in STAGES}
        row = {
            "method": method, "pattern": pattern, "aa": first.params.aa,
            "aa_samples": first.params.aa_samples, "lighting": lighting,
            "precision": first.params.precision, "mesh": name, "resolution": res,
            "texels": int(mask.sum()), "runs": runs, "seconds": seconds,
            "seconds_total": statistics.median(t["total"] for t in timings),
            "kernel_build_seconds": first.build_seconds,
            "error": error_stats(first.color, truth, mask),
            "truth_light_samples": light_samples if lighting != "none" else 0,
            "device": first.device,
        }
        rows.append(row)
        log(f"{method:12s} {os.path.basename(pattern):8s} {lighting:6s} {name:13s} {res:5d}  "
            f"shade {seconds['shade'] * 1e3:8.2f} ms  total "
            f"{row['seconds_total'] * 1e3:8.1f} ms  rmse "
            f"{row['error']['rmse']:7.3f}  max {row['error']['max']:7.2f}")
    return rows


def panel(row: dict) -> str:
    """The summary panel of a row: its lighting for the book's brick (as
    before patterns), "pattern, lighting" for the others."""
    pattern = os.path.basename(row.get("pattern", "brick"))
    return row["lighting"] if pattern == "brick" else f"{pattern}, {row['lighting']}"


METRICS = ("rmse", "p99_9")


def summarize(rows: list[dict], metric: str = "rmse") -> dict:
    """Per panel (lighting; "pattern, lighting" for patterns other than the
    brick), per method: summed median shade seconds over the sweep and the
    pooled error -> {panel: {method: (seconds, error, max)}}.  Pooled RMSE is
    texel-weighted over the rows; pooled p99.9 is the texel-weighted mean of
    the rows' p99.9; max is the largest max."""
    out: dict[str, dict[str, tuple[float, float, float]]] = {}
    for lighting in dict.fromkeys(panel(r) for r in rows):
        sel = [r for r in rows if panel(r) == lighting]
        out[lighting] = {}
        for method in dict.fromkeys(r["method"] for r in sel):
            rs = [r for r in sel if r["method"] == method]
            out[lighting][method] = pooled_point(rs, metric, lambda r: r["seconds"]["shade"])
    return out


def pareto(points: dict[str, tuple[float, float, float]]) -> list[str]:
    """Methods not dominated in (seconds, error), sorted by time."""
    front = []
    for m, (t, e, _) in points.items():
        dominated = any(
            (t2 <= t and e2 <= e) and (t2 < t or e2 < e)
            for m2, (t2, e2, _) in points.items() if m2 != m
        )
        if not dominated:
            front.append(m)
    return sorted(front, key=lambda m: points[m][0])


def sampling_points(points: dict) -> dict:
    """The supersampling methods (ssaa:N, adaptive:N) of a summary panel."""
    return {m: v for m, v in points.items() if m.startswith(("ssaa", "adaptive"))}


def plot(rows: list[dict], path: str, vs: list[dict] | None = None) -> None:
    """Log-log shade time vs error, one marker per method; a panel per
    lighting (columns) and per error metric (RMSE, p99.9: rows); the Pareto
    front of each panel dashed, the front among the supersampling methods
    alone (ssaa vs adaptive) dotted.  With `vs` (bench_blender.vs_rows), a
    last column: whole processes of `bake` and Blender on the planes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = list(dict.fromkeys(r["method"] for r in rows))
    lightings = list(dict.fromkeys(panel(r) for r in rows))
    markers = "osD^v<>phX*P8"
    style = {m: markers[i % len(markers)] for i, m in enumerate(methods)}
    colors = {m: plt.cm.tab20(i % 20) for i, m in enumerate(methods)}
    columns = len(lightings) + (1 if vs else 0)
    fig, axes = plt.subplots(len(METRICS), columns, squeeze=False,
                             figsize=(5.6 * columns, 4.6 * len(METRICS)))
    floor = 1e-3  # smaller errors (exact results) are drawn on this floor
    for row_i, metric in enumerate(METRICS):
        summary = summarize(rows, metric)
        if vs:
            _vs_panel(axes[row_i][-1], vs, metric, floor)
        for ax, lighting in zip(axes[row_i][: len(lightings)], lightings, strict=True):
            pts = summary[lighting]
            for m, (t, e, _) in pts.items():
                ax.scatter([t], [max(e, floor)], marker=style[m], s=70, color=colors[m],
                           label=m, zorder=3, edgecolors="k", linewidths=0.5)
                ax.annotate(m, (t, max(e, floor)), textcoords="offset points",
                            xytext=(6, 4), fontsize=8)
            front = pareto(pts)
            ax.plot([pts[m][0] for m in front], [max(pts[m][1], floor) for m in front],
                    "--", color="0.35", lw=1.2, zorder=2, label="Pareto front")
            sampling = pareto(sampling_points(pts))
            ax.plot([pts[m][0] for m in sampling], [max(pts[m][1], floor) for m in sampling],
                    ":", color="tab:purple", lw=1.2, zorder=2,
                    label="front among ssaa/adaptive")
            _log_axes(ax, metric, floor, "shade stage seconds (sum of medians over the sweep)",
                      f"{'' if ',' in lighting else 'brick, '}{lighting}", 10)
    axes[0][0].legend(fontsize=7, loc="lower right")
    res = sorted({r["resolution"] for r in rows})
    meshes = list(dict.fromkeys(r["mesh"] for r in rows))
    fig.suptitle(f"bake bench: {', '.join(meshes)} at {', '.join(map(str, res))}^2"
                 f" ({rows[0]['device'] if rows else ''})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _vs_panel(ax, vs: list[dict], metric: str, floor: float) -> None:
    """The whole-process panel of `bake` against Blender (bench_blender)."""
    from .blender import summarize as summarize_vs

    pts = summarize_vs(vs, metric)
    for m, (t, e, _) in pts.items():
        blender = not m.startswith("bake ")
        ax.scatter([t], [max(e, floor)], marker="s" if blender else "o", s=70,
                   color="tab:orange" if blender else "tab:blue", zorder=3,
                   edgecolors="k", linewidths=0.5)
        ax.annotate(m, (t, max(e, floor)), textcoords="offset points", xytext=(6, 4),
                    fontsize=8)
    front = pareto(pts)
    ax.plot([pts[m][0] for m in front], [max(pts[m][1], floor) for m in front], "--",
            color="0.35", lw=1.2, zorder=2)
    _log_axes(ax, metric, floor, "whole-process seconds (sum over planes and resolutions)",
              "planes, whole processes: bake (o) vs Blender (squares)", 9)


def _log_axes(ax, metric: str, floor: float, xlabel: str, title: str, fontsize: int) -> None:
    """Log-log time against error axes of a panel, titled "<title>: <metric>"."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(xlabel)
    label = "RMSE" if metric == "rmse" else "99.9th percentile error"
    ax.set_ylabel(f"{label} vs ground truth (8-bit codes; floor {floor:g})")
    ax.set_title(f"{title}: {label}", fontsize=fontsize)
    ax.grid(True, which="both", alpha=0.3)


CSV_FIELDS = ("method", "pattern", "aa", "aa_samples", "lighting", "precision", "mesh",
              "resolution", "texels", "runs") + tuple(f"seconds_{s}" for s in STAGES) + (
    "seconds_total", "kernel_build_seconds", "error_max", "error_p99_9", "error_rmse",
    "truth_light_samples", "device")


def write_outputs(rows: list[dict], out: str, vs: list[dict] | None = None) -> list[str]:
    """DIR/bench.json, DIR/bench.csv, DIR/bench.png; returns their paths.
    `vs` (bench_blender.vs_rows) goes into bench.json as "vs_blender" and
    into the plot."""
    os.makedirs(out, exist_ok=True)
    paths = [os.path.join(out, f) for f in ("bench.json", "bench.csv", "bench.png")]
    doc = {
        "rows": rows,
        "pareto": {metric: {lt: pareto(pts) for lt, pts in summarize(rows, metric).items()}
                   for metric in METRICS},
        "pareto_sampling": {metric: {lt: pareto(sampling_points(pts))
                                     for lt, pts in summarize(rows, metric).items()}
                            for metric in METRICS},
        "units": {"seconds": "median wall seconds", "error": "8-bit code values (x255)"},
    }
    if vs:
        doc["vs_blender"] = {"rows": vs, "units": {"seconds_process": "median wall seconds "
                                                   "of whole processes"}}
    atomic_write(paths[0], json.dumps(doc, indent=1))

    def write_csv(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
            w.writeheader()
            for r in rows:
                flat = {k: r[k] for k in CSV_FIELDS if k in r}
                flat.update({f"seconds_{s}": r["seconds"][s] for s in STAGES})
                flat.update({f"error_{k}": v for k, v in r["error"].items()})
                w.writerow(flat)

    atomic_write(paths[1], write_csv)
    plot(rows, paths[2], vs)
    return paths


def pareto_table(rows: list[dict], metric: str = "rmse") -> str:
    """Markdown table of each lighting's Pareto front (time vs `metric`)."""
    name = "RMSE" if metric == "rmse" else "p99.9"
    lines = [f"| lighting (pattern) | method | shade s (sum) | {name} | max |",
             "|---|---|---:|---:|---:|"]
    for lighting, pts in summarize(rows, metric).items():
        for m in pareto(pts):
            t, e, mx = pts[m]
            lines.append(f"| {lighting} | {m} | {t:.3f} | {e:.3f} | {mx:.2f} |")
    return "\n".join(lines)


def _list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def build_parser() -> argparse.ArgumentParser:
    """`bake bench`'s own arguments."""
    p = argparse.ArgumentParser(
        prog="bake bench", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
        "  bake bench --quick --out bench-quick\n"
        "  bake bench --out vs --methods none,analytic --lighting none --resolutions 256,1024 \\\n"
        "      --meshes plane,plane-rotated --patterns brick --vs-blender \\\n"
        "      --blender-python ~/bpy/bin/python     # a venv with `pip install bpy`\n"
        "  bake bench --cold --out cold --blender-python ~/bpy/bin/python")
    p.add_argument("--out", required=True, help="output folder for bench.json/.csv/.png")
    p.add_argument("--quick", action="store_true",
                   help="a small sweep (256²: minutes on 2 cores, most of them the lit truth's)")
    p.add_argument("--methods", help="comma list of --aa values (default: per mode)")
    p.add_argument("--lighting", help="comma list of lighting modes")
    p.add_argument("--resolutions", help="comma list of resolutions (square)")
    p.add_argument("--meshes", help=f"comma list from {', '.join(MESHES)}")
    p.add_argument("--patterns", help=f"comma list of --pattern values (default "
                   f"{','.join(PATTERNS)}); a pattern file PATH.cl is measured against its "
                   "NumPy twin, <stem>.py beside it (docs/patterns.md)")
    p.add_argument("--mesh-dir", default=mesh_dir(), help="folder with plane/sphere/torus.obj")
    p.add_argument("--runs", type=int, help="timed runs per row, after a warm-up (median; 3)")
    p.add_argument("--light-samples", type=int,
                   help="lit ground truth: S x S light samples per texel (default 16)")
    p.add_argument("--vs-blender", action="store_true",
                   help="also bake the planes with Blender's Cycles (needs bpy), whole "
                   "processes of both tools, in the same run")
    p.add_argument("--blender-python", metavar="PATH",
                   help="an interpreter where `import bpy` works (default "
                   "$BAKER_BLENDER_PYTHON, else this one)")
    p.add_argument("--blender-configs", metavar="KxS,...",
                   help="Blender bakes: K times larger with S samples, K x K averaged "
                   "(default 1x1,1x16,2x16,4x16)")
    p.add_argument("--vs-runs", type=int, default=1,
                   help="timed whole processes per --vs-blender row, after a warm-up (median)")
    p.add_argument("--cold", action="store_true",
                   help="cold bakes of meshes without UVs instead of the sweep, whole "
                   "processes beside Blender's (when bpy imports), with chart quality: "
                   "--meshes from skull,icosphere-1.3m,torus-102k or paths of mesh files, "
                   "--resolutions default 1024,2048,4096")
    p.add_argument("--quiet", action="store_true")
    return p


def _vs_setup(args) -> tuple[str, list[tuple[int, int]]] | None:
    """(Blender's interpreter, its configs) for --vs-blender, checked before
    the sweep runs; None without the flag."""
    if not args.vs_blender:
        if args.blender_python or args.blender_configs:
            raise BakeInputError("--blender-python and --blender-configs go with --vs-blender")
        return None
    from .blender import blender_python, parse_configs

    if args.vs_runs < 1:
        raise BakeInputError("--vs-runs must be at least 1")
    configs = parse_configs(args.blender_configs)
    return blender_python(args.blender_python), configs


def _resolutions(args, default) -> list[int]:
    """--resolutions as whole numbers, else `default`."""
    try:
        return [int(r) for r in _list(args.resolutions)] if args.resolutions else list(default)
    except ValueError:
        raise BakeInputError("--resolutions must be whole numbers, e.g. 256,1024") from None


def _logger(args):
    """print to stderr, unless --quiet."""
    def log(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr)

    return log


def cold_main(args) -> int:
    """`bake bench --cold` (baker/bench/cold.py): the table, its files."""
    from . import cold

    if args.quick or args.methods or args.lighting or args.patterns or args.vs_blender:
        raise BakeInputError("--cold bakes --aa analytic --lighting none of its own meshes: "
                             "--quick, --methods, --lighting, --patterns and --vs-blender "
                             "do not go with it")
    meshes = _list(args.meshes) if args.meshes else list(cold.COLD_MESHES)
    resolutions = _resolutions(args, cold.COLD_RESOLUTIONS)
    log = _logger(args)
    from .blender import blender_python

    try:
        python = blender_python(args.blender_python)
    except BakeInputError as exc:
        if args.blender_python:
            raise
        python = None
        log(f"bench --cold: no Blender column ({exc})")
    t0 = time.perf_counter()
    rows = cold.cold_rows(meshes, resolutions, python, log, runs=args.runs or 3,
                          keep=lambda rows: cold.write(rows, args.out))
    paths = cold.write(rows, args.out)
    log(cold.table(rows))
    log(f"wrote {', '.join(paths)} in {time.perf_counter() - t0:.1f} s")
    return 0


def main(argv: list[str]) -> int:
    p = build_parser()
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:
        if exc.code:
            raise BakeInputError("bad bake bench arguments (see bake bench --help)") from None
        raise
    if args.cold:
        return cold_main(args)
    quick = args.quick
    methods = _list(args.methods) if args.methods else list(METHODS_QUICK if quick
                                                             else METHODS_FULL)
    lightings = _list(args.lighting) if args.lighting else list(LIGHTING_QUICK if quick
                                                                else LIGHTING_FULL)
    resolutions = _resolutions(args, RES_QUICK if quick else RES_FULL)
    meshes = _list(args.meshes) if args.meshes else list(MESHES)
    bad = [m for m in meshes if m not in MESHES]
    if bad:
        raise BakeInputError(f"unknown bench mesh(es) {', '.join(bad)}: use {', '.join(MESHES)}")
    from ..params import make_params

    for m in methods:  # validate up front
        make_params(aa=m)
    for lt in lightings:
        make_params(lighting=lt)
    patterns = _list(args.patterns) if args.patterns else list(PATTERNS)
    for pt in patterns:
        p = make_params(pattern=pt)
        if is_file_pattern(p):  # its ground truth is its NumPy twin's (<stem>.py beside it)
            pattern_of(p).load_twin()
    runs = args.runs if args.runs else 3
    if runs < 1:
        raise BakeInputError("--runs must be at least 1")
    light_samples = args.light_samples or 16
    log = _logger(args)
    vs_setup = _vs_setup(args)
    t0 = time.perf_counter()
    rows = run_sweep(methods, lightings, resolutions, meshes, runs, args.mesh_dir,
                     light_samples, log, patterns)
    vs = None
    if vs_setup:
        from .blender import table as vs_table
        from .blender import vs_rows

        vs = vs_rows(meshes, resolutions, methods, vs_setup[1], args.vs_runs, args.mesh_dir,
                     vs_setup[0], log)
    paths = write_outputs(rows, args.out, vs)
    for metric in METRICS:
        log(pareto_table(rows, metric))
    if vs:
        log(vs_table(vs))
    log(f"wrote {', '.join(paths)} in {time.perf_counter() - t0:.1f} s")
    return 0
