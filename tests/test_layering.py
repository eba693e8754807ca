"""The layering: tasks/ knows nothing of gandi/ or torch, the learning modules no pybullet, and
module-level imports form no cycle."""

from __future__ import annotations

import ast

from conftest import ROOT

PACKAGES = ("gandi", "tasks")


def module_imports() -> dict[str, set[str]]:
    """Module name -> the names it imports at module level (imports inside functions are lazy on purpose)."""
    graph: dict[str, set[str]] = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).glob("*.py")):
            name = f"{package}.{path.stem}"
            tree = ast.parse(path.read_text())
            names: set[str] = set()
            for node in tree.body:
                if isinstance(node, ast.Import):
                    names |= {alias.name for alias in node.names}
                elif isinstance(node, ast.ImportFrom) and node.module:
                    names.add(node.module)
                    names |= {f"{node.module}.{alias.name}" for alias in node.names}
            graph[name] = names
    return graph


def test_tasks_import_nothing_of_gandi_or_torch():
    for module, names in module_imports().items():
        if module.startswith("tasks."):
            assert not {n for n in names if n.split(".")[0] in ("gandi", "torch")}, module


def test_the_planner_and_the_learner_keep_to_their_side():
    graph = module_imports()
    for module in ("gandi.search", "gandi.solvability"):
        assert not {n for n in graph[module] if n.split(".")[0] == "torch"}, module
    for module in ("gandi.nets", "gandi.gan", "gandi.importance", "gandi.trainer", "gandi.learn", "gandi.training_data"):
        assert not {n for n in graph[module] if n.startswith(("pybullet", "tasks.pybullet_world"))}, module


def test_module_level_imports_form_no_cycle():
    graph = module_imports()
    edges = {m: {n for n in names if n in graph} for m, names in graph.items()}
    state: dict[str, str] = {}

    def visit(module: str, path: list[str]) -> None:
        state[module] = "open"
        for other in sorted(edges[module]):
            assert state.get(other) != "open", "import cycle: " + " -> ".join(path + [module, other])
            if other not in state:
                visit(other, path + [module])
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [])
