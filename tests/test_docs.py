"""The documents cannot rot: README.md, docs/**/*.md and examples/README.md name only real
subcommands and flags, config keys, paths, anchors and API names, and their Python runs.

Each check is a function `*_problems(text, source) -> list[str]` ("file:line: what"), run on
every document by one test and on a synthetic page with each kind of break by another."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import difflib
import re
import shlex
import subprocess
import sys
import tempfile
import typing
from functools import cache
from pathlib import Path
from urllib.parse import unquote

import pytest
import yaml

import mjgait
from mjgait import cli
from mjgait import config as cfg

ROOT = Path(__file__).parents[1]
README = ROOT / "README.md"
PACKAGE = ROOT / "mjgait"
SHELL = {"bash", "sh", "shell"}
PYTHON = {"python", "py"}
FILE_SUFFIXES = {"py", "yaml", "yml", "npz", "rrd", "png", "md", "xml", "json", "csv", "txt",
                 "toml"}  # `stress.yaml` is a file, not the key `yaml` of section `stress`
FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})\s*([^\s`]*)")
SPAN = re.compile(r"(?<!`)(`+)(?!`)(.+?)(?<!`)\1(?!`)", re.S)
CONFIG_KEY = re.compile(r"[a-z_][a-z0-9_]*(?:\.[a-z_][a-z0-9_]*|\[\d*\])+")
REPO_PATH = re.compile(r"(?<![\w/.-])(?:mjgait|benchmarks|tests|docs|examples|mjcf|\.ci)/"
                       r"(?:[\w./*-]*[\w*/])?")
MODULE_RUN = re.compile(r"-m\s+(mjgait(?:\.\w+)*)")
BARE_PY = re.compile(r"(?<![\w/.-])\w+\.py\b")
LINK = re.compile(r"\]\(\s*<?([^)\s>]+)>?[^)]*\)|^[ \t]*\[[^\]]+\]:\s*<?([^\s>]+)", re.M)


def documents() -> list[Path]:
    """Every checked document: README.md, docs/**/*.md, examples/README.md if it exists."""
    return [README, *sorted(ROOT.glob("docs/**/*.md")), *ROOT.glob("examples/README.md")]


# --- reading markdown -------------------------------------------------------------------------

def _where(source: Path, line: int) -> str:
    """`file:line`, the file relative to the repo."""
    return f"{source.relative_to(ROOT) if source.is_relative_to(ROOT) else source}:{line}"


def _hint(word: str, known) -> str:
    """' (did you mean X?)' with the closest known word, if one is close."""
    close = difflib.get_close_matches(word, sorted(known), n=1)
    return f" (did you mean {close[0]}?)" if close else ""


def _split(text: str) -> tuple[str, list[tuple[str, int, str]]]:
    """(prose, blocks): the text with its fenced blocks blanked (line numbers kept), and each block
    as (language, line of its first code line, code)."""
    prose, blocks, fence = [], [], None
    for n, line in enumerate(text.split("\n"), 1):
        if fence is None:
            m = FENCE.match(line)
            if m:
                fence = (m.group(2), len(m.group(1)), m.group(3).lower(), n + 1, [])
            prose.append("" if m else line)
            continue
        prose.append("")
        mark, indent, lang, start, code = fence
        if set(line.strip()) == {mark[0]} and len(line.strip()) >= len(mark):
            blocks.append((lang, start, "".join(c + "\n" for c in code)))
            fence = None
        else:
            code.append(line[indent:] if not line[:indent].strip() else line.lstrip())
    if fence is not None:
        blocks.append((fence[2], fence[3], "".join(c + "\n" for c in fence[4])))
    return "\n".join(prose), blocks


def _spans(prose: str) -> list[tuple[int, str]]:
    """(line, content) of every inline code span; a span broken over lines is joined by spaces,
    and a table's `\\|` is `|`."""
    spans, para, start = [], [], 1
    for n, line in enumerate([*prose.split("\n"), ""], 1):
        if line.strip() and not line.lstrip().startswith("|"):
            start = start if para else n
            para.append(line)
            continue
        for chunk, first in ([("\n".join(para), start)] if para else []) + [(line, n)]:
            for m in SPAN.finditer(chunk):
                content = m.group(2).replace("\n", " ").replace("\\|", "|")
                if content.startswith(" ") and content.endswith(" ") and content.strip():
                    content = content[1:-1]
                spans.append((first + chunk.count("\n", 0, m.start()), content))
        para = []
    return spans


