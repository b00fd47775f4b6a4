"""The layer rules of docs/architecture.md, checked on the source itself.

Every ``import`` and ``from ... import`` in every module of ``src/uavland`` counts, those
inside functions included (read with :mod:`ast`, nothing is imported). A module may import its
own layer or the layers below it; an arrow that points up, or any cycle, fails.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "uavland"

# Bottom to top; a module belongs to the first prefix that matches (docs/architecture.md).
LAYERS = [
    ("utilities", ("uavland._version", "uavland.atomic", "uavland.dataset", "uavland.fileformat")),
    ("model", ("uavland.model",)),
    (
        "description",
        (
            "uavland.numbers",
            "uavland.overlap",
            "uavland.pairing",
            "uavland.scenario",
            "uavland.scenarios",
            "uavland.io",
            "uavland.vehicles",
            "uavland.control_settings",
            "uavland.disturbances",
            "uavland.shaping",
            "uavland.platform_motion",
        ),
    ),
    ("backends", ("uavland.backends",)),
    ("integrate", ("uavland.integrate",)),
    ("metrics", ("uavland.metrics", "uavland.feasibility")),
    ("result", ("uavland.result",)),
    ("plotting", ("uavland.plotting",)),
    (
        "simulate",
        (
            "uavland.simulate",
            "uavland.sampled",
            "uavland.controller",
            "uavland.ensemble",
            "uavland._warm_worker",
        ),
    ),
    ("runfolder", ("uavland.runfolder",)),
    ("flight", ("uavland.flight",)),
    (
        "front ends",
        (
            "uavland.cli",
            "uavland.cli_commands",
            "uavland.sweep",
            "uavland.robustness",
            "uavland.study_report",
            "uavland.tuning",
            "uavland.tune_objective",
            "uavland.tune_report",
            "uavland.cli_tune",
            "uavland",
        ),
    ),
]

# The one arrow allowed to point up: Result.plot hands the Result to the plotting module on
# demand (python-control's pattern), so that the model never imports matplotlib.
ALLOWED_UP = {("uavland.result", "uavland.plotting.figures")}

# What model/ may import from outside the package: the numerical libraries and the stdlib.
MODEL_THIRD_PARTY = {"numpy", "numba", "llvmlite"}  # llvmlite: numba's code generator (intrinsics)
FORBIDDEN_IN_MODEL = {"pydantic", "yaml", "scipy", "matplotlib", "plotly", "dask", "sksundae"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _imports(name: str) -> list[tuple[str, int]]:
    """(imported module, line) for every import statement of module ``name``."""
    tree = ast.parse(MODULES[name].read_text(), filename=str(MODULES[name]))
    package = name if _is_package(name) else name.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                # ``from uavland import scenarios`` imports the module uavland.scenarios
                found.append((sub if sub in MODULES else base, node.lineno))
    return found


def _internal(target: str) -> str | None:
    """The uavland module that ``target`` names (deepest known prefix), or None."""
    parts = target.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in MODULES:
            return candidate
        parts.pop()
    return None


def _layer(name: str) -> int:
    for rank, (_, prefixes) in enumerate(LAYERS):
        if any(name == p or name.startswith(p + ".") for p in prefixes):
            return rank
    raise AssertionError(f"{name} is in no layer; add it to LAYERS and docs/architecture.md")


def _graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {name: set() for name in MODULES}
    for name in MODULES:
        for target, _ in _imports(name):
            dep = _internal(target) if target.split(".")[0] == "uavland" else None
            if dep is not None and dep != name:
                graph[name].add(dep)
    return graph


def test_every_module_has_a_layer():
    for name in MODULES:
        _layer(name)


def test_no_arrow_points_up():
    bad = []
    for name in MODULES:
        for target, line in _imports(name):
            dep = _internal(target) if target.split(".")[0] == "uavland" else None
            if dep is None or dep == name or (name, dep) in ALLOWED_UP:
                continue
            if _layer(dep) > _layer(name):
                up, down = LAYERS[_layer(dep)][0], LAYERS[_layer(name)][0]
                bad.append(
                    f"{MODULES[name].relative_to(SRC)}:{line}: {name} ({down}) -> {dep} ({up})"
                )
    assert not bad, "imports that point up a layer:\n" + "\n".join(bad)


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` as a path a -> ... -> a, or None (depth-first search)."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                return stack[stack.index(dep) :] + [dep]
            if dep not in state:
                found = visit(dep)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_no_import_cycles():
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_cycles():
    # the check above must be able to fail
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_model_imports_only_numpy_and_numba():
    bad = []
    for name in MODULES:
        if _layer(name) != 1:
            continue
        for target, line in _imports(name):
            top = target.split(".")[0]
            if top == "uavland":
                continue
            if top in FORBIDDEN_IN_MODEL or (
                top not in MODEL_THIRD_PARTY and top not in sys.stdlib_module_names
            ):
                bad.append(f"{MODULES[name].relative_to(SRC)}:{line}: {target}")
    assert not bad, "model/ imports beyond numpy and numba:\n" + "\n".join(bad)


def test_no_source_file_over_600_lines():
    long = {
        str(p.relative_to(SRC)): n
        for p in MODULES.values()
        if (n := len(p.read_text().splitlines())) > 600
    }
    assert not long, f"source files over 600 lines: {long}"


@pytest.mark.parametrize("entry", ["uavland", "uavland.cli", "uavland.model", "uavland.result"])
def test_each_entry_imports_on_its_own(entry):
    """Importing any entry point first works (no import order that only works by luck)."""
    code = f"import {entry}"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_model_reaches_nothing_above_it():
    """Everything model/ imports, directly or through other modules, is in model/ or below."""
    graph = _graph()
    seen: set[str] = set()
    todo = [name for name in MODULES if _layer(name) == 1]
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo += graph[name]
    assert {name for name in seen if _layer(name) > 1} == set()


def test_docs_name_every_layer():
    text = (SRC.parent / "docs" / "architecture.md").read_text()
    for _title, prefixes in LAYERS:
        for prefix in prefixes:
            short = re.escape(prefix.removeprefix("uavland.").replace(".", "/"))
            assert re.search(short, text), f"docs/architecture.md does not mention {prefix}"
