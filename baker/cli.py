"""Command line: a thin layer over baker.bake(), baker.batch and baker.bench.sweep;
main(argv) -> exit code.

Subcommands: ``bake [bake] MESH ...`` (the default: any first argument that
is not another subcommand is the mesh), ``bake batch MANIFEST ...`` and
``bake bench ...`` (which parses its own arguments).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from .errors import BakeInputError, BakeWriteError, SchedulerUnreachable
from .params import (
    add_bake_arguments,
    cli_words,
    join_vector_values,
    keywords_from_args,
    make_params,
)
from .version import __version__

# Each subcommand imports the modules it runs inside its function (bake,
# batch, bench, preview): a warm 256² bake's whole process stays ~0.4 s.

# first arguments that name a subcommand; anything else is `bake MESH ...`
# (so a mesh file named "bake" still bakes, as it always has)
COMMANDS = ("batch", "bench", "preview", "cache")

EXAMPLES = """\
examples:
  bake meshes/torus.obj --out out/brick.exr
  bake meshes/sphere.obj --out out/sphere.png --resolution 2048 --lighting texel
  bake mesh.glb --out out/wall.exr --brick-size 0.2,0.1 --outputs mask,light,normal
  bake mesh.obj --out out/albedo.png --lighting none --mesh-out out/albedo.glb
  bake meshes/torus.obj --out out/torus.png --preview out/torus_preview.png --preview-compare
  bake preview out/torus.obj out/torus.png --out out/look.png --preview-size 640x480
  bake batch jobs.toml --jobs 2
  bake cache --info
  bake bench --quick --out bench-out

exit status: 0 success, 1 internal error, 2 bad input or arguments (one line on
stderr), 3 some batch jobs failed, 4 Dask scheduler unreachable, 5 the system
refused a write (no space left, file too large, quota, I/O error: one line naming
the file), 130 interrupted, 141 stdout closed early (e.g. | head)
"""

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_JOBS_FAILED, EXIT_SCHEDULER = 0, 1, 2, 3, 4
EXIT_WRITE = 5
EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 130, 141


DESCRIPTION = ("Bake the lit brick shader (OpenGL Shading Language, ch. 6) into a "
               "texture over a mesh's UV atlas, with OpenCL.")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse prints usage + error)
        # the help of the (sub)command that refused: bake batch --help, ...
        raise BakeInputError(f"{message} (see {self.prog} --help)")


def build_parser() -> argparse.ArgumentParser:
    """The whole command line: subcommands bake, batch and bench."""
    top = _Parser(prog="bake", description=DESCRIPTION, epilog=EXAMPLES,
                  formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = top.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_bake_parser(sub)
    add_batch_parser(sub)
    add_preview_parser(sub)
    add_cache_parser(sub)
    # bench parses its own arguments: everything after "bench" goes to it
    sub.add_parser("bench", add_help=False, help="time against error, per AA method")
    return top


def add_bake_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """`bake [bake] MESH --out TEXTURE ...` (prog "bake": its help is the tool's)."""
    p = sub.add_parser(
        "bake",
        prog="bake",
        help="bake one mesh (the default subcommand)",
        description=DESCRIPTION,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"bake (brick-baker) {__version__}")
    p.add_argument("mesh", help="mesh file: .obj .ply .stl .off .glb .gltf, or USD "
                   ".usd .usda .usdc .usdz (needs usd-core)")
    p.add_argument("--out", required=True, help="texture: .exr .png .tif .tx")
    add_bake_arguments(p)
    add_param_arguments(p)
    p.add_argument("--mesh-out", help="UV mesh .obj .glb .usda .usdc .usdz "
                   "(default <out stem>.obj)")
    p.add_argument("--no-mesh-out", action="store_true", help="write no UV mesh")
    p.add_argument("--preview", metavar="PATH.png",
                   help="also draw the baked mesh wearing its texture from the eye "
                   "(the book's camera: the modelview, gluPerspective(40, aspect, 0.1, 1000); "
                   "docs/conventions.md)")
    add_preview_arguments(p)
    add_cache_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON report on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress or warnings")
    add_verbose_argument(p)
    return p


def add_param_arguments(p: argparse.ArgumentParser) -> None:
    """--param NAME=VALUE (repeated) and --help-pattern: a pattern file's own."""
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="a parameter of --pattern FILE.cl, e.g. --param width=0.2 or "
                   "--param colour_a=1,0,0 (repeat for several; docs/patterns.md)")
    p.add_argument("--help-pattern", action="store_true",
                   help="list the parameters of --pattern FILE.cl (names, types, defaults, "
                   "ranges) and the --aa modes it has, then exit")


