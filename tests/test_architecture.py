"""The layer rules of docs/architecture.md, checked on the source itself.

Every ``import`` and ``from ... import`` in every module of ``src/uavland`` counts, those
inside functions included (read with :mod:`ast`, nothing is imported). Modules belong to the
package they sit in; a package may import its own modules and the packages below it, never one
above; no import cycle; no ``_``-prefixed name or module of another package; no ``_``
attribute of another object; no ``# fmt: skip`` outside numba kernels; a function-length
budget outside numba kernels.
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

# Bottom to top (docs/architecture.md, "The packages"). The top-level modules other than the
# package itself are utilities, below everything.
LAYERS = [
    (
        "utilities",
        ("uavland.version", "uavland.atomic", "uavland.fileformat", "uavland.compile_clock"),
    ),
    ("model", ("uavland.model",)),
    ("compiled", ("uavland.compiled",)),
    ("plants", ("uavland.plants",)),
    ("loop", ("uavland.loop",)),
    ("scenario", ("uavland.scenario",)),
    ("solvers", ("uavland.solvers",)),
    ("analysis", ("uavland.analysis",)),
    ("simulation", ("uavland.simulation",)),
    ("output", ("uavland.output",)),
    ("studies", ("uavland.studies",)),
    ("flight", ("uavland.flight",)),
    ("api", ("uavland",)),
    ("cli", ("uavland.cli",)),
]

# The one arrow allowed to point up: Result.plot hands the Result to the plotting module on
# demand (python-control's pattern), so that the simulation never imports matplotlib.
ALLOWED_UP = {("uavland.simulation.result", "uavland.output.plotting.figures")}

# What model/ may import from outside the package: the numerical libraries and the stdlib.
MODEL_THIRD_PARTY = {"numpy"}
# compiled/ and plants/ are numerical kernels: numpy, numba (and llvmlite, its code generator);
# plants/ may also run RotorPy itself, the reference its quadrotor is checked against
KERNEL_THIRD_PARTY = {"numpy", "numba", "llvmlite"}
PLANT_THIRD_PARTY = KERNEL_THIRD_PARTY | {"rotorpy"}

# Functions outside numba kernels keep their bodies (docstring excluded) within this many
# lines (docs/architecture.md, "Rules").
FUNCTION_BUDGET = 90
KERNEL_DECORATORS = {"jit", "inline", "pjit", "cfunc", "intrinsic"}
# Attributes with a leading underscore that are public API of the standard library
NAMEDTUPLE_API = {"_fields", "_replace", "_asdict", "_make"}

TOP_LEVEL_MODULES = {
    "uavland",
    "uavland.version",
    "uavland.atomic",
    "uavland.fileformat",
    "uavland.compile_clock",
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
TREES = {name: ast.parse(path.read_text(), filename=str(path)) for name, path in MODULES.items()}


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _package_of(name: str) -> str:
    """The package a module belongs to: uavland.<first part>, or uavland for the top level."""
    parts = name.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 and name not in TOP_LEVEL_MODULES else "uavland"


def _imports(name: str) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) for every import of module ``name``."""
    package = name if _is_package(name) else name.rpartition(".")[0]
    found = []
    for node in ast.walk(TREES[name]):
        if isinstance(node, ast.Import):
            found += [(alias.name, None, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                if sub in MODULES:  # ``from uavland.scenario import builtins``: a module
                    found.append((sub, None, node.lineno))
                else:
                    found.append((base, alias.name, node.lineno))
    return found


def _internal(target: str) -> str | None:
    """The uavland module that ``target`` names (deepest known prefix), or None."""
    if target.split(".")[0] != "uavland":
        return None
    parts = target.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in MODULES:
            return candidate
        parts.pop()
    return None


def _layer(name: str) -> int:
    best = None
    for rank, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if name == p or name.startswith(p + "."):
                if best is None or len(p) > best[1]:
                    best = (rank, len(p))
    if best is None:
        raise AssertionError(f"{name} is in no layer; add it to LAYERS and docs/architecture.md")
    return best[0]


def _graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {name: set() for name in MODULES}
    for name in MODULES:
        for target, _, _ in _imports(name):
            dep = _internal(target)
            if dep is not None and dep != name:
                graph[name].add(dep)
    return graph


def _where(name: str, line: int) -> str:
    return f"{MODULES[name].relative_to(SRC)}:{line}"


def test_every_module_has_a_layer():
    for name in MODULES:
        _layer(name)


def test_no_arrow_points_up():
    bad = []
    for name in MODULES:
        for target, _, line in _imports(name):
            dep = _internal(target)
            if dep is None or dep == name or (name, dep) in ALLOWED_UP:
                continue
            if _layer(dep) > _layer(name):
                up, down = LAYERS[_layer(dep)][0], LAYERS[_layer(name)][0]
                bad.append(f"{_where(name, line)}: {name} ({down}) -> {dep} ({up})")
    assert not bad, "imports that point up a layer:\n" + "\n".join(bad)


def test_the_layer_check_can_fail():
    assert _layer("uavland.model.potentials") < _layer("uavland.simulation.simulate")
    assert _layer("uavland.cli.commands") > _layer("uavland.studies.sweep")
    assert _layer("uavland.cli") == len(LAYERS) - 1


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


def _package_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for name, deps in _graph().items():
        pkg = _package_of(name)
        graph.setdefault(pkg, set())
        for dep in deps:
            if _package_of(dep) != pkg and (name, dep) not in ALLOWED_UP:
                graph[pkg].add(_package_of(dep))
    for deps in list(graph.values()):
        for dep in deps:
            graph.setdefault(dep, set())
    return graph


def test_no_import_cycles():
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_import_cycles_between_packages():
    graph = _package_graph()
    graph["uavland"] = {d for d in graph["uavland"]}
    # the top level (the public API) imports every package; the utilities import none
    graph["uavland"] = set()
    cycle = _cycle(graph)
    assert cycle is None, "packages in a cycle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_cycles():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def _private(word: str | None) -> bool:
    return word is not None and word.startswith("_") and not word.startswith("__")


def test_no_private_name_crosses_a_package():
    """No ``_`` name, and no ``_`` module, imported from another package (modules of one
    package may share package-private helpers)."""
    bad = []
    for name in MODULES:
        for target, imported, line in _imports(name):
            dep = _internal(target)
            if dep is None or _package_of(dep) == _package_of(name):
                continue
            if _private(imported) or any(_private(p) for p in dep.split(".")):
                bad.append(f"{_where(name, line)}: {name} imports {imported or dep} from {dep}")
    assert not bad, "private names imported across packages:\n" + "\n".join(bad)


def _module_aliases(name: str) -> dict[str, str | None]:
    """Names bound by imports in module ``name``: alias -> the uavland module it is, or None
    for a module or name from elsewhere (third party, the standard library)."""
    aliases: dict[str, str | None] = {}
    for node in ast.walk(TREES[name]):
        if isinstance(node, ast.Import):
            for a in node.names:
                aliases[(a.asname or a.name).split(".")[0]] = _internal(a.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            for a in node.names:
                sub = f"{base}.{a.name}"
                aliases[a.asname or a.name] = sub if sub in MODULES else None
    return aliases


def test_no_private_attribute_of_another_object():
    """``obj._name`` only on ``self``/``cls``, on a module of the same package, or on a
    third-party module; never on another object (a named tuple's ``_fields`` etc. are API)."""
    bad = []
    for name in MODULES:
        aliases = _module_aliases(name)
        for node in ast.walk(TREES[name]):
            if not (isinstance(node, ast.Attribute) and _private(node.attr)):
                continue
            if node.attr in NAMEDTUPLE_API:
                continue
            value = node.value
            if isinstance(value, ast.Name):
                if value.id in ("self", "cls"):
                    continue
                if value.id in aliases:
                    module = aliases[value.id]
                    if module is None or _package_of(module) == _package_of(name):
                        continue
            bad.append(f"{_where(name, node.lineno)}: {ast.unparse(node)}")
    assert not bad, "private attributes read from outside:\n" + "\n".join(bad)


def _is_kernel(node: ast.AST) -> bool:
    for d in getattr(node, "decorator_list", []):
        target = d.func if isinstance(d, ast.Call) else d
        word = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if word in KERNEL_DECORATORS:
            return True
    return False


def _body_length(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    body = node.body
    first = body[0]
    is_doc = isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
    start = first.end_lineno + 1 if is_doc and len(body) > 1 else first.lineno
    return node.end_lineno - start + 1


def test_function_length_budget_outside_kernels():
    long = []
    for name, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _is_kernel(node):
                n = _body_length(node)
                if n > FUNCTION_BUDGET:
                    long.append(f"{_where(name, node.lineno)}: {node.name} ({n} lines)")
    assert not long, f"functions over {FUNCTION_BUDGET} lines:\n" + "\n".join(long)


def _kernel_lines(name: str) -> set[int]:
    """The lines of every numba kernel definition in module ``name`` (decorator to end)."""
    lines: set[int] = set()
    for node in ast.walk(TREES[name]):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _is_kernel(node):
            first = min([d.lineno for d in node.decorator_list] + [node.lineno])
            lines.update(range(first, node.end_lineno + 1))
    return lines


def _calls_kernels(name: str) -> set[str]:
    """Names of the kernels module ``name`` defines or imports from a kernel module."""
    names = {
        n.name
        for n in ast.walk(TREES[name])
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and _is_kernel(n)
    }
    for target, imported, _ in _imports(name):
        dep = _internal(target)
        if imported and dep is not None:
            names.add(imported)
    return names


def test_fmt_skip_only_in_numba_code():
    """``# fmt: skip`` keeps numba's packed argument lists on few lines; nowhere else.

    Allowed on a line inside a kernel, or on a statement that calls a kernel (a packed
    argument list passed to one)."""
    bad = []
    for name, path in MODULES.items():
        text = path.read_text().splitlines()
        kernel = _kernel_lines(name)
        callable_names = _calls_kernels(name)
        for node in ast.walk(TREES[name]):
            if not isinstance(node, ast.stmt):
                continue
            end = node.end_lineno
            if "# fmt: skip" not in text[end - 1]:
                continue
            if end in kernel:
                continue
            calls = {
                (c.func.attr if isinstance(c.func, ast.Attribute) else getattr(c.func, "id", ""))
                for c in ast.walk(node)
                if isinstance(c, ast.Call)
            }
            if calls & callable_names:
                continue
            bad.append(f"{_where(name, end)}")
    assert not bad, "# fmt: skip outside numba code:\n" + "\n".join(sorted(set(bad)))


def test_at_most_a_handful_of_top_level_modules():
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert top == [
        "__init__.py",
        "atomic.py",
        "compile_clock.py",
        "fileformat.py",
        "version.py",
    ], top


HISTORY = re.compile(
    r"\b(issue \d+|session|round \d|before the re-?layout|used to|previously|"
    r"(january|february|march|april|may|june|july|august|september|october|november|"
    r"december) \d{1,2}\b|\b20\d\d-\d\d-\d\d)",
    re.IGNORECASE,
)


def test_no_history_in_the_source():
    """Comments and docstrings say what and why; the history of earlier work is in git."""
    bad = []
    for name, path in MODULES.items():
        for k, line in enumerate(path.read_text().splitlines(), 1):
            m = HISTORY.search(line)
            if m:
                bad.append(f"{_where(name, k)}: {m.group(0)!r}")
    assert not bad, "history in the source:\n" + "\n".join(bad)


def test_kernel_packages_import_only_numerical_libraries():
    bad = []
    for name in MODULES:
        layer = LAYERS[_layer(name)][0]
        if layer not in ("model", "compiled", "plants"):
            continue
        allowed = {
            "model": MODEL_THIRD_PARTY,
            "compiled": KERNEL_THIRD_PARTY,
            "plants": PLANT_THIRD_PARTY,
        }[layer]
        for target, _, line in _imports(name):
            top = target.split(".")[0]
            if top == "uavland" or top == "__future__":
                continue
            if top not in allowed and top not in sys.stdlib_module_names:
                bad.append(f"{_where(name, line)}: {target}")
    assert not bad, "kernel packages importing beyond numpy and numba:\n" + "\n".join(bad)


@pytest.mark.parametrize(
    "entry", ["uavland", "uavland.cli", "uavland.model", "uavland.simulation.result"]
)
def test_each_entry_imports_on_its_own(entry):
    """Importing any entry point first works (no import order that only works by luck)."""
    proc = subprocess.run([sys.executable, "-c", f"import {entry}"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_import_uavland_does_not_load_numba():
    code = "import sys, uavland; print('numba' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"


def test_docs_name_every_package():
    text = (SRC.parent / "docs" / "architecture.md").read_text()
    for _title, prefixes in LAYERS:
        for prefix in prefixes:
            if prefix == "uavland":
                continue
            short = re.escape(prefix.removeprefix("uavland.").replace(".", "/"))
            assert re.search(short, text), f"docs/architecture.md does not mention {prefix}"
