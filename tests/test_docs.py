"""The documentation's command lines against the parsers: a renamed, removed
or newly required flag fails here, not in a user's first try."""

from __future__ import annotations

import glob
import os
import re
import shlex

import pytest

from baker import cli
from baker.bench import sweep as bench

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = [os.path.join(ROOT, "README.md"), *sorted(glob.glob(os.path.join(ROOT, "docs", "*.md")))]
# a command as written in a shell block: `bake ...`, `$ bake ...`, `.venv/bin/bake ...`,
# or after `&&` (the README's install-and-bake line)
COMMAND = re.compile(r"(?:^|&&\s*)(?:\$\s+)?(?:\.venv/bin/)?bake\s+(.*)$")
# synopsis notation, not a command: [optional], {a,b}, ..., WxH alternatives
SYNOPSIS = re.compile(r"[\[\]{}]|\.\.\.")


def _parsers() -> dict:
    """{subcommand: its argparse parser}, bench's own included."""
    top = cli.build_parser()
    sub = next(a for a in top._actions if isinstance(getattr(a, "choices", None), dict))
    parsers = dict(sub.choices)
    parsers["bench"] = bench.build_parser()
    return parsers


def _flags(parser) -> set[str]:
    return {o for a in parser._actions for o in a.option_strings if o.startswith("--")}


def _fenced_lines(path: str) -> list[str]:
    """The lines of every fenced code block of a Markdown file, backslash
    continuations joined."""
    text = open(path, encoding="utf-8").read()
    lines = []
    for block in re.findall(r"^```[^\n]*\n(.*?)^```", text, re.S | re.M):
        lines += block.replace("\\\n", " ").splitlines()
    return lines


def _epilog_lines(parser) -> list[str]:
    return (parser.epilog or "").replace("\\\n", " ").splitlines()


def documented_commands() -> list[tuple[str, str]]:
    """(where, the argument text after `bake`) of every complete command in
    the docs' code blocks and the --help examples."""
    sources = [(os.path.relpath(p, ROOT), _fenced_lines(p)) for p in DOCS]
    sources += [("bake --help", _epilog_lines(cli.build_parser())),
                ("bake bench --help", _epilog_lines(bench.build_parser()))]
    found = []
    for where, lines in sources:
        for line in lines:
            m = COMMAND.search(line.strip())
            if m and not SYNOPSIS.search(m.group(1)):
                found.append((where, m.group(1).split("|")[0]))
    return found


def test_the_docs_show_commands_to_check():
    # the README's first command, the Development block's and --help's examples
    wheres = {w for w, _ in documented_commands()}
    assert {"README.md", "bake --help", "bake bench --help"} <= wheres
    assert len(documented_commands()) >= 15


@pytest.mark.parametrize("where,command", documented_commands())
def test_every_documented_command_parses(where, command):
    argv = shlex.split(command, comments=True)
    try:
        args, rest = cli.parse_args(argv)
        if args.command == "bench":
            bench.build_parser().parse_args(rest)
    except SystemExit as exc:  # bench's parser exits on an error
        pytest.fail(f"{where}: `bake {command}` does not parse (exit {exc.code})")
    except Exception as exc:  # noqa: BLE001 - the CLI's parser raises BakeInputError
        pytest.fail(f"{where}: `bake {command}` does not parse: {exc}")


def _synopsis() -> dict[str, str]:
    """{subcommand: its synopsis in README's Command line section, optional
    parts removed}: the first code block there, one entry per `bake` line
    and its indented continuations."""
    text = open(DOCS[0], encoding="utf-8").read()
    section = text.split("\n## Command line\n", 1)[1]
    block = re.search(r"^```[^\n]*\n(.*?)^```", section, re.S | re.M).group(1)
    entries: dict[str, str] = {}
    name = None
    for line in block.splitlines():
        if line.startswith("bake "):
            word = line.split()[1]
            name = word if word in cli.COMMANDS else "bake"
            entries[name] = line
        elif name is not None:
            entries[name] += " " + line.strip()
    for name, entry in entries.items():
        while True:  # innermost brackets first, so nested ones go too
            shorter = re.sub(r"\[[^\[\]]*\]", "", entry)
            if shorter == entry:
                break
            entry = shorter
        entries[name] = entry
    return entries


