"""The package's layers import one way only, and no module imports itself in a cycle.

Layers, lowest first (a module may import its own layer and those below it):
the core modules (geometry, assets, files, tuning), hand, perception, grasp, station,
control, trials, rl, evaluation, cli. Imports inside functions count too. The thin
``python -m`` entry modules (``handover_drake.<verb>``, ``handover_drake.grasp.train``)
and the package's ``__init__`` (it registers the env) may import the command lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "handover_drake"
LAYERS = ("core", "hand", "perception", "grasp", "station", "control", "trials", "rl", "evaluation", "cli")
CORE = {"geometry", "assets", "files", "tuning"}
ENTRY_MODULES = {"handover_drake.train", "handover_drake.evaluate", "handover_drake.sweep", "handover_drake.demo",
                 "handover_drake.recognize", "handover_drake.diagrams", "handover_drake.grasp.train",
                 "handover_drake.grasp.adapt", "handover_drake"}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path) -> set[str]:
    """The handover_drake modules ``path`` imports (``from a import b`` counts a.b where it is a module)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
    return {n for n in names if n.split(".")[0] == "handover_drake" and (n in MODULES)}


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:
        return -1  # the package itself
    name = parts[1]
    if name in CORE:
        return 0
    if name in LAYERS:
        return LAYERS.index(name)
    return len(LAYERS)  # the entry modules: above everything


def test_every_module_is_in_a_layer():
    unplaced = sorted(m for m in MODULES if layer(m) == len(LAYERS) and m not in ENTRY_MODULES)
    assert not unplaced, f"modules outside the layers {LAYERS}: {unplaced}"


def test_no_module_imports_a_higher_layer():
    inversions = []
    for module, path in MODULES.items():
        if module in ENTRY_MODULES:
            continue
        for target in imported_modules(path):
            if layer(target) > layer(module):
                inversions.append(f"{module} ({LAYERS[layer(module)]}) imports {target} ({LAYERS[layer(target)]})")
    assert not inversions, "imports against the layer order:\n" + "\n".join(sorted(inversions))


def test_no_import_cycle():
    graph = {m: imported_modules(p) - {m} for m, p in MODULES.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(module: str, stack: list[str]) -> None:
        state[module] = 1
        for target in sorted(graph[module]):
            if state.get(target) == 1:
                cycles.append(" -> ".join(stack[stack.index(target):] + [target]))
            elif target not in state:
                visit(target, stack + [target])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    # A package's __init__ re-exporting its own modules is no cycle of code.
    cycles = [c for c in cycles if not all(m.startswith(c.split(" -> ")[0]) for m in c.split(" -> "))]
    assert not cycles, "import cycles:\n" + "\n".join(cycles)
