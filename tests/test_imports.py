"""The package's import graph: no cycles, and no import from a lower layer into a higher one.

Every module under ``src/tdhl`` is parsed with :mod:`ast` (imports inside functions count:
a lazy import is still a dependency), relative imports are resolved, and ``from tdhl.a import
b`` is an edge to ``tdhl.a.b`` when that is a module, else to ``tdhl.a``. A package's
``__init__`` is the package itself.

Layers (lowest first): sim → sensors/control → features → tasks → envs → agents →
experiments → cli; ``util``, ``limits``, ``provenance``, ``arrays`` and ``assets`` are
leaves. Within a layer anything goes. The root package ``tdhl`` is special: importing ``tdhl``
(which registers the env ids) is allowed from anywhere, and ``tdhl/__init__``'s own import of
``tdhl.envs`` is allowed.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
ROOT = "tdhl"

LAYERS: dict[str, int] = {
    "util": 0,
    "limits": 0,
    "provenance": 0,
    "arrays": 0,
    "assets": 0,  # data, and the script that made the meshes
    "sim": 0,
    "sensors": 1,
    "control": 1,
    "features": 2,
    "tasks": 3,
    "envs": 4,
    "agents": 5,
    "experiments": 6,
    "cli": 7,
}


def _modules() -> dict[str, tuple[Path, bool]]:
    """Module name → (file, is_package) for every ``.py`` under ``src/tdhl``."""
    out: dict[str, tuple[Path, bool]] = {}
    for path in sorted((SRC / ROOT).rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_pkg)
    return out


def _resolve(name: str, modules: dict[str, tuple[Path, bool]]) -> str | None:
    """The longest known module that ``name`` names or lies in (None outside the package)."""
    parts = name.split(".")
    while parts:
        cand = ".".join(parts)
        if cand in modules:
            return cand
        parts.pop()
    return None


def _imports(mod: str, path: Path, is_pkg: bool, modules: dict[str, tuple[Path, bool]]) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = mod if is_pkg else mod.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == ROOT or alias.name.startswith(ROOT + "."):
                    target = _resolve(alias.name, modules)
                    if target is not None:
                        found.add(target)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                if node.level > 1:
                    base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                base = ".".join(base_parts)
                full = f"{base}.{node.module}" if node.module else base
            else:
                full = node.module or ""
            if not (full == ROOT or full.startswith(ROOT + ".")):
                continue
            for alias in node.names:
                sub = f"{full}.{alias.name}"
                target = sub if sub in modules else _resolve(full, modules)
                if target is not None:
                    found.add(target)
    found.discard(mod)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {m: _imports(m, p, pkg, modules) for m, (p, pkg) in modules.items()}


def _layer(mod: str) -> int:
    """The layer of a module below the root package (a KeyError naming it if it has none)."""
    top = mod.split(".")[1]
    if top not in LAYERS:
        raise KeyError(f"{mod} has no layer in LAYERS: add {top!r} to the table")
    return LAYERS[top]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each as a cycle path."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    comps: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [_cycle_path(graph, set(c)) for c in comps]


def _cycle_path(graph: dict[str, set[str]], comp: set[str]) -> list[str]:
    """One concrete cycle through the component's first module (breadth-first)."""
    start = min(comp)
    prev: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & comp):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(prev[path[-1]])
                    return [*reversed(path), start]
                if w not in prev:
                    prev[w] = v
                    nxt.append(w)
        frontier = nxt
    return sorted(comp)


def test_graph_sees_the_package() -> None:
    graph = _graph()
    assert "tdhl.envs.core" in graph and "tdhl.cli" in graph
    assert "tdhl.tasks.base" in graph["tdhl.envs.core"]
    for mod in graph:
        if mod != ROOT:
            assert mod.split(".")[1] in LAYERS, f"{mod} has no layer in LAYERS"


