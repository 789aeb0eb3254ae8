"""The import graph of the hemo_fmu package, drawn from the code with `ast`.

Every `import` and `from ... import` in every module counts, at module level or inside a
function (a lazy import is still a dependency: it only moves the moment it bites). An
import of a package counts as an import of its `__init__`; `from pkg import name` counts as
an import of the submodule `pkg.name` when there is one, else of `pkg`.

    python tools/import_graph.py [SRC_DIR]      # prints the edges and the cycles

`import_graph()` and `cycles()` are what tests/test_layers.py checks.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGE = "hemo_fmu"


def package_modules(src: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the package under `src`."""
    modules = {}
    for path in sorted((src / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def _absolute(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute target of a relative import `from <level dots><name> import ...`."""
    if level == 0:
        return name or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[:len(base) - (level - 1)] if level > 1 else base
    return ".".join(base + ([name] if name else []))


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package modules that `module` (file `path`) imports, anywhere in its code."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _absolute(module, is_package, node.level, node.module)
            targets = []
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                targets.append(sub if sub in modules else target)
        else:
            continue
        for target in targets:
            # `import a.b.c` binds a and loads a.b.c: the deepest package module named
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != module:
                found.add(target)
    return found


def import_graph(src: Path) -> dict[str, set[str]]:
    """Module -> the package modules it imports."""
    modules = package_modules(src)
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in sorted(graph.get(node, ())):
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(components)


def main(argv: list[str]) -> int:
    src = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1] / "src"
    graph = import_graph(src)
    short = lambda name: name.removeprefix(PACKAGE + ".") if name != PACKAGE else PACKAGE  # noqa: E731
    for module in sorted(graph):
        targets = ", ".join(short(t) for t in sorted(graph[module]))
        print(f"{short(module)} -> {targets}" if targets else f"{short(module)}")
    found = cycles(graph)
    print(f"\n{len(found)} cycle(s)")
    for component in found:
        print("  " + " <-> ".join(short(m) for m in component))
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