def bake_keywords(args: argparse.Namespace) -> dict:
    """make_params keywords of a bake's command line: the table's flags and --param."""
    kw = keywords_from_args(args)
    if getattr(args, "param", None):
        kw["param"] = list(args.param)
    return kw


def help_pattern(argv: list[str]) -> int:
    """`bake --pattern FILE.cl --help-pattern`: its header, read without
    compiling it; exit 0 (2 for a pattern that is not a file)."""
    value = None
    for i, tok in enumerate(argv):
        if tok == "--pattern" and i + 1 < len(argv):
            value = argv[i + 1]
        elif tok.startswith("--pattern="):
            value = tok.split("=", 1)[1]
    from .patterns._file import is_file_value, load

    if value is None or not is_file_value(value):
        raise BakeInputError("--help-pattern lists a pattern file's parameters: give "
                             "--pattern PATH.cl (the built-in patterns' are in bake --help)")
    print(load(os.path.abspath(value)).help_text())
    return 0


def add_verbose_argument(p: argparse.ArgumentParser) -> None:
    """--verbose (bake, bake preview, bake batch: where kernels are built)."""
    p.add_argument("--verbose", action="store_true",
                   help="show the OpenCL compiler's log of each kernel built from source "
                   "on stderr, even with --quiet (--json keeps it as build_log)")


def add_preview_arguments(p: argparse.ArgumentParser) -> None:
    """--preview-size / --preview-book / --preview-compare (bake and bake preview)."""
    p.add_argument("--preview-size", metavar="WxH",
                   help="preview size in pixels, N or WxH (default 512x512)")
    p.add_argument("--preview-book", action="store_true",
                   help="draw the book's view instead: Listings 6.1/6.2 per pixel "
                   "(Figure 6.4 for this mesh)")
    p.add_argument("--preview-compare", action="store_true",
                   help="draw texture view | book view | difference x8 side by side and "
                   "print the share of object pixels within 2/255")


def add_preview_parser(sub: argparse._SubParsersAction) -> None:
    """`bake preview MESH TEXTURE --out PATH.png ...`."""
    p = sub.add_parser("preview", prog="bake preview", help="draw a baked UV mesh with its "
                       "texture from the eye", description="Draw a UV mesh that a bake wrote "
                       "with its colour texture, from the eye (the bake's camera).")
    p.add_argument("mesh", help="the UV mesh a bake wrote (.obj .glb ...)")
    p.add_argument("texture", nargs="?",
                   help="its colour texture (.png .exr .tif .tx), or a UDIM bake's tile "
                   "pattern, e.g. 't.<UDIM>.png' (default: the one the mesh names: an "
                   "OBJ's MTL map_Kd, a USD layer's texture file, a GLB's embedded image)")
    p.add_argument("--out", required=True, help="preview .png")
    add_preview_arguments(p)
    add_bake_arguments(p)  # the camera, light and pattern of the book's view
    add_param_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON report on stdout")
    p.add_argument("--quiet", action="store_true", help="no messages")
    add_verbose_argument(p)


