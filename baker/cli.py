"""Command line: a thin layer over baker.bake(); main(argv) -> exit code."""

from __future__ import annotations

import argparse
import json
import sys

from .errors import BakeInputError
from .params import add_bake_arguments, keywords_from_args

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


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse prints usage + error)
        raise BakeInputError(f"{message} (see bake --help)")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="bake",
        description="Bake the lit brick shader (OpenGL Shading Language, ch. 6) into a "
        "texture over a mesh's UV atlas, with OpenCL.",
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


def run_bake(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    from .bake import bake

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


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] == "batch":
            from .batch import main as batch_main

            return batch_main(argv[1:])
        if argv and argv[0] == "bench":
            from .bench import main as bench_main

            return bench_main(argv[1:])
        return run_bake(argv)
    except BakeInputError as exc:
        print(f"bake: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bake: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `bake ... --json | head`: the reader left; not our error
        import os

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
        import os

        if os.environ.get("BAKER_DEBUG"):
            raise
        return 1


def main_entry() -> None:
    sys.exit(main())


if __name__ == "__main__":  # python -m baker.cli
    main_entry()
