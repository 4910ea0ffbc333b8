"""Counts of the import graph of ``src/metamemory``, function-local imports included.

Prints what issue 22's targets name:

- **circles**: the strongly connected parts of the module graph (each a set of modules that import
  each other round, however long the way), and the same over the layer units (a top-level package
  or module of ``metamemory``);
- **upward arrows**: imports from a module to one in a higher layer, or between independent
  siblings of one layer, read from the ``layers`` contract in ``pyproject.toml``
  (``[tool.importlinter]``); those that the contract lets through with ``ignored_imports`` (the
  known debt ``docs/ARCHITECTURE.md`` lists) are counted apart;
- **private reach-ins**: ``from M import _name`` and reads ``M._name`` of a module ``M`` by
  another (a private module ``pkg._m`` is private to ``pkg``); dunders are not private.

The graph is grimp's (the library under ``lint-imports``), which reads every import statement,
inside functions and ``if TYPE_CHECKING:`` blocks too. It prints; it exits non-zero only when
grimp is missing (``pip install -e '.[dev]'``) — ``lint-imports`` is what fails CI on an upward
arrow.

    python benchmarks/import_graph.py           # counts
    python benchmarks/import_graph.py --list    # and every circle, arrow and reach-in
"""

from __future__ import annotations

import argparse
import ast
import sys
import tomllib
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "metamemory"


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan's, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    part = []
                    while True:
                        top = stack.pop()
                        on_stack.discard(top)
                        part.append(top)
                        if top == node:
                            break
                    if len(part) > 1:
                        found.append(sorted(part))
            elif child not in index:
                index[child] = low[child] = counter
                counter += 1
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return sorted(found, key=lambda p: (-len(p), p))


def module_graph() -> dict[str, set[str]]:
    """Each module of the package and the modules of the package it imports (grimp's graph)."""
    import grimp

    graph = grimp.build_graph(PACKAGE, cache_dir=None)
    return {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}


def unit(module: str) -> str:
    """The layer unit of ``module``: ``metamemory.<top>`` (the package root is its own unit)."""
    return ".".join(module.split(".")[:2])


def read_layers(pyproject: Path) -> tuple[list[list[str]], list[bool], set[tuple[str, str]]]:
    """The layers contract's layers (highest first, each a list of units), whether each layer's
    siblings are independent, and its ``ignored_imports`` pairs."""
    config = tomllib.loads(pyproject.read_text())["tool"]["importlinter"]
    contract = next(c for c in config["contracts"] if c["type"] == "layers")
    containers = contract.get("containers", [])
    prefix = f"{containers[0]}." if containers else ""
    layers, independent = [], []
    for raw in contract["layers"]:
        sep = ":" if ":" in raw else "|"
        layers.append([prefix + part.strip() for part in raw.split(sep)])
        independent.append(sep == "|" and len(layers[-1]) > 1)
    ignored = set()
    for line in contract.get("ignored_imports", contract.get("ignored_imports", [])):
        a, b = (s.strip() for s in line.split("->"))
        ignored.add((a, b))
    return layers, independent, ignored


def upward_arrows(
    graph: dict[str, set[str]], layers: list[list[str]], independent: list[bool]
) -> list[tuple[str, str]]:
    """Imports that point up the layers (or across independent siblings of one layer)."""
    where: dict[str, tuple[int, str]] = {}
    for rank, layer in enumerate(layers):
        for name in layer:
            where[name] = (len(layers) - rank, name)
    # the package root re-exports the façade: it stands where metamemory.memory stands
    if PACKAGE not in where and f"{PACKAGE}.memory" in where:
        where[PACKAGE] = where[f"{PACKAGE}.memory"]

    def place(module: str) -> tuple[int, str] | None:
        return where.get(module) if module == PACKAGE else where.get(unit(module))

    arrows = []
    for importer, imported in ((a, b) for a, bs in graph.items() for b in bs):
        pa, pb = place(importer), place(imported)
        if pa is None or pb is None or pa[1] == pb[1]:
            continue
        same_layer = pa[0] == pb[0]
        if pb[0] > pa[0] or (same_layer and independent[len(layers) - pa[0]]):
            arrows.append((importer, imported))
    return sorted(arrows)