def add_batch_parser(sub: argparse._SubParsersAction) -> None:
    """`bake batch MANIFEST.toml ...`."""
    p = sub.add_parser("batch", prog="bake batch", help="bake every job of a TOML manifest",
                       description="Bake every [[job]] of a TOML manifest; "
                       "skip jobs whose outputs are up to date.")
    p.add_argument("manifest", help="MANIFEST.toml")
    p.add_argument("--jobs", default="1", help="local worker processes (default 1)")
    p.add_argument("--scheduler", help="Dask scheduler ADDRESS (tcp://host:8786): run the "
                   "jobs on that cluster instead of local workers")
    p.add_argument("--force", action="store_true", help="re-bake up-to-date jobs too")
    p.add_argument("--dry-run", action="store_true", help="check the manifest and every "
                   "job's inputs; say per job bake / skip / fail; write nothing")
    p.add_argument("--events", metavar="PATH", help="append JSON-lines events as they "
                   "happen (- for stdout)")
    p.add_argument("--log-dir", metavar="DIR", help="keep one log file per job in DIR")
    p.add_argument("--output-manifest", metavar="PATH", help="write a JSON list of every "
                   "file every job produced (sizes, sha256)")
    p.add_argument("--contact-sheet", metavar="SHEET.png",
                   help="draw every finished job's preview, named, in one grid")
    p.add_argument("--preview-size", metavar="WxH",
                   help="contact sheet tile size, N or WxH (default 256x256)")
    add_cache_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON report on stdout "
                   "(always, errors included)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or messages")
    add_verbose_argument(p)


def add_cache_arguments(p: argparse.ArgumentParser, use: bool = True) -> None:
    """--cache-dir / --cache-max / --no-cache (shared with `bake batch`;
    `bake cache` has no --no-cache: use=False)."""
    p.add_argument(
        "--cache-dir",
        help="geometry cache folder (default $BAKER_CACHE_DIR, else "
        "$XDG_CACHE_HOME/brick-baker or ~/.cache/brick-baker)",
    )
    p.add_argument(
        "--cache-max", metavar="SIZE",
        help="the geometry cache's size cap, e.g. 500M or 2G: the least recently used "
        "entries are evicted beyond it (default $BAKER_CACHE_MAX, else 2G; unlimited for none)",
    )
    if use:
        p.add_argument(
            "--no-cache", action="store_true", help="neither read nor write the geometry cache"
        )


def add_cache_parser(sub: argparse._SubParsersAction) -> None:
    """`bake cache [--info | --prune]`."""
    p = sub.add_parser("cache", prog="bake cache", help="report or prune the geometry cache",
                       description="Report the geometry cache (the default) or evict its "
                       "least recently used entries down to its size cap.")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--info", action="store_true",
                      help="its folder, entries, size and cap (the default)")
    what.add_argument("--prune", action="store_true",
                      help="evict the least recently used entries until it fits --cache-max")
    add_cache_arguments(p, use=False)
    p.add_argument("--json", action="store_true", help="print one JSON report on stdout")


def run_cache(args: argparse.Namespace) -> int:
    """`bake cache`: exit 0."""
    from .cache.entry import GeometryCache
    from .cache.size import cache_max, format_size, info, prune

    limit = cache_max(args.cache_max)
    folder = GeometryCache(args.cache_dir).folder
    report: dict = {}
    if args.prune:
        removed, freed = prune(folder, limit)
        report["pruned"] = {"entries": removed, "bytes": freed}
    report.update(info(folder, limit))
    if args.json:
        print(json.dumps(report))
        return EXIT_OK
    if args.prune:
        print(f"bake cache: evicted {removed} entries ({format_size(freed)})", file=sys.stderr)
    print(f"bake cache: {report['dir']}: {report['entries']} entries, "
          f"{format_size(report['bytes'])} of {format_size(limit)}", file=sys.stderr)
    return EXIT_OK


