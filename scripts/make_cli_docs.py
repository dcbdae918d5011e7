"""Write docs/cli.md from the command line's own parsers.

Every flag of every subcommand (bake, bake preview, bake batch, bake cache,
bake bench),
with its help text as ``--help`` prints it, so the page cannot drift from the
code: tests/test_docs.py checks that docs/cli.md is exactly what this script
writes.

    python scripts/make_cli_docs.py            # rewrite docs/cli.md
    python scripts/make_cli_docs.py --check    # exit 1 if docs/cli.md is stale
"""

from __future__ import annotations

import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from baker import cli  # noqa: E402
from baker.bench import sweep  # noqa: E402

PATH = os.path.join(ROOT, "docs", "cli.md")
WIDTH = 96  # usage lines wrap here, whatever the terminal

HEADER = """\
# Command line reference

Generated from the parsers by `python scripts/make_cli_docs.py`: do not edit
by hand; change the help strings in the code (`baker/cli.py`,
`baker/params.py`, `baker/bench/sweep.py`) and run the script again.
`tests/test_docs.py` fails when this page and the parsers disagree.

Vector flags (`--brick-size`, `--modelview`, ...) take a comma list
(`--brick-size 0.2,0.1`) or separate numbers (`--modelview 1 0 0 0 ...`).
The choices made where the specification is silent, and what each option
means in more depth, are in the [README](../README.md) and the pages it links.
"""


def parsers() -> list[tuple[str, argparse.ArgumentParser]]:
    """(title, parser) of every subcommand, in the order the page shows them."""
    top = cli.build_parser()
    sub = next(a for a in top._actions if isinstance(getattr(a, "choices", None), dict))
    return [("bake", sub.choices["bake"]), ("bake preview", sub.choices["preview"]),
            ("bake batch", sub.choices["batch"]), ("bake cache", sub.choices["cache"]),
            ("bake bench", sweep.build_parser())]


def _formatter(parser: argparse.ArgumentParser) -> argparse.HelpFormatter:
    return argparse.HelpFormatter(parser.prog, width=WIDTH)


def usage(parser: argparse.ArgumentParser) -> str:
    f = _formatter(parser)
    f.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups)
    return f.format_help().rstrip()


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|").replace("<", "&lt;")


def _name(action: argparse.Action) -> str:
    if not action.option_strings:
        name = action.metavar or action.dest
        return f"`{name.upper() if action.nargs != '?' else '[' + name.upper() + ']'}`"
    flags = ", ".join(action.option_strings)
    if action.nargs == 0:
        return f"`{flags}`"
    metavar = action.metavar or action.dest.upper()
    if action.nargs == "+":
        metavar = f"{metavar} [{metavar} ...]"
    return f"`{flags} {metavar}`"


def table(parser: argparse.ArgumentParser) -> list[str]:
    rows = ["| argument | meaning |", "|---|---|"]
    f = _formatter(parser)
    for action in parser._actions:
        if action.help == argparse.SUPPRESS:
            continue
        text = f._expand_help(action) if action.help else ""
        if action.required and action.option_strings:
            text = f"required. {text}"
        rows.append(f"| {_name(action)} | {_cell(text)} |")
    return rows


def page() -> str:
    out = [HEADER]
    for title, parser in parsers():
        out += [f"## {title}", ""]
        if parser.description:
            out += [" ".join(parser.description.split()), ""]
        out += ["```text", usage(parser), "```", ""]
        out += table(parser)
        out.append("")
        if parser.epilog:
            out += ["```text", parser.epilog.rstrip(), "```", ""]
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="exit 1 if docs/cli.md is stale")
    args = p.parse_args(argv)
    text = page()
    if args.check:
        with open(PATH, encoding="utf-8") as fh:
            stale = fh.read() != text
        if stale:
            print("docs/cli.md is stale: run python scripts/make_cli_docs.py", file=sys.stderr)
        return int(stale)
    with open(PATH, "w", encoding="utf-8") as fh:
        fh.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
