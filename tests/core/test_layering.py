"""The layering, read from the source: every import counts, those inside functions too.

gandi's sub-packages import one way, core <- plan <- learn <- config <- report <- evaluate <- run
<- diagnose,
with tasks/ (installed as gandi_tasks) between core and plan: it knows only core's vocabulary
(the declarations its domains' keys use). No module graph
has a circle, and what plan/ and tasks/ reach imports neither torch nor matplotlib."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from conftest import ROOT

# the layers, lowest first: each may import those below it and gandi_tasks (its own always)
LAYERS = (
    "gandi.core",
    "gandi.plan",
    "gandi.learn",
    "gandi.config",
    "gandi.report",
    "gandi.evaluate",
    "gandi.run",
    "gandi.diagnose",
)
ALLOWED = {
    "gandi_tasks": {"gandi.core"},
    "gandi.core": set(),
    **{layer: {"gandi_tasks", *LAYERS[:i]} for i, layer in enumerate(LAYERS) if i},
}
TOP_LEVEL = "gandi"  # gandi/__init__.py, the command module main and api may import any layer
HEAVY = ("torch", "matplotlib")
INSTALLED_AS = {"tasks": "gandi_tasks"}  # the folder tasks/ installs as the package gandi_tasks (pyproject.toml)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    parts[0] = INSTALLED_AS.get(parts[0], parts[0])
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_names(path: Path) -> set[str]:
    """Every module name ``path`` imports, anywhere in it (``from a import b`` gives a and a.b)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f"{node.module}.{alias.name}" for alias in node.names}
    return names


def import_graph() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(module -> the project's modules it imports, module -> the outside packages it imports)."""
    paths = sorted((ROOT / "gandi").rglob("*.py")) + sorted((ROOT / "tasks").glob("*.py"))
    names = {module_name(p): imported_names(p) for p in paths}
    internal = {m: {n for n in imported if n in names and n != m} for m, imported in names.items()}
    external = {
        m: {n.split(".")[0] for n in imported if n.split(".")[0] not in ("gandi", "gandi_tasks")}
        for m, imported in names.items()
    }
    return internal, external


def package_of(module: str) -> str:
    if module.split(".")[0] == "gandi_tasks":
        return "gandi_tasks"
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 2 or f"gandi.{parts[-1]}" in ALLOWED else TOP_LEVEL


def test_every_module_has_a_layer_and_gandi_keeps_few_top_level_modules():
    internal, _ = import_graph()
    top = sorted(m for m in internal if package_of(m) == TOP_LEVEL)
    assert len([m for m in top if m != "gandi"]) + 1 <= 6, top
    assert all(package_of(m) in ALLOWED for m in internal if package_of(m) != TOP_LEVEL)


def test_each_sub_package_imports_only_the_layers_below_it():
    internal, _ = import_graph()
    wrong = [
        f"{m} imports {n}"
        for m, imported in internal.items()
        for n in sorted(imported)
        if package_of(m) != TOP_LEVEL
        and package_of(n) not in ALLOWED[package_of(m)] | {package_of(m)}
        and n not in ("gandi", "gandi_tasks")
    ]
    assert not wrong, "\n".join(wrong)


def test_no_module_graph_has_a_circle():
    internal, _ = import_graph()
    edges = {m: {n for n in imported if n not in ("gandi", "gandi_tasks")} for m, imported in internal.items()}
    state: dict[str, str] = {}

    def visit(module: str, path: list[str]) -> None:
        state[module] = "open"
        for other in sorted(edges[module]):
            assert state.get(other) != "open", "import circle: " + " -> ".join(path + [module, other])
            if other not in state:
                visit(other, path + [module])
        state[module] = "done"

    for module in sorted(edges):
        if module not in state:
            visit(module, [])


def reach(module: str, internal: dict[str, set[str]]) -> set[str]:
    seen, todo = {module}, [module]
    while todo:
        for other in internal[todo.pop()] - seen:
            seen.add(other)
            todo.append(other)
    return seen


def test_the_planner_and_the_tasks_reach_neither_torch_nor_matplotlib():
    internal, external = import_graph()
    for module in internal:
        if package_of(module) in ("gandi.plan", "gandi_tasks"):
            heavy = {f"{m}: {n}" for m in reach(module, internal) for n in external[m] if n in HEAVY}
            assert not heavy, f"{module} reaches {sorted(heavy)}"


def test_the_learner_builds_no_world():
    internal, external = import_graph()
    for module in internal:
        if package_of(module) == "gandi.learn":
            direct = {n for n in external[module] if n == "pybullet"}
            assert not direct, module


def test_the_rules_see_imports_inside_functions(tmp_path):
    source = tmp_path / "lazy.py"
    source.write_text("def f():\n    import torch\n    from gandi.plan import search\n")
    assert {"torch", "gandi.plan", "gandi.plan.search"} <= imported_names(source)


ARCHITECTURE = ROOT / "docs" / "architecture.md"


def pictured_layers() -> tuple[dict[str, str], set[tuple[str, str]]]:
    """docs/architecture.md's layer picture (its first mermaid block): {node: package}, arrows."""
    block = ARCHITECTURE.read_text().split("```mermaid", 1)[1].split("```", 1)[0]
    nodes, arrows = {}, set()
    for line in block.splitlines():
        node = re.match(r'\s*(\w+)\["([\w.]+)<br/>', line)
        arrow = re.match(r"\s*(\w+) --> (\w+)\s*$", line)
        if node:
            nodes[node[1]] = node[2]
        elif arrow:
            arrows.add((arrow[1], arrow[2]))
    return nodes, arrows


def test_the_architecture_picture_draws_the_layers_imports():
    """Each arrow is an import between two layers, and each import between layers is a path of
    arrows: the picture may leave out what a path implies, never add what is not there."""
    nodes, arrows = pictured_layers()
    assert sorted(nodes.values()) == sorted(ALLOWED), "the picture's nodes are the layers"
    drawn = {(nodes[a], nodes[b]) for a, b in arrows}
    internal, _ = import_graph()
    real = {
        (package_of(m), package_of(n))
        for m, imported in internal.items()
        for n in imported
        if TOP_LEVEL not in (package_of(m), package_of(n)) and package_of(m) != package_of(n)
    }
    assert drawn - real == set(), f"arrows that are no import: {sorted(drawn - real)}"
    paths = {layer: reach(layer, {k: {b for a, b in drawn if a == k} for k in ALLOWED}) for layer in ALLOWED}
    missing = sorted((a, b) for a, b in real if b not in paths[a])
    assert not missing, f"imports the picture has no path for: {missing}"
