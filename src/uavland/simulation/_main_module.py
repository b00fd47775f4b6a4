"""Whether :func:`uavland.simulate_many`'s worker processes may import the main module.

A worker started by "forkserver" or "spawn" imports the main module again (as ``__mp_main__``)
so that what the main module defines can be unpickled there. That goes wrong twice:

* a script that calls simulate_many outside ``if __name__ == "__main__":`` runs again in every
  worker, which calls simulate_many again while it starts (multiprocessing's RuntimeError, and
  the pool breaks: ``BrokenProcessPool``);
* code read from stdin (``python - < file``) has the main "file" ``<stdin>``, which a worker
  cannot open.

In both cases the workers here start without the main module (:func:`worker_context`), which
is enough unless the runs need something defined there (a law class, a law registered by
name, a Scenario subclass): then simulate_many fails at once with one line naming the fix
(:func:`check_main`; the studies' local workers check the same,
:func:`uavland.simulation.ensemble.check_study`).
``python -c`` code and notebooks have no main file: their workers never import it, so only that
last check applies.
"""

from __future__ import annotations

import ast
import contextlib
import inspect
import io
import pickle
import pickletools
import sys
import types
from collections.abc import Iterator
from multiprocessing.context import (
    ForkServerContext,
    ForkServerProcess,
    SpawnContext,
    SpawnProcess,
)
from pathlib import Path
from typing import Any

__all__ = ["main_problem", "defined_in_main", "check_main", "worker_context"]

GUARDED, INTERACTIVE, STDIN, UNGUARDED = "guarded", "interactive", "stdin", "unguarded"


def _is_main_test(test: ast.expr) -> bool:
    """``__name__ == "__main__"`` (either side)."""
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1):
        return False
    if not isinstance(test.ops[0], ast.Eq):
        return False
    sides = [test.left, test.comparators[0]]
    names = [s for s in sides if isinstance(s, ast.Name) and s.id == "__name__"]
    texts = [s for s in sides if isinstance(s, ast.Constant) and s.value == "__main__"]
    return len(names) == 1 and len(texts) == 1


def _top_level_line(main: types.ModuleType) -> int | None:
    """The line of the main module's top-level code being run now, if it is on the stack."""
    frame = inspect.currentframe()
    while frame is not None:
        if frame.f_globals is vars(main) and frame.f_code.co_name == "<module>":
            return frame.f_lineno
        frame = frame.f_back
    return None


def main_problem() -> str:
    """How the main module stands for a worker: "guarded" (a file whose top-level code is
    inside ``if __name__ == "__main__":`` here, or not on the stack), "interactive" (no main
    file: ``python -c``, a notebook, the REPL), "stdin" (a main file that does not exist), or
    "unguarded" (a script calling simulate_many outside the guard)."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or path is None:
        return INTERACTIVE
    if not Path(path).is_file():
        return STDIN
    line = _top_level_line(main)
    if line is None:
        return GUARDED
    try:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    except (OSError, SyntaxError, UnicodeDecodeError, ValueError):
        return GUARDED  # cannot tell: leave multiprocessing as it is
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.If)
            and _is_main_test(node.test)
            and node.lineno <= line <= (node.end_lineno or node.lineno)
        ):
            return GUARDED
    return UNGUARDED


def _main_globals(obj: Any) -> list[str]:
    """The names of ``__main__`` that pickling ``obj`` refers to (protocol 2 names every
    class and function as a GLOBAL "module name")."""
    buffer = io.BytesIO()
    try:
        pickle.Pickler(buffer, protocol=2).dump(obj)
    except Exception:  # noqa: BLE001 - unpicklable: the pool will say so itself
        return []
    found = []
    for op, arg, _ in pickletools.genops(buffer.getvalue()):
        if op.name == "GLOBAL" and str(arg).split(" ")[0] == "__main__":
            found.append(str(arg).split(" ", 1)[1])
    return found


def defined_in_main(options: dict, laws: set, scenario_types: set[type]) -> str | None:
    """What of the runs is defined in ``__main__`` (an option's object, a law registered
    there by name in ``laws``, a Scenario subclass), named for the message; None if nothing."""
    from uavland.model.control import LAWS

    for law in sorted(str(name) for name in laws):
        if getattr(LAWS.get(law), "__module__", None) == "__main__":
            return f"the law {law!r} (registered in __main__)"
    for name, value in options.items():
        found = _main_globals(value)
        if found:
            return f"{name} ({found[0]}, defined in __main__)"
    for kind in scenario_types:
        if kind.__module__ == "__main__":
            return f"the scenarios ({kind.__name__}, defined in __main__)"
    return None


def check_main(problem: str, what: str | None, who: str, instead: str) -> None:
    """Raise a one-line RuntimeError if the workers need ``__main__`` (``what``) and cannot
    import it under ``problem``; ``who`` starts the line, ``instead`` is the other way out."""
    if what is None or problem == GUARDED:
        return
    fix = {
        INTERACTIVE: "which worker processes cannot import from python -c code or a notebook; "
        "define it in a module file and import it",
        STDIN: "which worker processes cannot import from code read from stdin; save the code "
        "to a file and run that",
        UNGUARDED: "and each worker would run this script again; put the call under `if __name__ "
        '== "__main__":`',
    }[problem]
    raise RuntimeError(f"{who}: the runs need {what}, {fix} (or {instead})")


@contextlib.contextmanager
def _main_hidden() -> Iterator[None]:
    """A bare ``__main__`` while a worker is launched, so it is started without the main
    module (multiprocessing reads ``sys.modules["__main__"]`` for what the worker imports)."""
    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


# multiprocessing's process classes launch through their static ``_Popen``: wrapped here
class _ForkServerProcess(ForkServerProcess):
    @staticmethod
    def _Popen(process_obj):
        with _main_hidden():
            return ForkServerProcess._Popen(process_obj)


class _SpawnProcess(SpawnProcess):
    @staticmethod
    def _Popen(process_obj):
        with _main_hidden():
            return SpawnProcess._Popen(process_obj)


class _ForkServerContext(ForkServerContext):
    Process = _ForkServerProcess


class _SpawnContext(SpawnContext):
    Process = _SpawnProcess


def worker_context(base, import_main: bool):
    """``base`` (the "forkserver" or "spawn" context), or one like it whose processes start
    without the main module (``import_main`` False)."""
    if import_main:
        return base
    return _ForkServerContext() if base.get_start_method() == "forkserver" else _SpawnContext()
