"""The floor plan: imports flow one way, at every level, and nothing reaches into another module.

Every module's imports are read from its syntax tree, function-level ones included. A loop among
modules, or among the subpackages (a module's row is its subpackage; the top-level modules are
rows of their own), fails; so does a private name (`_x`) taken from another module, by
`from m import _x` or by `m._x`, in mjgait or in the benchmarks and examples, and a benchmark
that assigns to another module's attribute (a monkeypatch). Each subpackage's `__init__` states
its question in its docstring's first line.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PACKAGE = ROOT / "mjgait"


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports(path: Path, known: set[str]) -> list[tuple[str, str | None, int]]:
    """(module imported, name taken from it or None, line) for every import in `path`: a name
    taken from a package that is itself a module (`from mjgait.sim import control`) counts as
    that module."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, None, node.lineno) for a in node.names if a.name.startswith("mjgait")]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0 \
                and node.module.startswith("mjgait"):
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                out.append((sub, None, node.lineno) if sub in known
                           else (node.module, a.name, node.lineno))
    return out


def aliases(path: Path, known: set[str]) -> dict[str, str]:
    """Local names bound to mjgait modules in `path` (`from mjgait.sim import control as ctl`)."""
    names = {}
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("mjgait"):
            for a in node.names:
                if f"{node.module}.{a.name}" in known:
                    names[a.asname or a.name] = f"{node.module}.{a.name}"
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name in known and a.asname:
                    names[a.asname] = a.name
    return names


def graph() -> dict[str, set[str]]:
    mods = modules()
    return {name: {m for m, _, _ in imports(path, set(mods)) if m in mods and m != name}
            for name, path in mods.items()}


def row(module: str) -> str:
    """A module's subpackage (mjgait.sim), or the module itself for top-level ones."""
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else module


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One loop of the directed graph, as its nodes in order, or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(edges):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_find_cycle_finds_a_loop_and_only_a_loop():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_import_loop_among_modules():
    cycle = find_cycle(graph())
    assert cycle is None, "import loop: " + " → ".join(cycle)


def test_no_import_loop_among_subpackages():
    edges: dict[str, set[str]] = {}
    for module, targets in graph().items():
        if module == "mjgait":  # the package's __init__ re-exports the API lazily
            continue
        edges.setdefault(row(module), set()).update(
            row(t) for t in targets if row(t) != row(module) and t != "mjgait")
    cycle = find_cycle(edges)
    assert cycle is None, "subpackage loop: " + " → ".join(cycle)


def private_uses(path: Path, known: set[str]) -> list[str]:
    """`from m import _x` and `m._x` in `path` where m is another mjgait module."""
    own = module_name(path) if path.is_relative_to(PACKAGE) else None
    found = [f"{path.relative_to(ROOT)}:{line}: {name} from {mod}"
             for mod, name, line in imports(path, known)
             if name and name.startswith("_") and mod != own]
    local = aliases(path, known)
    for node in ast.walk(ast.parse(path.read_text())):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in local and local[node.value.id] != own
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value.id}.{node.attr}")
    return found


def scripts() -> list[Path]:
    return sorted([*PACKAGE.rglob("*.py"), *(ROOT / "benchmarks").glob("*.py"),
                   *(ROOT / "examples").glob("*.py")])


def test_no_private_name_crosses_modules():
    known = set(modules())
    found = [line for path in scripts() for line in private_uses(path, known)]
    assert not found, "private names used across modules:\n" + "\n".join(found)


def test_benchmarks_do_not_monkeypatch():
    known = set(modules())
    found = []
    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        local = aliases(path, known)
        for node in ast.walk(ast.parse(path.read_text())):
            targets = node.targets if isinstance(node, ast.Assign) else []
            for t in targets:
                base = t
                while isinstance(base, ast.Attribute):
                    base = base.value
                if isinstance(t, ast.Attribute) and isinstance(base, ast.Name) \
                        and base.id in local:
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(t)} = …")
    assert not found, "benchmarks patch modules:\n" + "\n".join(found)


def test_checks_catch_breaks(tmp_path):
    """The private-name check sees both spellings (a check that cannot fail checks nothing)."""
    bad = tmp_path / "bad.py"
    bad.write_text("from mjgait.design import optimise as op\nfrom mjgait.sim.simulate import _Log\n"
                   "op._local_solve()\n")
    global ROOT
    root, ROOT = ROOT, tmp_path
    try:
        found = private_uses(bad, {"mjgait.design.optimise", "mjgait.sim.simulate"})
    finally:
        ROOT = root
    assert len(found) == 2, found


SUBPACKAGES = sorted(p.parent for p in PACKAGE.glob("*/__init__.py") if p.parent.name != "configs")


@pytest.mark.parametrize("folder", SUBPACKAGES, ids=lambda p: p.name)
def test_subpackage_states_its_question(folder):
    doc = ast.get_docstring(ast.parse((folder / "__init__.py").read_text()))
    assert doc and doc.splitlines()[0].rstrip().endswith("?"), \
        f"mjgait/{folder.name}/__init__.py: the docstring's first line should be its question"
