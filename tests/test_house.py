"""The rules of the house, read from the source: no module over 300 lines, no function over 60,
no import circle among twoview_cli's modules (top-level, function-level and TYPE_CHECKING
imports alike), and the README's layout drawing names every module of every package."""

import ast
import functools
import re
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "twoview_cli"
MAX_MODULE_LINES, MAX_FUNCTION_LINES = 300, 60


@functools.cache
def modules() -> dict[str, tuple[Path, bool, ast.Module]]:
    """Dotted name -> (file, is a package, its syntax tree) for every module of twoview_cli."""
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = list(p.relative_to(ROOT).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        name = ".".join(parts[:-1] if is_package else parts)
        out[name] = (p, is_package, ast.parse(p.read_text()))
    return out


def imported(name: str, is_package: bool, node: ast.AST, known: dict) -> list[str]:
    """The twoview_cli modules an import statement in module ``name`` runs."""
    if isinstance(node, ast.Import):
        targets = [a.name for a in node.names]
    else:
        if node.level:
            base = name.split(".") if is_package else name.split(".")[:-1]
            base = base[:len(base) - node.level + 1]
            module = ".".join(base + ([node.module] if node.module else []))
        else:
            module = node.module or ""
        targets = [module] + [f"{module}.{a.name}" for a in node.names
                              if f"{module}.{a.name}" in known]
    out = []
    for t in targets:                      # importing a.b.c runs a.b's __init__ too
        parts = t.split(".")
        out += [".".join(parts[:i]) for i in range(2, len(parts) + 1)]
    return [m for m in out if m in known and m != name and not name.startswith(m + ".")]


def import_graph() -> dict[str, set[str]]:
    known = modules()
    graph = defaultdict(set)
    for name, (_, is_package, tree) in known.items():
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                graph[name].update(imported(name, is_package, node, known))
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, out, counter = {}, {}, set(), [], [], 0
    for start in list(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1:
                    out.append(sorted(component))
    return out


class TestSizes:
    def test_no_module_over_300_lines(self):
        long = {str(p.relative_to(ROOT)): n for p, _, _ in modules().values()
                if (n := p.read_text().count("\n")) > MAX_MODULE_LINES}
        assert not long, long

    def test_no_function_over_60_lines(self):
        long = {}
        for p, _, tree in modules().values():
            for node in ast.walk(tree):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    n = node.end_lineno - node.lineno + 1
                    if n > MAX_FUNCTION_LINES:
                        long[f"{p.relative_to(ROOT)}:{node.name}"] = n
        assert not long, long


class TestImportGraph:
    def test_no_import_circle(self):
        assert cycles(import_graph()) == []

    def test_a_circle_is_found(self):
        """The check itself: a circle through two modules and one through a package's
        __init__ are both reported."""
        graph = defaultdict(set, {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}})
        assert cycles(graph) == [["a", "b", "c"]]
        known = {"twoview_cli": 0, "twoview_cli.p": 0, "twoview_cli.p.m": 0, "twoview_cli.q": 0}
        node = ast.parse("from ..q import x").body[0]
        assert imported("twoview_cli.p.m", False, node, known) == ["twoview_cli.q"]
        node = ast.parse("from .p.m import f").body[0]
        assert imported("twoview_cli.q", False, node, known) == ["twoview_cli.p",
                                                                 "twoview_cli.p.m"]

    def test_the_graph_sees_function_level_imports(self):
        graph = import_graph()
        assert "twoview_cli.reconstruction.linking" in graph["twoview_cli.cli.batch"]


class TestReadmeLayout:
    def test_every_module_is_drawn(self):
        text = (ROOT / "README.md").read_text()
        block = text[text.index("## Layout"):]
        block = block[block.index("```\n") + 4:]
        block = block[:block.index("```")]
        entries, current = defaultdict(str), ""
        for line in block.splitlines()[1:]:
            head = re.match(r"  (\w+)/\s", line)
            if head:
                current = head.group(1)
            elif not line.startswith("   "):
                current = ""                       # a line of modules at the package root
            entries[current] += " " + line
        missing = {}
        for package in [""] + sorted(p.name for p in PACKAGE.iterdir()
                                     if (p / "__init__.py").exists()):
            words = set(re.findall(r"\w+", entries.get(package, "")))
            names = {p.stem for p in (PACKAGE / package).glob("*.py") if p.stem != "__init__"}
            gone = sorted(n for n in names - words
                          if not (n.startswith("fig") and "fig*.py" in entries[package]))
            if gone:
                missing[package or "twoview_cli"] = gone
        assert not missing, missing