def test_the_walker_resolves_imports_and_finds_cycles(tmp_path: Path) -> None:
    src = tmp_path / "core.py"
    src.write_text(
        "import tdhl.sim.world\n"
        "from tdhl.tasks import base\n"
        "from tdhl.tasks.base import Task\n"
        "from . import registration\n"
        "from ..agents import registry\n"
        "def f():\n"
        "    from ..experiments.record import compose_frame\n"
        "import numpy\n"
    )
    known = ["tdhl", "tdhl.sim", "tdhl.sim.world", "tdhl.tasks", "tdhl.tasks.base", "tdhl.envs"]
    known += ["tdhl.envs.core", "tdhl.envs.registration", "tdhl.agents", "tdhl.agents.registry"]
    known += ["tdhl.experiments", "tdhl.experiments.record"]
    modules = {m: (src, False) for m in known}
    assert _imports("tdhl.envs.core", src, False, modules) == {
        "tdhl.sim.world",
        "tdhl.tasks.base",
        "tdhl.envs.registration",
        "tdhl.agents.registry",
        "tdhl.experiments.record",
    }
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c", "a"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles() -> None:
    cycles = _cycles(_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_upward_imports() -> None:
    bad = []
    for mod, targets in sorted(_graph().items()):
        if mod == ROOT:
            continue  # tdhl/__init__ imports the envs to register their ids
        src_layer = _layer(mod)
        for tgt in sorted(targets):
            if tgt == ROOT:
                continue  # importing the root package (it registers the env ids) is fine
            tgt_layer = _layer(tgt)
            if tgt_layer > src_layer:
                bad.append(f"{mod} (layer {src_layer}) imports {tgt} (layer {tgt_layer})")
    assert not bad, "upward imports:\n" + "\n".join(bad)


WHOLE_PACKAGE_TESTS = {"test_fingerprint.py", "test_imports.py", "test_tables.py"}
"""Tests of the package as a whole; every other test file names the module it tests."""
TEST_HELPERS = {
    "conftest.py",
    "cli_run.py",
    "fake_option_env.py",
    "step_calls.py",
    "scripted_lift.py",
}


def test_every_test_file_names_the_module_it_tests() -> None:
    """tests/ mirrors src/tdhl: ``test_<module path, dots as _>[_<topic>].py``."""
    names = {"_".join(m.split(".")[1:]) for m in _modules() if m != ROOT}
    bad = []
    for path in sorted(Path(__file__).parent.glob("*.py")):
        if path.name in WHOLE_PACKAGE_TESTS | TEST_HELPERS:
            continue
        stem = path.stem.removeprefix("test_")
        if not path.name.startswith("test_") or not any(
            stem == n or stem.startswith(n + "_") for n in names
        ):
            bad.append(path.name)
    assert not bad, f"name these after the module they test (docs/design.md §9): {bad}"


MAX_CLASS_LINES = 600
"""A class past this does several jobs (PegInHoleTask was 937 lines before its options moved to
its skills module)."""


def test_no_class_is_longer_than_600_lines() -> None:
    long = []
    for name, (path, _) in _modules().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef) and node.end_lineno is not None:
                n = node.end_lineno - node.lineno + 1
                if n > MAX_CLASS_LINES:
                    long.append(f"{name}.{node.name}: {n} lines")
    assert not long, long


def test_every_citation_of_the_design_document_resolves() -> None:
    """``docs/design.md §N.M`` in the code, the tests and the READMEs names a section that
    exists (the document is the repository's own; nothing points outside it)."""
    import re

    repo = SRC.parent
    design = (repo / "docs" / "design.md").read_text(encoding="utf-8")
    sections = set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)[. ]", design, flags=re.M))
    assert {"1", "5.1", "9"} <= sections, sorted(sections)
    cite = re.compile(r"docs/design\.md\s+§\s*(\d+(?:\.\d+)?)")
    OUTSIDE = re.compile(r"\.\./shared")  # a user's clone has no such folder
    files = [*(repo / "src").rglob("*.py"), *(repo / "tests").glob("*.py")]
    files += [repo / n for n in ("README.md", "BENCHMARKS.md", "CHANGELOG.md")]
    bad = []
    for path in files:
        text = path.read_text(encoding="utf-8")
        bad += [f"{path.name}: §{n}" for n in cite.findall(text) if n not in sections]
        if OUTSIDE.search(text):
            bad.append(f"{path.name}: points at the folder beside the repository")
    assert not bad, bad


def test_no_task_s_option_code_reads_the_simulator_or_ground_truth() -> None:
    """The skills (each task's options and agent-side belief) act through the cell's robot,
    controller, tactile frame and estimate: no PyBullet client, no body or contact query, no
    ``frame.truth``, no privileged state (the tasks' judges and the oracle may; the skills not)."""
    banned = ("client", "getBase", "getContact", "getLinkState", ".truth", "privileged", "pybullet")
    for task in ("grasp_place", "slippery_vibration", "peg_in_hole"):
        source = (SRC / ROOT / "tasks" / task / "skills.py").read_text()
        found = [b for b in banned if b in source]
        assert not found, (task, found)