def _blank_spans(prose: str) -> str:
    """The prose with its code spans blanked, so `a[0](b)` in code is not a link."""
    return SPAN.sub(lambda m: re.sub(r"[^\n]", " ", m.group()), prose)


# --- 1. commands and flags --------------------------------------------------------------------

@cache
def _cli() -> tuple[dict[str, set[str]], set[str]]:
    """({subcommand: its option strings}, the top level's option strings) of mjgait's parser."""
    parser = cli.parser()
    (sub,) = [a for a in parser._subparsers._group_actions
              if isinstance(a, argparse._SubParsersAction)]
    return ({name: set(p._option_string_actions) for name, p in sub.choices.items()},
            set(parser._option_string_actions))


def _invocations(code: str) -> list[tuple[int, list[str]]]:
    """(line offset, arguments) of every `mjgait` (or `.venv/bin/mjgait`) in shell text: lines
    joined at a trailing backslash, commands split at &&, ||, | and ;, `time` and VAR=x skipped."""
    lines, buf, start = [], "", 0
    for i, line in enumerate(code.split("\n")):
        start = start if buf else i
        if line.endswith("\\"):
            buf += line[:-1] + " "
            continue
        lines.append((start, buf + line))
        buf = ""
    found = []
    for offset, line in lines:
        try:
            tokens = shlex.split(line, comments=True)
        except ValueError:  # an unclosed quote
            tokens = line.split()
        command = []
        for token in [*tokens, ";"]:
            if token in {"&&", "||", "|", ";"} or token.endswith(";"):
                command += [token.rstrip(";")] if token.endswith(";") and token != ";" else []
                while command and (command[0] in {"time", "env"} or re.match(r"\w+=", command[0])):
                    command.pop(0)
                if command and Path(command[0]).name == "mjgait":
                    found.append((offset, command[1:]))
                command = []
            else:
                command.append(token)
    return found


def _flags(args: list[str]) -> list[str]:
    """The flags among arguments: `[--seed N]`'s brackets, `=VALUE` and `a|b` alternatives off."""
    parts = (part.strip("[](){}…,").split("=")[0] for arg in args for part in arg.split("|"))
    return [p for p in parts if re.fullmatch(r"--?[A-Za-z][\w-]*", p)]


def command_problems(text: str, source: Path) -> list[str]:
    """`mjgait SUB ...` in inline code and shell blocks: a real subcommand, only its flags (of
    `a|b`: flags both have; of a placeholder `COMMAND`: flags every subcommand has)."""
    prose, blocks = _split(text)
    calls = [(n, args) for n, span in _spans(prose) for _, args in _invocations(span)]
    calls += [(start + offset, args) for lang, start, code in blocks if lang in SHELL
              for offset, args in _invocations(code)]
    subcommands, top = _cli()
    problems = []
    for n, args in calls:
        if not args:
            continue
        if args[0].startswith("-"):
            problems += [f"{_where(source, n)}: `mjgait` has no flag {flag}{_hint(flag, top)}"
                         for flag in _flags(args) if flag not in top]
            continue
        named = [sub for sub in args[0].split("|") if not sub.isupper()]
        unknown = [sub for sub in named if sub not in subcommands]
        problems += [f"{_where(source, n)}: `mjgait {sub}`: no such subcommand"
                     f"{_hint(sub, subcommands)}" for sub in unknown]
        if unknown:
            continue
        known = set.intersection(*(subcommands[sub] for sub in named or subcommands))
        problems += [f"{_where(source, n)}: `mjgait {args[0]}` has no flag {flag}"
                     f"{_hint(flag, known)}" for flag in _flags(args[1:]) if flag not in known]
    return problems


# --- 2. config keys ---------------------------------------------------------------------------

def _key_paths(data, prefix: str = ""):
    """Every key path (`optimiser.stages.method`) of nested mappings; a list's items sit under the
    list's own path."""
    if isinstance(data, list):
        for item in data:
            yield from _key_paths(item, prefix)
    elif isinstance(data, dict):
        for key, value in data.items():
            yield prefix + key
            yield from _key_paths(value, f"{prefix}{key}.")


