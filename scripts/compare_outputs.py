"""Bake the bundled meshes with a set of option sets and hash every file written.

Used to show that a refactor changes no output: run it on two revisions and
compare. ``--against REV`` does both in one run: it checks REV out into a
temporary git worktree, bakes there and here with the same commands, and
prints every file whose bytes differ (exit 1 if any).

    python scripts/compare_outputs.py                   # hashes of this tree, as JSON
    python scripts/compare_outputs.py --against HEAD~3  # this tree against HEAD~3
    python scripts/compare_outputs.py --against HEAD~3 --flags "--unwrap-method whole"

Every bake goes through the command line (``python -m baker.cli``), so flags
and exit codes are compared too. The geometry cache is used in one warm
re-bake per option set that asks for it (a cold bake then a warm one), since
the cached path is a separate code path.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import shlex
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (name, mesh, texture file name, extra flags, also re-bake warm from the cache)
CASES: list[tuple[str, str, str, list[str], bool]] = [
    ("torus-default", "torus", "t.exr", ["--resolution", "256"], True),
    ("sphere-texel-analytic-aovs", "sphere", "s.png",
     ["--resolution", "256", "--lighting", "texel", "--aa", "analytic",
      "--outputs", "mask,light,position,normal"], True),
    ("plane-none-ssaa-16bit", "plane", "p.tif",
     ["--resolution", "200x120", "--lighting", "none", "--aa", "ssaa:3", "--16bit"], False),
    ("torus-adaptive-fp64-glb", "torus", "a.exr",
     ["--resolution", "192", "--aa", "adaptive:4", "--precision", "fp64", "--float",
      "--mesh-out", "{dir}/a.glb"], False),
    ("torus-smooth-tx", "torus", "x.tx", ["--resolution", "128", "--aa", "smooth"], False),
    ("sphere-unwrap-nospec-raw", "sphere", "u.exr",
     ["--resolution", "160x96", "--uv", "unwrap", "--specular", "0", "--raw",
      "--brick-size", "0.2,0.1", "--brick-pct", "0.8,0.7", "--margin", "3",
      "--light-position", "1,2,3", "--outputs", "mask,normal"], True),
    ("plane-texel-alpha-modelview", "plane", "m.png",
     ["--resolution", "128", "--lighting", "texel", "--alpha", "--shininess", "40",
      "--brick-color", "0.2,0.5,0.9", "--mortar-color", "0.1,0.1,0.1",
      "--modelview", "1,0,0,0,0,0.8,-0.6,0,0,0.6,0.8,-4,0,0,0,1"], False),
]


IMAGE_EXTS = (".exr", ".tx", ".tif", ".png")


def sha(path: str) -> str:
    """sha256 of a file's bytes; of an image's pixels (native format, every
    subimage and MIP level) and header, for images, less the DateTime that
    OpenImageIO stamps into EXR and TIFF files."""
    h = hashlib.sha256()
    if not path.endswith(IMAGE_EXTS):
        with open(path, "rb") as fh:
            h.update(fh.read())
        return h.hexdigest()
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(path)
    try:
        sub = 0
        while inp.seek_subimage(sub, 0):
            mip = 0
            while inp.seek_subimage(sub, mip):
                spec = inp.spec()
                attrs = sorted((a.name, str(spec.getattribute(a.name)))
                               for a in spec.extra_attribs if a.name != "DateTime")
                h.update(repr((spec.width, spec.height, spec.channelnames, str(spec.format),
                               attrs)).encode())
                h.update(inp.read_image(sub, mip, 0, spec.nchannels, "unknown").tobytes())
                mip += 1
            sub += 1
    finally:
        inp.close()
    return h.hexdigest()


def bake_all(tree: str, work: str, extra: list[str] | None = None) -> dict[str, str]:
    """Run every case with the baker of `tree`, `extra` flags added to each;
    {case/file: sha256 or exit status}."""
    env = dict(os.environ, PYTHONPATH=tree, BAKER_CACHE_DIR=os.path.join(work, "cache"))
    env.pop("BAKER_NO_CACHE", None)
    hashes: dict[str, str] = {}
    for name, mesh, tex, flags, warm in CASES:
        for run in ("cold", "warm") if warm else ("cold",):
            d = os.path.join(work, name, run)
            os.makedirs(d, exist_ok=True)
            args = [a.replace("{dir}", d) for a in flags]
            cmd = [sys.executable, "-m", "baker.cli", os.path.join(ROOT, "meshes", mesh + ".obj"),
                   "--out", os.path.join(d, tex), "--quiet", *args, *(extra or [])]
            if not warm:
                cmd.append("--no-cache")
            rc = subprocess.run(cmd, cwd=tree, env=env).returncode
            hashes[f"{name}/{run}/exit"] = str(rc)
            for f in sorted(os.listdir(d)):
                hashes[f"{name}/{run}/{f}"] = sha(os.path.join(d, f))
    return hashes


def checkout(rev: str, dest: str) -> str:
    subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", dest, rev], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # an installed (editable) baker maps baker.kernels to this checkout's
    # kernels/: give the other tree its own, found first on PYTHONPATH
    link = os.path.join(dest, "baker", "kernels")
    if not os.path.exists(link):
        os.symlink(os.path.join(dest, "kernels"), link)
    return dest


@contextlib.contextmanager
def checked_out(rev: str):
    """REV in a temporary worktree (``checkout``): yields its path, a
    directory of its own inside a temporary one (the caller may put things
    beside it), and removes the worktree after."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = checkout(rev, os.path.join(tmp, "tree"))
        try:
            yield tree
        finally:
            subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", tree],
                           check=False)


def run_in_tree(tree: str, code: str, *args: str) -> dict:
    """``python -c code args`` with `tree`'s baker first on the path, cwd
    `tree`: the JSON of its last stdout line; its stderr ends the script
    on failure."""
    run = subprocess.run([sys.executable, "-c", code, *args], cwd=tree,
                         env=dict(os.environ, PYTHONPATH=tree), capture_output=True, text=True,
                         check=False)
    if run.returncode:
        raise SystemExit(f"{tree}: {run.stderr.strip()}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", help="git revision to compare this tree with")
    ap.add_argument("--flags", default="", help="bake flags added to every case, one string "
                    "(e.g. \"--unwrap-method whole\": the partitioned unwrap's UVs may change "
                    "by design, the whole-mesh unwrap's may not)")
    args = ap.parse_args()
    extra = shlex.split(args.flags)
    with tempfile.TemporaryDirectory() as tmp:
        here = bake_all(ROOT, os.path.join(tmp, "here"), extra)
        if not args.against:
            print(json.dumps(here, indent=1))
            return 0
        with checked_out(args.against) as other_tree:
            there = bake_all(other_tree, os.path.join(tmp, "there"), extra)
    keys = sorted(set(here) | set(there))
    differ = [k for k in keys if here.get(k) != there.get(k)]
    for k in differ:
        print(f"differs: {k}: {there.get(k, '(absent)')[:12]} -> {here.get(k, '(absent)')[:12]}")
    print(f"{len(keys) - len(differ)} of {len(keys)} files and exit codes identical "
          f"against {args.against}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
