"""Code run in a fresh Python the ways a user runs it (a script, stdin, ``python -c``, a
notebook cell), for the tests of what worker processes can import of ``__main__``."""

from __future__ import annotations

import subprocess
import sys

# a control law registered by name in the main module
MAIN_LAW = """
import uavland
@uavland.register_law
class Mine(uavland.ControlLaw):
    name = "mine"
    def force(self, x, params):
        return uavland.model.potentials.gradient(x, params)
"""
# a Jupyter cell: run by exec in the kernel's __main__, which has no __file__
NOTEBOOK = "exec(compile({cell!r}, '/tmp/ipykernel_1/2291.py', 'exec'), globals())"


def run_python(tmp_path, how: str, code: str) -> subprocess.CompletedProcess:
    """``code`` run in ``tmp_path`` as "script" (study.py), "stdin", "-c" or "notebook"."""
    if how == "script":
        (tmp_path / "study.py").write_text(code)
        argv, stdin = [sys.executable, "study.py"], None
    elif how == "stdin":
        argv, stdin = [sys.executable, "-"], code
    elif how == "-c":
        argv, stdin = [sys.executable, "-c", code], None
    else:
        argv, stdin = [sys.executable, "-c", NOTEBOOK.format(cell=code)], None
    return subprocess.run(
        argv, input=stdin, cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