def _template(cls) -> dict:
    """A config dataclass as nested mappings of its fields (a tuple of dataclasses as a list of
    one), so keys no built-in config sets (`stress.axes.name`) are known too."""
    hints = typing.get_type_hints(cls)
    out = {}
    for field in dataclasses.fields(cls):
        hint = hints[field.name]
        inner = next((h for h in (hint, *typing.get_args(hint)) if dataclasses.is_dataclass(h)),
                     None)
        out[field.name] = (None if inner is None else [_template(inner)]
                           if typing.get_origin(hint) is tuple else _template(inner))
    return out


@cache
def _config_keys() -> tuple[frozenset[str], frozenset[str]]:
    """(sections, key paths): the union over the built-in configs and the config dataclasses."""
    trees = [cfg.to_dict(cfg.load(name)) for name in cfg.builtin_names()] + [_template(cfg.Config)]
    sections = {key for tree in trees for key, value in tree.items() if isinstance(value, dict)}
    return frozenset(sections), frozenset(p for tree in trees for p in _key_paths(tree))


def _yaml_keys(node, prefix: str = ""):
    """(key path, line offset) of every key of a composed YAML node."""
    if isinstance(node, yaml.SequenceNode):
        for item in node.value:
            yield from _yaml_keys(item, prefix)
    elif isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            yield prefix + str(key.value), key.start_mark.line
            yield from _yaml_keys(value, f"{prefix}{key.value}.")


def config_key_problems(text: str, source: Path) -> list[str]:
    """Inline `section.key[.deeper]` (section a config section) and ```yaml config fragments
    (a top-level key a section) name only config keys."""
    sections, keys = _config_keys()
    prose, blocks = _split(text)
    found = [(n, span, re.sub(r"\[\d*\]", "", span)) for n, span in _spans(prose)
             if CONFIG_KEY.fullmatch(span) and span.split(".")[0] in sections
             and span.rsplit(".", 1)[-1] not in FILE_SUFFIXES]
    problems = []
    for lang, start, code in blocks:
        if lang not in {"yaml", "yml"}:
            continue
        try:
            nodes = list(yaml.compose_all(code))
        except yaml.YAMLError as err:
            problems.append(f"{_where(source, start)}: not valid YAML: {err}".replace("\n", " "))
            continue
        for node in nodes:
            if isinstance(node, yaml.MappingNode) and any(
                    str(k.value) in sections for k, _ in node.value):
                found += [(start + line, path, path) for path, line in _yaml_keys(node)]
    return problems + [f"{_where(source, n)}: `{shown}` is not a config key{_hint(path, keys)}"
                       for n, shown, path in found if path not in keys]


# --- 3. paths, modules, links and anchors -----------------------------------------------------

def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lowercase, punctuation but '-' and '_' dropped, ' ' → '-'."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def _anchors(text: str) -> set[str]:
    """The anchors of a document's headings, a repeated one numbered as GitHub does (x, x-1)."""
    seen, anchors = {}, set()
    for m in re.finditer(r"^ {0,3}#{1,6}[ \t]+(.*?)(?:[ \t]+#+)?[ \t]*$", _split(text)[0], re.M):
        slug = _slug(m.group(1))
        anchors.add(f"{slug}-{seen[slug]}" if slug in seen else slug)
        seen[slug] = seen.get(slug, 0) + 1
    return anchors


@cache
def _python_files() -> frozenset[str]:
    """The names of the repo's Python files."""
    return frozenset(p.name for d in ("mjgait", "benchmarks", "tests", ".ci", "examples")
                     for p in (ROOT / d).rglob("*.py")) | {p.name for p in ROOT.glob("*.py")}


def _exists(path: str) -> bool:
    """A repo path exists (a glob: matches something)."""
    return any(ROOT.glob(path)) if "*" in path else (ROOT / path).exists()


def _runnable(module: str) -> bool:
    """`python -m module` finds a file: module.py, or a package's __main__.py."""
    path = ROOT.joinpath(*module.split("."))
    return path.with_suffix(".py").is_file() or (path / "__main__.py").is_file()


def _lines(text: str, pattern: re.Pattern):
    """(line, match) of every match of pattern in text."""
    for m in pattern.finditer(text):
        yield text.count("\n", 0, m.start()) + 1, m