def _module_name(path: Path, src: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(src).with_suffix("").parts)
    is_package = parts[-1] == "__init__"
    if is_package:
        parts.pop()
    return ".".join(parts), is_package


def _resolve(module: str, is_package: bool, level: int, name: str | None) -> str:
    if not level:
        return name or ""
    base = module.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _owner_allows(importer: str, target: str) -> bool:
    """Whether ``importer`` may use ``target`` (a dotted name whose last part is private)."""
    owner = target.rsplit(".", 1)[0]
    return importer == owner or importer.startswith(owner + ".")


def private_reach_ins(src: Path, modules: Iterable[str]) -> list[tuple[str, str, int]]:
    """(importer, private name, line) for each import or module-attribute read of another
    module's private name."""
    known = set(modules)
    found = []
    for path in sorted((src / PACKAGE).rglob("*.py")):
        module, is_package = _module_name(path, src)
        tree = ast.parse(path.read_text(), str(path))
        aliases: dict[str, str] = {}  # a local name -> the package module it is bound to
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                source = _resolve(module, is_package, node.level, node.module)
                if not source.startswith(PACKAGE):
                    continue
                for alias in node.names:
                    target = f"{source}.{alias.name}"
                    if target in known:
                        aliases[alias.asname or alias.name] = target
                    if _is_private(alias.name) and not _owner_allows(module, target):
                        found.append((module, target, node.lineno))
                    elif target in known and not _owner_allows(module, target):
                        found.extend(_private_parts(module, target, node.lineno))
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith(PACKAGE):
                        aliases[alias.asname or alias.name] = alias.name
                        found.extend(_private_parts(module, alias.name, node.lineno))
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and _is_private(node.attr):
                base = _dotted(node.value)
                target = aliases.get(base or "") or (base if base in known else None)
                if target and not _owner_allows(module, f"{target}.{node.attr}"):
                    found.append((module, f"{target}.{node.attr}", node.lineno))
    return sorted(set(found))


def _private_parts(importer: str, target: str, line: int) -> list[tuple[str, str, int]]:
    parts = target.split(".")
    for i, part in enumerate(parts):
        if _is_private(part) and not _owner_allows(importer, ".".join(parts[: i + 1])):
            return [(importer, ".".join(parts[: i + 1]), line)]
    return []


def _dotted(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return f"{head}.{node.attr}" if head else None
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--list", action="store_true", help="list every circle, arrow and reach-in")
    parser.add_argument("--src", type=Path, default=ROOT / "src", help="the source root")
    parser.add_argument("--pyproject", type=Path, default=ROOT / "pyproject.toml")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(args.src))
    try:
        graph = module_graph()
    except ImportError:
        print("import_graph: grimp is missing; install the dev extra: pip install -e '.[dev]'")
        return 1
    n_imports = sum(len(v) for v in graph.values())
    circles = strongly_connected(graph)
    units: dict[str, set[str]] = {}
    for a, bs in graph.items():
        units.setdefault(unit(a), set()).update(unit(b) for b in bs if unit(b) != unit(a))
    knots = strongly_connected(units)
    layers, independent, ignored = read_layers(args.pyproject)
    arrows = upward_arrows(graph, layers, independent)
    debt = [a for a in arrows if a in ignored]
    private = private_reach_ins(args.src, graph)

    print(f"modules {len(graph)}, imports between them {n_imports} (function-local ones included)")
    print(f"import circles (modules): {len(circles)}, the largest of {max(map(len, circles), default=0)}")
    print(
        f"import circles (layer units): {len(knots)}, the largest of {max(map(len, knots), default=0)}"
        f" of {len(units)} units"
    )
    print(f"upward arrows: {len(arrows)} ({len(debt)} of them known debt in ignored_imports)")
    print(f"private reach-ins: {len(private)}")
    if args.list:
        for part in circles:
            print("  circle:", " <-> ".join(part))
        for part in knots:
            print("  unit circle:", " <-> ".join(part))
        for a, b in arrows:
            print(f"  upward: {a} -> {b}{'  (debt)' if (a, b) in ignored else ''}")
        for a, name, line in private:
            print(f"  private: {a}:{line} uses {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
