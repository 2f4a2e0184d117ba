"""A mutation score for the core: how many small breaks of each module its tests catch.

    python benchmarks/mutation.py [MODULE …] [--jobs N] [--timeout S] [--lines A-B,…] [--list]

A small AST mutator of our own (mutmut and cosmic-ray rewrite whole files and cannot see into
numba's compiled code; the modules here are plain Python): each mutant changes one node of a
module (below) and is run against that module's tests (TESTS, `pytest -x -n 0`) in a copy of the
repository of its own; it is killed when they fail or time out. Per module it prints the mutants,
the share killed, and every survivor (line, what changed) to judge: an equivalent mutant, or a
test to write. Mutations:
  comparisons  < ↔ <=, > ↔ >=, == ↔ !=, is ↔ is not, in ↔ not in
  arithmetic   + ↔ −, * ↔ /, ** → *, // → /
  booleans     and ↔ or, `not x` → x, True ↔ False
  numbers      an int n → n + 1, a float x → 2x (0.0 → 1.0)
  calls        max ↔ min, abs(x) → x, any ↔ all
Docstrings, lines outside RANGES where a module has them, and lines marked `# pragma: no
mutate` (mutmut's mark: settings whose value only conditions a solve, each with its reason beside
it) are left alone; the excluded lines are counted in the printout.
"""

from __future__ import annotations

import argparse
import ast
import concurrent.futures as cf
import copy
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).parents[1]
TESTS = {  # module → the tests that judge it (fast ones: each mutant runs them)
    "mjgait/physics/impact.py": ["tests/test_model.py", "tests/test_derivatives.py"],
    "mjgait/design/constraints.py": ["tests/test_constraints.py", "tests/test_derivatives.py"],
    "mjgait/sim/metrics.py": ["tests/test_verdict.py", "tests/test_recovery.py"],
    "mjgait/sim/regulator.py": ["tests/test_regulator.py", "tests/test_lift.py"],
    "mjgait/sim/lift.py": ["tests/test_lift.py"],
    "mjgait/campaigns/stress.py": ["tests/test_verdict.py", "tests/test_recovery.py"],
}
RANGES = {  # module → (first, last) lines mutated: the campaign's boundary search alone
    "mjgait/campaigns/stress.py": ("def passes(", "def magnitude_cases("),
}
_COMPARE = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt,
            ast.Eq: ast.NotEq, ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is,
            ast.In: ast.NotIn, ast.NotIn: ast.In}
_BINARY = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
           ast.Pow: ast.Mult, ast.FloorDiv: ast.Div}
_CALLS = {"max": "min", "min": "max", "any": "all", "all": "any"}


@dataclass(frozen=True)
class Mutant:
    module: str
    index: int  # the index-th mutable node of the module (walk order)
    line: int
    what: str


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring nodes (left alone)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


def _changes(node: ast.AST):
    """The ways to mutate `node`: (description, function that mutates a copy of it in place)."""
    if isinstance(node, ast.Compare):
        for i, op in enumerate(node.ops):
            if type(op) in _COMPARE:
                new = _COMPARE[type(op)]

                def f(n, i=i, new=new):
                    n.ops[i] = new()
                yield f"{type(op).__name__} → {new.__name__}", f
    elif isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        new = _BINARY[type(node.op)]

        def f(n, new=new):
            n.op = new()
        yield f"{type(node.op).__name__} → {new.__name__}", f
    elif isinstance(node, ast.BoolOp):
        new = ast.Or if isinstance(node.op, ast.And) else ast.And

        def f(n, new=new):
            n.op = new()
        yield f"{type(node.op).__name__} → {new.__name__}", f
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.Not, ast.USub)):
        yield f"drop {type(node.op).__name__}", "unwrap"
    elif isinstance(node, ast.Constant) and type(node.value) in (bool, int, float):
        v = node.value
        new = (not v) if isinstance(v, bool) else v + 1 if isinstance(v, int) else (2 * v or 1.0)

        def f(n, new=new):
            n.value = new
        yield f"{v!r} → {new!r}", f
    elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        name = node.func.id
        if name in _CALLS:
            def f(n, new=_CALLS[name]):
                n.func.id = new
            yield f"{name} → {_CALLS[name]}", f
        elif name == "abs" and len(node.args) == 1:
            yield "drop abs", "unwrap"