def path_problems(text: str, source: Path) -> list[str]:
    """In the prose (inline code too) and shell blocks, repo paths (`mjgait/...`, `benchmarks/`,
    `tests/`, `docs/`, `examples/`, `mjcf/`, `.ci/`) exist, a bare `X.py` is a file of the repo
    and `python -m mjgait.X` modules run; relative links and images reach a file and, with
    `#anchor`, a heading of it."""
    prose, blocks = _split(text)
    unlinked = LINK.sub(lambda m: re.sub(r"[^\n]", " ", m.group()), prose)
    problems = []
    for first, chunk in [(0, unlinked), *((start - 1, code) for lang, start, code in blocks
                                           if lang in SHELL)]:
        problems += [f"{_where(source, first + n)}: {m.group()} does not exist"
                     for n, m in _lines(chunk, REPO_PATH) if not _exists(m.group())]
        problems += [f"{_where(source, first + n)}: no file {m.group()} in the repo"
                     for n, m in _lines(chunk, BARE_PY) if m.group() not in _python_files()]
        problems += [f"{_where(source, first + n)}: `python -m {m.group(1)}`: no such module"
                     for n, m in _lines(chunk, MODULE_RUN) if not _runnable(m.group(1))]
    for n, m in _lines(_blank_spans(prose), LINK):
        target = m.group(1) or m.group(2)
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        file, _, anchor = unquote(target).partition("#")
        path = source.parent / file if file else source
        if file and not path.exists():
            problems.append(f"{_where(source, n)}: link {target}: no file {file}")
        elif anchor and path.suffix == ".md" and anchor.lower() not in _anchors(
                path.read_text(encoding="utf-8") if file else text):
            problems.append(f"{_where(source, n)}: link {target}: no heading #{anchor} in "
                            f"{path.name}")
    return problems


# --- 4. Python blocks and API names -----------------------------------------------------------

def _python_section(text: str) -> str:
    """The `## Python` section of a document ('' without one)."""
    parts = text.split("\n## Python\n", 1)
    return parts[1].split("\n## ", 1)[0] if len(parts) == 2 else ""


def _readme_example() -> str:
    """The one Python block under the README's `## Python` heading."""
    (code,) = re.findall(r"```python\n(.*?)```", _python_section(README.read_text()), flags=re.S)
    return code


def _python_blocks(text: str) -> list[tuple[int, str]]:
    """(line, code) of every ```python block."""
    return [(start, code) for lang, start, code in _split(text)[1] if lang in PYTHON]


def _run_here(text: str, source: Path) -> list[tuple[int, str]]:
    """The python blocks python_problems runs: all but the README's `## Python` block, which
    test_readme_example_runs_as_written runs and checks what it prints."""
    return [(start, code) for start, code in _python_blocks(text)
            if not (source == README and code in _python_section(text))]


def python_problems(text: str, source: Path) -> list[str]:
    """Every ```python block of `_run_here` exits 0, run alone in an empty folder."""
    problems = []
    for start, code in _run_here(text, source):
        with tempfile.TemporaryDirectory() as tmp:
            try:
                out = subprocess.run([sys.executable, "-c", code], cwd=tmp, capture_output=True,
                                     text=True, timeout=600)
            except subprocess.TimeoutExpired:
                problems.append(f"{_where(source, start)}: the python block ran over 600 s")
                continue
        if out.returncode != 0:
            last = (out.stderr.strip().splitlines() or ["no stderr"])[-1]
            problems.append(f"{_where(source, start)}: the python block exits {out.returncode}: "
                            f"{last}")
    return problems


def _documented_names(text: str) -> list[tuple[int, str]]:
    """(line, name) of `mjgait.NAME` (not a submodule, not `-m mjgait.X`, not `mjgait.X.Y`) and
    of `XResult` in a document."""
    text = MODULE_RUN.sub(lambda m: " " * len(m.group()), text)
    found = [(n, m.group(1)) for n, m in _lines(
        text, re.compile(r"(?<![\w./-])mjgait\.([A-Za-z]\w*)\b(?!\.\w)"))]
    found = [(n, name) for n, name in found
             if not ((PACKAGE / name).is_dir() or (PACKAGE / f"{name}.py").is_file())]
    return found + [(n, m.group(1)) for n, m in _lines(text, re.compile(r"`(\w+Result)`"))]