def test_the_synopsis_names_every_required_flag_outside_brackets():
    synopsis = _synopsis()
    parsers = _parsers()
    assert set(synopsis) == set(parsers)
    for name, parser in parsers.items():
        required = {o for a in parser._actions if a.required
                    for o in a.option_strings if o.startswith("--")}
        missing = {f for f in required if not re.search(rf"{re.escape(f)}(?![\w-])",
                                                          synopsis[name])}
        assert not missing, f"README's synopsis of `{name}` shows {missing} as optional or not"


def test_every_flag_is_documented_and_every_flag_the_readme_names_exists():
    parsers = _parsers()
    docs = "".join(open(p, encoding="utf-8").read() for p in DOCS)
    named = set(re.findall(r"(?<![\w-])--[a-z0-9][a-z0-9-]*", docs))
    for name, parser in parsers.items():
        undocumented = _flags(parser) - named - {"--help", "--version"}
        assert not undocumented, f"`{name}` flags in no doc: {sorted(undocumented)}"
    # the README's Command line section names only flags some parser has
    # (the rest of the docs also name the scripts' own flags)
    section = open(DOCS[0], encoding="utf-8").read().split("\n## Command line\n", 1)[1]
    section = section.split("\n## ", 1)[0]
    known = set().union(*(_flags(p) for p in parsers.values()))
    unknown = set(re.findall(r"(?<![\w-])--[a-z0-9][a-z0-9-]*", section)) - known
    assert not unknown, f"README's Command line names flags no parser has: {sorted(unknown)}"


def _blocks(language: str) -> list[tuple[str, str]]:
    """(doc, text) of every fenced code block of `language` in the docs."""
    found = []
    for path in DOCS:
        text = open(path, encoding="utf-8").read()
        for block in re.findall(rf"^```{language}\n(.*?)^```", text, re.S | re.M):
            found.append((os.path.relpath(path, ROOT), block))
    return found


def _toml_blocks() -> list[tuple[str, str]]:
    return _blocks("toml")


def _stand_in(pattern: str) -> str:
    """A path a job's `mesh` (a file, or a glob of the docs' kind) names."""
    return pattern.replace("**/", "props/").replace("*", "crate")


def test_the_docs_show_manifests_to_check():
    assert {w for w, _ in _toml_blocks()} >= {"README.md", "docs/pipelines.md"}