def _lines(module: str, source: str) -> tuple[int, int]:
    if module not in RANGES:
        return 1, len(source.splitlines())
    first, last = RANGES[module]
    lines = source.splitlines()
    a = next(i for i, s in enumerate(lines, 1) if s.startswith(first))
    b = next(i for i, s in enumerate(lines, 1) if s.startswith(last))
    return a, b - 1


PRAGMA = "# pragma: no mutate"


def _marked(source: str) -> set[int]:
    """The lines marked PRAGMA."""
    return {i for i, line in enumerate(source.splitlines(), 1) if PRAGMA in line}


def _mutable(node, skip: set[int], marked: set[int], lo: int, hi: int) -> bool:
    return (id(node) not in skip and hasattr(node, "lineno") and lo <= node.lineno <= hi
            and node.lineno not in marked)


def mutants(module: str, root: Path = ROOT) -> list[Mutant]:
    source = (root / module).read_text()
    tree = ast.parse(source)
    skip, (lo, hi), marked = _docstrings(tree), _lines(module, source), _marked(source)
    out, index = [], 0
    for node in ast.walk(tree):
        if not _mutable(node, skip, marked, lo, hi):
            continue
        for what, _ in _changes(node):
            out.append(Mutant(module, index, node.lineno, what))
            index += 1
    return out


class _Apply(ast.NodeTransformer):
    """Apply the `index`-th change of the walk order (as `mutants` counts them)."""

    def __init__(self, module: str, index: int, source: str, tree: ast.AST):
        self.target, self.count = index, 0
        self.skip, (self.lo, self.hi) = _docstrings(tree), _lines(module, source)
        self.marked = _marked(source)
        self.order = [n for n in ast.walk(tree)]  # counted in ast.walk's order, as `mutants`
        self.done = False

    def run(self, tree):
        for node in self.order:
            if not _mutable(node, self.skip, self.marked, self.lo, self.hi):
                continue
            for _, f in _changes(node):
                if self.count == self.target:
                    self._mutate(tree, node, f)
                    return tree
                self.count += 1
        raise IndexError(self.target)

    def _mutate(self, tree, node, f):
        if f != "unwrap":
            f(node)
            return
        inner = node.operand if isinstance(node, ast.UnaryOp) else node.args[0]
        for parent in ast.walk(tree):
            for field, value in ast.iter_fields(parent):
                if value is node:
                    setattr(parent, field, inner)
                elif isinstance(value, list) and any(v is node for v in value):
                    value[[v is node for v in value].index(True)] = inner


def mutated_source(m: Mutant, source: str) -> str:
    """`source` (the module's, as `mutants` read it) with mutant `m` applied."""
    tree = ast.parse(source)
    tree = _Apply(m.module, m.index, source, tree).run(tree)
    return ast.unparse(ast.fix_missing_locations(tree))


def _copy(where: Path) -> Path:
    """A copy of the repository's package, tests and the documents they read in `where` (its
    numba cache kept)."""
    for name in ("mjgait", "tests", "docs", "README.md", "pyproject.toml"):
        src = ROOT / name
        (shutil.copytree if src.is_dir() else shutil.copy2)(src, where / name)
    return where


def _tests(where: Path, module: str, timeout: float) -> subprocess.CompletedProcess:
    """`module`'s tests in the copy `where` (TimeoutExpired past `timeout`)."""
    return subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-n", "0", "-p",
                           "no:cacheprovider", *TESTS[module]], cwd=where,
                          env={**os.environ, "PYTHONPATH": str(where)}, capture_output=True,
                          text=True, timeout=timeout)


