"""The layout's rules, checked from the import graph (read from the sources, nothing run).

* No import cycle anywhere in ``rings_payload`` and ``firmware_model``, counting imports made
  inside functions too (a local import that dodges a cycle is still a cycle).
* The correlator reads only the recordings: nothing it imports, directly or through other
  modules, belongs to the emulator or the scenario (``truth.h5`` lives in the emulator).
* The recordings' package knows nothing of the emulator or the scenario either.
* ``firmware_model`` is pure: it imports nothing of ``rings_payload``.
* No module over 400 lines, nor over 300 lines of code (docstrings, comments and blank
  lines not counted), unless its docstring says why (a line ``Size: ...``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rings_payload", "firmware_model")
MAX_LINES = 400
MAX_CODE_LINES = 300


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = p
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Project modules that module ``name`` imports (``from a import b``: the module
    ``a.b`` where that is a module, else ``a``)."""
    is_pkg = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in MODULES else mod
                       for a in node.names]
        else:
            continue
        out |= {t for t in targets if t in MODULES and t != name}
    return out


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _closure(name: str) -> set[str]:
    seen, todo = set(), [name]
    while todo:
        for m in GRAPH[todo.pop()]:
            if m not in seen:
                seen.add(m)
                todo.append(m)
    return seen


def _cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read():
    # a reader that saw no imports would pass every rule below
    assert len(MODULES) > 60
    assert "rings_payload.correlator.inputs" in GRAPH["rings_payload.correlator.pipeline"]
    assert "rings_payload.recording.reader" in _closure("rings_payload.correlator.pipeline")
    assert "rings_payload.emulator.model" in _closure("rings_payload.emulator.session")


def test_no_import_cycle():
    assert _cycles() == []


def test_the_cycle_finder_finds_a_cycle(monkeypatch):
    monkeypatch.setitem(GRAPH, "rings_payload.errors", {"rings_payload.util.atomic"})
    assert ["rings_payload.errors", "rings_payload.util.atomic"] in _cycles()


@pytest.mark.parametrize("package, forbidden", [
    ("rings_payload.correlator", ("rings_payload.emulator", "rings_payload.scenario")),
    ("rings_payload.recording", ("rings_payload.emulator", "rings_payload.scenario")),
    ("firmware_model", ("rings_payload",)),
])
def test_what_a_package_may_not_reach(package, forbidden):
    bad = {}
    for name in MODULES:
        if name == package or name.startswith(package + "."):
            reached = sorted(m for m in _closure(name) if m.startswith(forbidden))
            if reached:
                bad[name] = reached
    assert bad == {}, f"{package} must not import {forbidden} (directly or not): {bad}"


def code_lines(text: str) -> int:
    """Lines of code of a module: not blank, not only a comment, not inside a docstring."""
    tree = ast.parse(text)
    doc_lines = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(body, list) and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            doc_lines.update(range(body[0].lineno, body[0].end_lineno + 1))
    return sum(1 for i, line in enumerate(text.splitlines(), 1)
               if line.strip() and not line.strip().startswith("#") and i not in doc_lines)


def test_code_lines_counts_code_only():
    text = '"""Doc\n\nmore."""\n\n# c\nx = 1\n\n\ndef f():\n    """Doc."""\n    return x\n'
    assert code_lines(text) == 3


def test_modules_are_small_or_say_why():
    long = {}
    for name, path in MODULES.items():
        text = path.read_text(encoding="utf-8")
        n, total = code_lines(text), text.count("\n")
        doc = ast.get_docstring(ast.parse(text)) or ""
        if (n > MAX_CODE_LINES or total > MAX_LINES) and "Size:" not in doc:
            long[name] = (total, n)
    assert long == {}, (f"modules over {MAX_LINES} lines or {MAX_CODE_LINES} lines of code "
                        f"without a 'Size:' reason (lines, code lines): {long}")


def test_every_module_says_what_it_is():
    missing = [name for name, path in MODULES.items()
               if not ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))]
    assert missing == []


def test_every_public_function_and_class_is_documented():
    """Public (no leading underscore) functions, classes and methods have docstrings (the
    numpydoc sections are for review to judge; their examples run as doctests)."""
    bare = []
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.FunctionDef | ast.ClassDef)
                    and not node.name.startswith("_") and not ast.get_docstring(node)):
                bare.append(f"{name}:{node.lineno}:{node.name}")
    assert bare == []


def test_one_conftest():
    """The tests import helpers with ``from conftest import ...``; pytest registers every
    conftest.py under that one module name, so a second one (tests/<pkg>/conftest.py)
    replaces the first for every test file collected after it."""
    found = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "tests").rglob("conftest.py"))
    assert found == ["tests/conftest.py"], found


def test_test_module_names_are_unique():
    """Test folders have no ``__init__.py``, so pytest imports each test file under its bare
    name (rootdir-relative "prepend" import mode); two files of the same name in different
    folders stop collection with "import file mismatch" on a clean checkout."""
    names: dict[str, list[str]] = {}
    for path in (ROOT / "tests").rglob("*.py"):
        names.setdefault(path.name, []).append(path.relative_to(ROOT).as_posix())
    assert {n: p for n, p in names.items() if len(p) > 1} == {}
