"""Command line: a thin layer over baker.bake(), baker.batch and baker.bench;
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

from .errors import BakeInputError
from .params import add_bake_arguments, keywords_from_args

# first arguments that name a subcommand; anything else is `bake MESH ...`
# (so a mesh file named "bake" still bakes, as it always has)
COMMANDS = ("batch", "bench")

EXAMPLES = """\
examples:
  bake meshes/torus.obj --out out/brick.exr
  bake meshes/sphere.obj --out out/sphere.png --resolution 2048 --lighting texel
  bake mesh.glb --out out/wall.exr --brick-size 0.2,0.1 --outputs mask,light,normal
  bake mesh.obj --out out/albedo.png --lighting none --mesh-out out/albedo.glb
  bake batch jobs.toml --jobs 2
  bake bench --quick --out bench-out

exit status: 0 success, 2 bad input or arguments (one line on stderr), 1 internal error
"""


DESCRIPTION = ("Bake the lit brick shader (OpenGL Shading Language, ch. 6) into a "
               "texture over a mesh's UV atlas, with OpenCL.")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse prints usage + error)
        raise BakeInputError(f"{message} (see bake --help)")


def build_parser() -> argparse.ArgumentParser:
    """The whole command line: subcommands bake, batch and bench."""
    top = _Parser(prog="bake", description=DESCRIPTION, epilog=EXAMPLES,
                  formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = top.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_bake_parser(sub)
    add_batch_parser(sub)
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
    p.add_argument("mesh", help="mesh file: .obj .ply .stl .off .glb .gltf")
    p.add_argument("--out", required=True, help="texture: .exr .png .tif .tx")
    add_bake_arguments(p)
    p.add_argument("--mesh-out", help="UV mesh .obj or .glb (default <out stem>.obj)")
    p.add_argument("--no-mesh-out", action="store_true", help="write no UV mesh")
    add_cache_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON report on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress or warnings")
    return p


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
    add_cache_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON report on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar or messages")


def add_cache_arguments(p: argparse.ArgumentParser) -> None:
    """--cache-dir / --no-cache (shared with `bake batch`)."""
    p.add_argument(
        "--cache-dir",
        help="geometry cache folder (default $BAKER_CACHE_DIR, else "
        "$XDG_CACHE_HOME/brick-baker or ~/.cache/brick-baker)",
    )
    p.add_argument(
        "--no-cache", action="store_true", help="neither read nor write the geometry cache"
    )


def parse_args(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    """(arguments, the rest): the rest is bench's to parse, empty otherwise."""
    if not argv or argv[0] not in COMMANDS:
        argv = ["bake", *argv]
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if rest and args.command != "bench":
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    return args, rest


def run_bake(args: argparse.Namespace) -> int:
    """`bake MESH ...`: exit 0 on success."""
    from .bake import bake  # each subcommand imports only what it runs (start-up time)

    params = keywords_from_args(args)
    mesh_out = "" if args.no_mesh_out else args.mesh_out
    progress = None
    if sys.stderr.isatty() and not args.quiet:
        from tqdm import tqdm

        def progress(bands):
            return tqdm(bands, desc="bake", unit="band", leave=False, file=sys.stderr)

    result = bake(
        args.mesh,
        args.out,
        mesh_out=mesh_out,
        progress=progress,
        cache=not args.no_cache,
        cache_dir=args.cache_dir,
        **params,
    )
    if not args.quiet:
        for w in result.warnings:
            print(f"bake: warning: {w}", file=sys.stderr)
    if args.json:
        print(json.dumps(result.summary()))
    elif not args.quiet:
        t = result.timings
        print(f"wrote {', '.join(result.outputs)} in {t['total']:.2f} s", file=sys.stderr)
    return 0


def run_batch_command(args: argparse.Namespace) -> int:
    """`bake batch ...`: exit 0 if every job baked or was skipped, 1 if any
    failed, 2 for a bad manifest or arguments."""
    try:
        jobs = int(args.jobs)
    except ValueError:
        raise BakeInputError(f"--jobs must be a whole number, got {args.jobs!r}") from None
    if jobs < 1:
        raise BakeInputError(f"--jobs must be at least 1, got {jobs}")
    from .batch import run_batch

    progress = not args.quiet and not args.json and sys.stderr.isatty()
    report = run_batch(args.manifest, jobs=jobs, scheduler=args.scheduler, force=args.force,
                       cache=not args.no_cache, cache_dir=args.cache_dir, progress=progress)
    if args.json:
        print(json.dumps(report))
    elif not args.quiet:
        if not progress:
            for r in report["jobs"]:
                if r["status"] == "failed":
                    print(f"bake batch: failed {r['out']}: {r['error']}", file=sys.stderr)
        print(f"bake batch: {report['baked']} baked, {report['skipped']} skipped, "
              f"{report['failed']} failed in {report['seconds']:.2f} s", file=sys.stderr)
    return 1 if report["failed"] else 0


def run(argv: list[str]) -> int:
    """Parse and run one command; raises what main() maps to exit codes."""
    args, rest = parse_args(argv)
    if args.command == "bench":
        from . import bench

        return bench.main(rest)
    if args.command == "batch":
        return run_batch_command(args)
    return run_bake(args)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return run(argv)
    except BakeInputError as exc:
        print(f"bake: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bake: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `bake ... --json | head`: the reader left; not our error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the exit-time flush stays quiet
        return 141
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except Exception as exc:  # noqa: BLE001 - the contract is one line, exit 1
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        print(
            f"bake: internal error: {type(exc).__name__}: {msg[:300]}"
            " (please report it; set BAKER_DEBUG=1 for a traceback)",
            file=sys.stderr,
        )
        if os.environ.get("BAKER_DEBUG"):
            raise
        return 1


def main_entry() -> None:
    sys.exit(main())


if __name__ == "__main__":  # python -m baker.cli
    main_entry()