def _clean(where: Path, module: str, timeout: float) -> None:
    """The unmutated module's tests pass in the copy, or nothing it kills would mean anything."""
    out = _tests(where, module, timeout)
    if out.returncode != 0:
        raise SystemExit(f"mutation: {module}'s tests fail unmutated in the copy:\n"
                         f"{out.stdout[-2000:]}")


def _run(m: Mutant, copies: "cf.Queue", timeout: float) -> tuple[Mutant, bool, float]:
    where = copies.get()
    try:
        target = where / m.module
        original = target.read_text()
        target.write_text(mutated_source(m, original))
        start = time.monotonic()
        try:
            killed = _tests(where, m.module, timeout).returncode != 0
        except subprocess.TimeoutExpired:
            killed = True
        target.write_text(original)
        return m, killed, time.monotonic() - start
    finally:
        copies.put(where)


def _selected(ms: list[Mutant], lines: str | None) -> list[Mutant]:
    """The mutants on `lines` ("A-B,C,…"), or all of them."""
    if not lines:
        return ms
    wanted = set()
    for part in lines.split(","):
        a, _, b = part.partition("-")
        wanted.update(range(int(a), int(b or a) + 1))
    return [m for m in ms if m.line in wanted]


def _progress(module: str, done: int, n: int, killed: int, start: float) -> None:
    elapsed = time.monotonic() - start
    print(f"  {module}: {done}/{n} run, {killed} killed, {elapsed:.0f} s, about "
          f"{elapsed / done * (n - done):.0f} s left", file=sys.stderr, flush=True)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("modules", nargs="*", default=list(TESTS))
    parser.add_argument("--jobs", type=int, default=2, help="mutants run at once (a copy each)")
    parser.add_argument("--timeout", type=float, default=300.0, help="s a mutant's tests may run")
    parser.add_argument("--lines", help="only the mutants on these lines, e.g. 40-60,72")
    parser.add_argument("--list", action="store_true", help="list the mutants, run nothing")
    args = parser.parse_args(argv)
    for module in args.modules:
        if module not in TESTS:
            raise SystemExit(f"mutation: {module!r} is not one of {', '.join(TESTS)}")
    import queue

    with tempfile.TemporaryDirectory() as tmp:
        copies, snapshot = queue.Queue(), ROOT  # the copies' sources once made: an edit to
        if not args.list:                       # the repository meanwhile is not seen
            for j in range(args.jobs):
                (Path(tmp) / str(j)).mkdir()
                copies.put(_copy(Path(tmp) / str(j)))
            snapshot = Path(tmp) / "0"
        for module in args.modules:
            ms = _selected(mutants(module, snapshot), args.lines)
            if args.list:
                for m in ms:
                    print(f"{module}:{m.line}: {m.what}")
                continue
            start, results = time.monotonic(), []
            _clean(snapshot, module, args.timeout)
            with cf.ThreadPoolExecutor(args.jobs) as pool:
                for result in pool.map(lambda m: _run(m, copies, args.timeout), ms):
                    results.append(result)
                    if len(results) % 10 == 0:
                        _progress(module, len(results), len(ms),
                                  sum(k for _, k, _ in results), start)
            killed = sum(k for _, k, _ in results)
            excluded = len(_marked((snapshot / module).read_text()))
            print(f"{module}: {killed}/{len(ms)} mutants killed ({killed / max(len(ms), 1):.1%}), "
                  f"{time.monotonic() - start:.0f} s, {excluded} lines marked no mutate, "
                  f"tests {' '.join(TESTS[module])}", flush=True)
            for m, k, _ in results:
                if not k:
                    print(f"  survived {module}:{m.line}: {m.what}", flush=True)


if __name__ == "__main__":
    main()