def name_problems(text: str, source: Path) -> list[str]:
    """The API names a document shows resolve on `import mjgait`, and `dir(mjgait)` lists them."""
    return [f"{_where(source, n)}: mjgait.{name} is not exported{_hint(name, dir(mjgait))}"
            for n, name in _documented_names(text)
            if not hasattr(mjgait, name) or name not in dir(mjgait)]


# --- the documents as they are ----------------------------------------------------------------

def _check_documents(check) -> None:
    """Fail listing every problem `check` finds in the documents, one a line."""
    problems = [p for doc in documents() for p in check(doc.read_text(encoding="utf-8"), doc)]
    if problems:
        pytest.fail(f"{len(problems)} problems:\n" + "\n".join(problems), pytrace=False)


def test_commands_name_real_subcommands_and_flags():
    _check_documents(command_problems)


def test_config_keys_exist():
    _check_documents(config_key_problems)


def test_paths_modules_links_and_anchors_exist():
    _check_documents(path_problems)


def test_python_blocks_run():
    """Every python block of the documents runs: all here but the README's `## Python` block,
    which test_readme_example_runs_as_written runs. Finding no block fails, and so does leaving
    out another."""
    left_out = {}
    for doc in documents():
        text = doc.read_text(encoding="utf-8")
        run = _run_here(text, doc)
        left_out |= {_where(doc, start): code for start, code in _python_blocks(text)
                     if (start, code) not in run}
    assert len(left_out) == 1, f"python blocks not run here: {sorted(left_out)}, not the " \
        "README's `## Python` block alone"
    assert list(left_out.values()) == [_readme_example()], sorted(left_out)
    _check_documents(python_problems)


