"""The compile clock: numba's compile time in this process (not its cache loads), the note a
command prints at its first compile, and the seconds `uavland run` reports apart from the run.

Compiles are made on purpose with functions defined here (plain ``numba.njit``, no cache: a
new signature always compiles), so the tests do not depend on the state of uavland's cache.
"""

from __future__ import annotations

import io
import json
import re
import sys
import time

import numba
import pytest

import uavland
from uavland.cli import main
from uavland.cli.commands import COMPILE_NOTE, compile_note
from uavland.compile_clock import CLOCK
from uavland.compiled import jit
from uavland.output import runfolder
from uavland.scenario import builtins as scenarios

FAST = ["--no-figures", "--no-report"]


def _plus_one(x):
    return x + 1.0


def test_a_compile_is_timed_and_a_cached_function_is_not():
    f = numba.njit(_plus_one)
    before = (CLOCK.seconds, CLOCK.compiles)
    assert f(1.0) == 2.0
    assert CLOCK.compiles == before[1] + 1 and CLOCK.seconds > before[0]
    after = (CLOCK.seconds, CLOCK.compiles)
    assert f(2.0) == 3.0  # the same signature: no compile
    assert (CLOCK.seconds, CLOCK.compiles) == after


def test_the_hook_runs_once_at_the_first_compile_inside_its_block():
    calls = []
    f = numba.njit(_plus_one)
    with CLOCK.on_first_compile(lambda: calls.append(CLOCK.compiles)):
        assert calls == []
        f(1.0)
        f(1)  # a second signature compiles again: no second call
        assert calls == [CLOCK.compiles - 1]
    numba.njit(_plus_one)(1.0)  # after the block: not called
    assert len(calls) == 1


def test_no_compile_no_hook():
    calls = []
    with CLOCK.on_first_compile(lambda: calls.append(1)):
        pass
    numba.njit(_plus_one)(1.0)
    assert calls == []


def test_a_c_callback_reports_its_compile_and_not_its_cache_load(tmp_path, monkeypatch):
    # jit.cfunc compiles when it defines (numba gives no event): it reports a cache miss itself
    monkeypatch.setattr(jit, "CACHE_DIR", str(tmp_path))
    signature = numba.float64(numba.float64)
    before = CLOCK.compiles
    first = jit.cfunc(signature)(_plus_one)
    assert first.cache_hits == 0 and CLOCK.compiles > before
    assert any(tmp_path.rglob("*.nbi"))  # saved in the keyed folder that was set
    loaded = CLOCK.compiles
    again = jit.cfunc(signature)(_plus_one)
    assert again.cache_hits == 1 and CLOCK.compiles == loaded
    assert again.ctypes(1.5) == 2.5


class _Terminal:
    """A stand-in for an interactive stderr."""

    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, text):
        self.text += text

    def flush(self):
        pass


class _Args:
    quiet = False


def test_the_note_goes_to_an_interactive_stderr_only(monkeypatch):
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    compile_note(_Args())()
    assert terminal.text.strip() == COMPILE_NOTE
    quiet = _Args()
    quiet.quiet = True
    compile_note(quiet)()
    assert terminal.text.count(COMPILE_NOTE) == 1  # --quiet: nothing more

    class _Pipe(_Terminal):
        def isatty(self):
            return False

    pipe = _Pipe()
    monkeypatch.setattr(sys, "stderr", pipe)
    compile_note(_Args())()
    assert pipe.text == ""


def test_summary_line_names_the_compile_seconds(tmp_path):
    result = uavland.simulate(scenarios.single(), t_end=1.0)
    first = runfolder.summary_lines(result, tmp_path, 3.04, 2.51)[0]
    assert first.endswith("steps, 3.0 s, 2.5 s of it compiling numba kernels)")
    assert "compiling" not in runfolder.summary_lines(result, tmp_path, 3.0, 0.2)[0]


def test_run_reports_a_compile_inside_it(tmp_path, monkeypatch, capsys):
    """`uavland run` while something compiles: the note once (an interactive stderr), the
    seconds on the first line and in summary.json, within the run's wall time."""
    real = uavland.simulate

    def compiling_simulate(*args, **kwargs):
        numba.njit(_plus_one)(1.0)
        numba.njit(_plus_one)(2)
        # and a long one, reported as jit.cfunc reports a C callback's compile
        CLOCK.enter()
        CLOCK.compiled()
        time.sleep(0.6)
        CLOCK.leave()
        return real(*args, **kwargs)

    monkeypatch.setattr(uavland, "simulate", compiling_simulate)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    out = tmp_path / "run"
    assert main(["run", "single", "--t-end", "1", "--out", str(out), *FAST]) == 0
    captured = capsys.readouterr()
    assert captured.err.count(COMPILE_NOTE) == 1
    assert "s of it compiling numba kernels)" in captured.out.splitlines()[0]
    summary = json.loads((out / "summary.json").read_text())
    assert 0.6 <= summary["compile_time_s"] <= summary["wall_time_s"]


def test_run_without_a_compile_says_nothing_of_one(tmp_path, capsys):
    main(["run", "single", "--t-end", "1", "--out", str(tmp_path / "warm"), *FAST])
    capsys.readouterr()
    out = tmp_path / "run"
    assert main(["run", "single", "--t-end", "1", "--out", str(out), *FAST]) == 0
    captured = capsys.readouterr()
    assert "compiling" not in captured.out and "numba" not in captured.err
    assert json.loads((out / "summary.json").read_text())["compile_time_s"] == pytest.approx(0.0)


def test_the_progress_bar_leaves_compile_time_out_of_its_rate(monkeypatch):
    """A compile in the middle of a run (as a first run's): the bar's rate, and so its time
    left, is the simulation's, not numba's (before: a first run's showed years left); its
    elapsed time stays the wall time, and the finished bar is drawn."""
    stderr = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stderr)
    monkeypatch.setenv("UAVLAND_PROGRESS_DELAY", "0")
    with runfolder.progress_bar(100.0, True) as update:
        update(1.0)
        CLOCK.enter()
        CLOCK.compiled()
        time.sleep(1.2)
        CLOCK.leave()
        for t in (50.0, 75.0):
            time.sleep(0.15)  # past tqdm's least interval between prints (0.1 s)
            update(t)
        update(100.0)
    frames = stderr.getvalue().replace("\r", "\n").strip().splitlines()
    after = [f for f in frames if " 50/100 s " in f or " 75/100 s " in f]
    # the first frame after the compile: 25 s of simulated time in 0.15 s, 25 s left (before:
    # 49 s in 1.35 s, "<00:01]")
    assert after and after[0].endswith("<00:00]"), frames
    assert re.search(r"100/100 s \[00:0[1-9]<00:00\]$", frames[-1]), frames  # the wall time