def parse_args(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    """(arguments, the rest): the rest is bench's to parse, empty otherwise."""
    if not argv or argv[0] not in COMMANDS:
        argv = ["bake", *argv]
    if argv[0] == "bake":
        argv = join_vector_values(argv)
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if rest and args.command != "bench":
        prog = "bake" if args.command == "bake" else f"bake {args.command}"
        raise BakeInputError(f"unrecognized arguments: {' '.join(rest)} (see {prog} --help)")
    return args, rest


def preview_request(path: str | None, args: argparse.Namespace, flag: str = "--preview"):
    """The PreviewRequest asked for (checked: writable .png, a valid size), or
    None; preview options without a preview are an error.  flag: the option
    that names the path."""
    from .preview.draw import PreviewRequest
    from .preview.screen import DEFAULT_SIZE, parse_size

    if path is None:
        if args.preview_size or args.preview_book or args.preview_compare:
            raise BakeInputError("--preview-size, --preview-book and --preview-compare "
                                 "need --preview PATH.png")
        return None
    size = parse_size(args.preview_size) if args.preview_size else DEFAULT_SIZE
    request = PreviewRequest(path, size, book=args.preview_book, compare=args.preview_compare)
    request.check(flag)
    return request


def print_preview(report: dict, quiet: bool) -> None:
    if quiet:
        return
    if "warning" in report:
        print(f"bake: warning: {report['warning']}", file=sys.stderr)
    print(f"wrote preview {report['path']} in {report['seconds']:.2f} s", file=sys.stderr)
    if "within_2_255" in report:
        print(f"preview: {100 * report['within_2_255']:.2f} % of {report['object_pixels']} "
              "object pixels within 2/255 of the book's view", file=sys.stderr)
    if "differs" in report:
        print(f"preview: the views differ in {report['differs']}", file=sys.stderr)


def run_preview(args: argparse.Namespace) -> int:
    """`bake preview MESH TEXTURE --out PATH.png`: exit 0 on success."""
    params = make_params(**bake_keywords(args))
    request = preview_request(args.out, args, "--out")
    from .device import build_log
    from .preview.draw import preview_files

    mark = len(build_log())
    report = preview_files(args.mesh, args.texture, request, params)
    logs = build_log(mark)
    if args.json:
        print(json.dumps({"preview": report, "build_log": logs}))
    print_preview(report, args.quiet or args.json)
    print_build_log(logs, args.verbose)
    return 0


def print_build_log(entries: list[dict], verbose: bool, what: str = "") -> None:
    """With --verbose, the compiler's output of each build on stderr."""
    if not verbose:
        return
    for entry in entries:
        print(f"bake: build log of {entry['program']}{what}:\n{entry['log']}", file=sys.stderr)


def _names_a_tile(path: str, out: str) -> bool:
    """Whether `path` is one of the UDIM tiles of texture `out`."""
    from .unwrap.udim import PATTERN, tile_path, tile_regex

    return bool(tile_regex(os.path.abspath(tile_path(out, PATTERN))).fullmatch(
        os.path.abspath(path)))


def run_bake(args: argparse.Namespace) -> int:
    """`bake MESH ...`: exit 0 on success."""
    from .bake import bake
    from .device import build_log
    from .preview.draw import preview_bake

    mark = len(build_log())
    params = bake_keywords(args)
    request = preview_request(args.preview, args)
    if request is not None and (os.path.abspath(request.path) in {
            os.path.abspath(p) for p in (args.out, args.mesh_out or args.out)}
            or args.udim and _names_a_tile(request.path, args.out)):
        raise BakeInputError(f"--preview {request.path} would overwrite an output of the "
                             "bake: choose another preview path")
    mesh_out = "" if args.no_mesh_out else args.mesh_out
    progress = None
    if sys.stderr.isatty() and not args.quiet:
        from .progress import StageProgress

        progress = StageProgress()
    try:
        # keep_outputs=False: the preview and the report read the colour and
        # mask alone, so the extra outputs are written and not kept
        result = bake(args.mesh, args.out, mesh_out=mesh_out, progress=progress,
                      keep_outputs=False, cache=not args.no_cache, cache_dir=args.cache_dir,
                      cache_max=args.cache_max, **params)
    finally:
        if progress is not None:
            progress.close()
    if not args.quiet:
        for w in result.warnings:
            print(f"bake: warning: {w}", file=sys.stderr)
    summary = result.summary()
    if request is not None:
        summary["preview"] = preview_bake(result, request)
        summary["build_log"] = build_log(mark)  # the preview's builds too
    if args.json:
        print(json.dumps(summary))
    elif not args.quiet:
        t = result.timings
        print(f"wrote {', '.join(result.outputs)} in {t['total']:.2f} s", file=sys.stderr)
    if request is not None:
        print_preview(summary["preview"], args.quiet or args.json)
    print_build_log(summary["build_log"], args.verbose)
    return 0


def run_batch_command(args: argparse.Namespace) -> int:
    """`bake batch ...`: exit 0 if every job baked or was skipped, 3 if any
    failed (with --dry-run: would fail), 2 for a bad manifest or arguments, 4
    for an unreachable scheduler; with --json a JSON object on stdout in every
    case."""
    report = _batch(args)  # (an error's JSON object is main()'s to print)
    if args.json:
        print(json.dumps(report))
    elif not args.quiet:
        _print_batch(report, args)
    for r in report.get("jobs", []):
        print_build_log(r.get("build_log", []), args.verbose, f" (job {r['out']})")
    return EXIT_JOBS_FAILED if report.get("failed") or report.get("fail") else EXIT_OK


def _batch(args: argparse.Namespace) -> dict:
    try:
        jobs = int(args.jobs)
    except ValueError:
        raise BakeInputError(f"--jobs must be a whole number, got {args.jobs!r}") from None
    if jobs < 1:
        raise BakeInputError(f"--jobs must be at least 1, got {jobs}")
    if args.events == "-" and args.json:
        raise BakeInputError("--events - and --json both write to stdout: give --events a file")
    tty = sys.stderr.isatty()
    progress = not args.quiet and not args.json and tty and not args.dry_run
    if args.preview_size and not args.contact_sheet:
        raise BakeInputError("--preview-size needs --contact-sheet SHEET.png")
    from .batch import BatchEvents, run_batch
    from .batch.sheet import TILE
    from .preview.draw import PreviewRequest
    from .preview.screen import parse_size

    tile = parse_size(args.preview_size) if args.preview_size else TILE
    if args.cache_max is not None:  # the jobs' workers (fresh interpreters) read it
        from .cache.size import ENV_MAX, cache_max

        cache_max(args.cache_max)  # a bad size is the batch's usage error
        os.environ[ENV_MAX] = args.cache_max
    if args.contact_sheet:
        PreviewRequest(args.contact_sheet, tile).check("--contact-sheet")
    try:
        events = BatchEvents(args.events, args.log_dir, lines=not args.quiet and not tty)
    except OSError as exc:
        raise BakeInputError(f"cannot write --events or --log-dir: {exc}") from None
    try:
        return run_batch(args.manifest, jobs=jobs, scheduler=args.scheduler, force=args.force,
                         cache=not args.no_cache, cache_dir=args.cache_dir, progress=progress,
                         dry_run=args.dry_run, events=events,
                         output_manifest=args.output_manifest,
                         contact_sheet=args.contact_sheet, sheet_size=tile)
    finally:
        events.close()


def _print_batch(report: dict, args: argparse.Namespace) -> None:
    """The plain summary on stderr: failures (unless already said per job),
    each job's warnings, what was retried, the counts."""
    lines_said = not sys.stderr.isatty()
    for r in report["jobs"]:
        if args.dry_run and not lines_said:
            tail = f": {r['error']}" if r.get("error") else ""
            print(f"bake batch: {r['status']} {r['out']}{tail}", file=sys.stderr)
        elif r["status"] == "failed" and not lines_said:
            print(f"bake batch: failed {r['out']}: {r['error']}", file=sys.stderr)
        if r["status"] != "skipped":
            for w in r.get("warnings", []):
                print(f"bake batch: warning: {r['out']}: {w}", file=sys.stderr)
    if report.get("retried"):
        print(f"bake batch: retried {', '.join(report['retried'])}", file=sys.stderr)
    if args.dry_run:
        print(f"bake batch: dry run: {report['bake']} to bake, {report['skip']} up to date, "
              f"{report['fail']} would fail", file=sys.stderr)
    else:
        print(f"bake batch: {report['baked']} baked, {report['skipped']} skipped, "
              f"{report['failed']} failed in {report['seconds']:.2f} s", file=sys.stderr)
    if "contact_sheet" in report:
        print(f"bake batch: wrote contact sheet {report['contact_sheet']['path']} "
              f"({report['contact_sheet']['jobs']} previews)", file=sys.stderr)


def run(argv: list[str]) -> int:
    """Parse and run one command; raises what main() maps to exit codes.
    Errors name the CLI's flags (a manifest's, in bake batch, its keys)."""
    if "--help-pattern" in argv and (not argv or argv[0] not in ("batch", "bench")):
        with cli_words():
            return help_pattern(argv)
    with cli_words():
        args, rest = parse_args(argv)
    if args.command == "batch":
        return run_batch_command(args)
    with cli_words():
        return _run(args, rest)


def _run(args: argparse.Namespace, rest: list[str]) -> int:
    if args.command == "bench":
        from .bench import sweep as bench

        return bench.main(rest)
    if args.command == "preview":
        return run_preview(args)
    if args.command == "cache":
        return run_cache(args)
    return run_bake(args)


class _Interrupts:
    """Counts Ctrl-C (SIGINT) while a command runs.  An interrupt that lands
    inside an import (a background one runs while pieces chart) can surface
    as another exception, e.g. a NameError from a half-initialized module;
    the command was still interrupted, and says so (exit 130)."""

    def __init__(self):
        self.count = 0

    def __call__(self, signum, frame):
        self.count += 1
        device = sys.modules.get("baker.device")
        if device is not None:  # no thread waits on for a user's pattern kernel
            device.abandon_waits()
        raise KeyboardInterrupt


def _watch_interrupts() -> tuple[_Interrupts, object]:
    """Install the counting SIGINT handler where SIGINT is Python's default
    (the main thread; not where it is ignored, as in a batch worker)."""
    import signal
    import threading

    watch = _Interrupts()
    if threading.current_thread() is not threading.main_thread():
        return watch, None
    previous = signal.getsignal(signal.SIGINT)
    if previous is not signal.default_int_handler:
        return watch, None
    signal.signal(signal.SIGINT, watch)
    return watch, previous


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    watch, previous = _watch_interrupts()
    try:
        return _main(argv, watch)
    finally:
        if previous is not None:
            import signal

            signal.signal(signal.SIGINT, previous)


def _main(argv: list[str], watch: _Interrupts) -> int:
    try:
        return run(argv)
    except BakeInputError as exc:
        return fail(argv, f"bake: error: {exc}", str(exc), EXIT_INPUT)
    except SchedulerUnreachable as exc:
        return fail(argv, f"bake: error: {exc}", str(exc), EXIT_SCHEDULER)
    except BakeWriteError as exc:
        return fail(argv, f"bake: error: {exc}", str(exc), EXIT_WRITE)
    except KeyboardInterrupt:
        return _exit_if_kernel_left_running(
            fail(argv, "bake: interrupted", "interrupted", EXIT_INTERRUPTED))
    except BrokenPipeError:  # `bake ... --json | head`: the reader left; not our error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the exit-time flush stays quiet
        return EXIT_BROKEN_PIPE
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0)
    except Exception as exc:  # noqa: BLE001 - the contract is one line, exit 1
        if watch.count:
            return _exit_if_kernel_left_running(
                fail(argv, "bake: interrupted", "interrupted", EXIT_INTERRUPTED))
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        text = f"internal error: {type(exc).__name__}: {msg[:300]}"
        code = fail(argv, f"bake: {text} (please report it; set BAKER_DEBUG=1 for a traceback)",
                    text, EXIT_INTERNAL)
        if os.environ.get("BAKER_DEBUG"):
            raise
        return code


def _exit_if_kernel_left_running(code: int) -> int:
    """Ctrl-C during a user's pattern that does not return: its kernel still
    runs on the device, and releasing the buffers it uses (the interrupted
    frames', as the traceback goes) or the interpreter's cleanup would wait
    for it.  The bake's temporary files are removed by then, its line said:
    the process ends here, with `code`.  Otherwise returns `code`."""
    from .device import kernel_left_running

    if kernel_left_running():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def fail(argv: list[str], line: str, message: str, code: int) -> int:
    """One line on stderr; with --json, also one JSON object on stdout, so a
    pipeline that parses stdout always gets one. Returns the exit code."""
    print(line, file=sys.stderr)
    if "--json" in argv:
        print(json.dumps({"error": message, "exit": code}))
    return code


def main_entry() -> None:
    code = main()
    # a kernel build on another thread may hold the process' stderr (a bake
    # that failed while its kernels built): the process exits with it back
    from .device import settle_stderr

    settle_stderr()
    sys.exit(code)


if __name__ == "__main__":  # python -m baker.cli
    main_entry()