def test_every_documented_name_is_exported_and_listed():
    """The names api.py's docstring and the documents show (`mjgait.NAME`, the result types)
    resolve on `import mjgait`, and `dir(mjgait)` lists them (a notebook's tab completion)."""
    from mjgait import api

    listed = set(re.findall(r"^    (\w+)\(", api.__doc__, flags=re.M))
    documented = listed | {name for doc in documents()
                           for _, name in _documented_names(doc.read_text(encoding="utf-8"))}
    assert {"build_library", "walk_schedule", "LibraryResult", "ScheduleResult"} <= documented
    assert listed <= set(dir(mjgait)) and all(hasattr(mjgait, name) for name in listed)
    assert set(mjgait.__all__) <= set(dir(mjgait))
    for name in mjgait.__all__:
        assert getattr(mjgait, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        mjgait.nope
    _check_documents(name_problems)


def test_readme_example_runs_as_written(tmp_path):
    pytest.importorskip("matplotlib")
    code = _readme_example()
    assert len(code.strip().splitlines()) <= 10
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.splitlines()
    J = float(re.match(r"J = ([\d.]+) N²·m²·s", lines[0]).group(1))
    assert J == pytest.approx(2430.31, rel=0.01) and "feasible: True" in lines[0]
    assert lines[1].startswith("walked True max |λ| = 0.7")
    folder = tmp_path / "runs" / "notebook"
    assert yaml.safe_load((folder / "sim.yaml").read_text())["summary"]["steps"] == 10
    figures = [p.name for p in sorted(folder.glob("fig*.png"))]
    assert ast.literal_eval(lines[2]) == figures + ["report.md"]
    written = cfg.load(folder / "config.yaml")
    assert written == cfg.load("rabbit")
    assert lines[3] == "SimulationResult" and "PASSED" in lines[4]


# --- each check catches its break -------------------------------------------------------------

PAGE = ROOT / "docs" / "synthetic.md"


def _lines_of(problems: list[str]) -> list[int]:
    """The line numbers of problems."""
    return [int(p.split(":")[1]) for p in problems]


def test_command_check_catches_a_bad_subcommand_and_flag():
    text = """Run `mjgait optimise rabbit --out runs/x [--seed N] [--force]`, or
`mjgait simulate runs/NAME [--perturb [P]] [--clock phase\\|time]
--basin R`; `mjgait` alone; `mjgait --help`; `pip install 'mjgait[report]'`; `mjgait
COMMAND --help`, `mjgait simulate|stress runs/NAME --force`; `mjgait simulate|stres --force`.

```bash
.venv/bin/mjgait run --out runs/a && time mjgait report runs/a  # a --comment
mjgait optimse --out runs/x
mjgait config rabbit | sed 's/a/b/' > p.yaml; mjgait stress runs/x \\
    --quick --fast
```

| `mjgait library [CONFIG] --out runs/NAME [--speed LO:HI:N] [--cluster ADDRESS]` | … |
| `mjgait stress runs/NAME [--require AXIS=VALUE …] [--seed=3]` | |
"""
    problems = command_problems(text, PAGE)
    assert _lines_of(problems) == [4, 13, 8, 9], problems
    assert "docs/synthetic.md:8: `mjgait optimse`: no such subcommand (did you mean optimise?)" \
        in problems
    assert "`mjgait stres`: no such subcommand (did you mean stress?)" in problems[0]
    assert "has no flag --fast" in problems[3] and "no flag --speed (did you mean --speeds?)" \
        in problems[1]


def test_config_check_catches_a_bad_key():
    text = """`simulation.kp`, `optimiser.stages[0].method`, `stress.axes[].name`,
`problem.boundry`; not keys: `gait.yaml`, `sim.npz`, `q1(0)`, `np.linalg`, `stress.yaml`,
`summary.checks`, `stress.AXES`, `stages[].contribution`, `simulation:`.

```yaml
simulation:
  kp: 100
  kdd: 10
optimiser:
  stages:
    - method: slsqp
      popsize: 5
```

```yaml
summary: {steps: 10}
```

```yaml
robot: [unclosed
```
"""
    problems = config_key_problems(text, PAGE)
    assert _lines_of(problems) == [20, 2, 8, 12], problems
    assert "`problem.boundry` is not a config key (did you mean problem.boundary?)" in problems[1]
    assert "`simulation.kdd`" in problems[2] and "`optimiser.stages.popsize`" in problems[3]


def test_path_check_catches_a_missing_path_and_a_bad_anchor(tmp_path):
    (tmp_path / "other.md").write_text("# Other page\n\n## Sub-section: `one`, two\n\n"
                                       "```bash\n# not a heading\n```\n## Sub-section: one, two\n")
    (tmp_path / "fig.png").write_bytes(b"")
    text = """# A heading (`x.y`)

`mjgait/cli.py`, `tests/test_docs.py::test_x`, mjgait/io/rrlog.py, `mjgait/configs/`,
`benchmarks/*.py`, `trajectory.py`; `mjgait/nowhere.py` and `nowhere_at_all.py`.
Run `python benchmarks/bench_optimise.py`, `python -m mjgait.io.rrlog RUN`, `python
benchmarks/nope.py`, `python -m mjgait.rrlog RUN`.

[a](other.md#sub-section-one-two), [b](other.md#sub-section-one-two-1), [c](#a-heading-xy),
![img](fig.png), [web](https://example.com/x#y), [d](other.md#not-a-heading), [e](#gone),
![img](missing.png), `[f](gone.md)` is code.

[ref]: other.md#other-page

```bash
.ci/install && .ci/nope
```
"""
    problems = path_problems(text, tmp_path / "page.md")
    assert _lines_of(problems) == [4, 6, 4, 6, 15, 9, 9, 10], problems
    assert [p.split(": ", 1)[1] for p in problems] == [
        "mjgait/nowhere.py does not exist", "benchmarks/nope.py does not exist",
        "no file nowhere_at_all.py in the repo", "`python -m mjgait.rrlog`: no such module",
        ".ci/nope does not exist",
        "link other.md#not-a-heading: no heading #not-a-heading in other.md",
        "link #gone: no heading #gone in page.md", "link missing.png: no file missing.png"]


def test_python_check_catches_a_failing_block():
    text = ("```python\nimport os\nassert not os.listdir()\n```\n\n"
            "```python\nimport sys\nsys.exit('broken')\n```\n\n```bash\nfalse\n```\n")
    problems = python_problems(text, PAGE)
    assert problems == ["docs/synthetic.md:7: the python block exits 1: broken"]


def test_name_check_catches_an_unexported_name():
    text = ("`mjgait.load_config`, `mjgait.nope`, mjgait.config, `mjgait.io.rrlog`,\n"
            "`python -m mjgait.rrlog`, `GaitResult`, `NopeResult`, docs/mjgait.png\n")
    assert _lines_of(problems := name_problems(text, PAGE)) == [1, 2], problems
    assert "mjgait.nope is not exported" in problems[0] and "NopeResult" in problems[1]