@pytest.mark.parametrize("where,manifest", _toml_blocks())
def test_every_documented_manifest_is_valid(where, manifest, tmp_path, capsys):
    # the manifest as the docs show it, beside stand-ins for the meshes it
    # names; a dry run checks its structure and every job's values
    import json

    import trimesh

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    torus = trimesh.load(os.path.join(ROOT, "meshes", "torus.obj"), force="mesh")
    for job in tomllib.loads(manifest)["job"]:
        mesh = tmp_path / _stand_in(job["mesh"])
        mesh.parent.mkdir(parents=True, exist_ok=True)
        torus.export(mesh)
    path = tmp_path / "jobs.toml"
    path.write_text(manifest)
    code = cli.main(["batch", str(path), "--dry-run", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0, f"{where}: {report}"
    assert report["fail"] == 0 and report["bake"] == len(report["jobs"]) >= 3, f"{where}: {report}"


def _python_blocks() -> list[tuple[str, str]]:
    return _blocks("python")


def test_the_readme_python_example_runs_as_written(tmp_path, monkeypatch):
    # run from a folder holding the project's meshes/, as a user in a checkout
    blocks = [b for w, b in _python_blocks() if w == "README.md"]
    assert blocks, "README.md shows no Python example"
    os.symlink(os.path.join(ROOT, "meshes"), tmp_path / "meshes")
    monkeypatch.chdir(tmp_path)
    for block in blocks:
        scope: dict = {}
        exec(compile(block, "README.md", "exec"), scope)  # noqa: S102 - our own docs
    r = scope["r"]
    assert r.color.shape == (512, 512, 4) and r.color.dtype.name == "float32"
    for name in ("brick.png", "brick.obj", "look.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0


def test_the_help_lists_every_mesh_format_read_and_written():
    # the help strings are literal (the CLI imports no mesh code to build
    # its parser); they must name what baker.io.mesh and baker.io.mesh_writers take
    import re as _re

    from baker.io.mesh import SUPPORTED
    from baker.io.mesh_writers import MESH_EXTS

    actions = {a.dest: a for a in _parsers()["bake"]._actions}

    def exts(text: str) -> set[str]:
        return set(_re.findall(r"\.[a-z]{3,4}\b", text))

    assert exts(actions["mesh"].help) == set(SUPPORTED)
    assert exts(actions["mesh_out"].help) == set(MESH_EXTS)


# -- lists that mirror the code: generated from it, or checked against it

def test_cli_md_is_what_the_script_generates():
    # docs/cli.md is scripts/make_cli_docs.py's output for today's parsers:
    # a flag added, renamed or re-worded without regenerating it fails here
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "make_cli_docs", os.path.join(ROOT, "scripts", "make_cli_docs.py"))
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    with open(os.path.join(ROOT, "docs", "cli.md"), encoding="utf-8") as fh:
        written = fh.read()
    assert written == script.page(), "docs/cli.md is stale: run python scripts/make_cli_docs.py"


def test_cli_md_lists_every_flag_of_every_subcommand():
    text = open(os.path.join(ROOT, "docs", "cli.md"), encoding="utf-8").read()
    sections = dict(re.findall(r"^## (bake[^\n]*)\n(.*?)(?=^## |\Z)", text, re.S | re.M))
    titles = {"bake": "bake", "preview": "bake preview", "batch": "bake batch",
              "cache": "bake cache", "bench": "bake bench"}
    for name, parser in _parsers().items():
        rows = set(re.findall(r"^\| `([^`]*)`", sections[titles[name]], re.M))
        shown = {o for row in rows for o in re.findall(r"--[a-z0-9][a-z0-9-]*", row)}
        assert _flags(parser) <= shown, f"docs/cli.md `{titles[name]}` lacks " \
            f"{sorted(_flags(parser) - shown)}"


def _marked(path: str, start: str, end: str) -> str:
    text = open(os.path.join(ROOT, path), encoding="utf-8").read()
    return text.split(start, 1)[1].split(end, 1)[0]


def test_pipelines_md_lists_exactly_the_manifest_options():
    from baker.batch import manifest

    section = _marked("docs/pipelines.md", "<!-- manifest options", "<!-- end manifest options")
    listed = set(re.findall(r"`([a-z0-9_]+)`", section))
    accepted = (manifest.PARAM_KEYS | manifest.PATH_KEYS | manifest.RUN_KEYS
                | manifest.JOB_ONLY | set(manifest.ALIASES))
    assert listed == accepted, (f"docs/pipelines.md's manifest options: missing "
                                f"{sorted(accepted - listed)}, unknown {sorted(listed - accepted)}")


def _readme_formats(label: str) -> set[str]:
    line = next(ln for ln in open(DOCS[0], encoding="utf-8").read().splitlines()
                if ln.startswith(f"- **{label}**"))
    return set(re.findall(r"`(\.[a-z]+)`", line))


def test_the_readme_lists_every_format_read_and_written():
    from baker.io.mesh import SUPPORTED
    from baker.io.mesh_writers import MESH_EXTS
    from baker.io.textures import TEXTURE_FORMATS

    assert _readme_formats("Meshes read") == set(SUPPORTED)
    assert _readme_formats("UV meshes written") == set(MESH_EXTS)
    assert _readme_formats("Textures written") == set(TEXTURE_FORMATS)


def test_the_batch_globs_take_the_formats_read():
    # docs/pipelines.md names the extensions a folder or glob expands to
    from baker.io.mesh import SUPPORTED

    text = open(os.path.join(ROOT, "docs", "pipelines.md"), encoding="utf-8").read()
    m = re.search(r"files of a supported\s+extension \(`([^`]*)`\)", text)
    assert m and set(m.group(1).split()) == set(SUPPORTED)


# -- the docs describe the product, not how it was made

HISTORY = [
    (r"\bissue\s+#?\d+", "an issue number"),
    (r"\bs-[a-z]+\d*\b", "a branch name"),
    # 7-40 hex digits with both a letter and a digit (not a word, not a number)
    (r"(?<![\w/.#-])(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}(?![\w-])",
     "a commit hash"),
    (r"\bthis session\b|\blast session\b", "a work session"),
    (r"\b20\d\d-\d\d-\d\d\b", "a date"),
]


@pytest.mark.parametrize("path", [os.path.relpath(p, ROOT) for p in DOCS])
def test_no_development_history_in_the_docs(path):
    text = open(os.path.join(ROOT, path), encoding="utf-8").read()
    text = re.sub(r"\(PoCL issues #\d+ and #\d+\)", "", text)  # upstream bugs, cited
    found = [(what, m.group(0)) for pattern, what in HISTORY
             for m in re.finditer(pattern, text, re.I)]
    assert not found, f"{path} tells history: {found[:8]}"
