"""The `uavland` command: run folders, exit statuses, summaries, Ctrl-C, every subcommand."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from conftest import COLLIDE, UAVLAND

import uavland
import uavland.output.plotting as plotting
from uavland.cli import build_parser, main
from uavland.output.tables import read_trajectory_csv, trajectory_columns
from uavland.scenario import builtins as scenarios
from uavland.scenario import load_scenario

FAST = ["--no-figures", "--no-report"]


@pytest.fixture(scope="module")
def single_run(tmp_path_factory):
    """`uavland run single --t-end 60` once; the folder and what it printed."""
    out = tmp_path_factory.mktemp("runs") / "single"
    proc = subprocess.run(
        [*UAVLAND, "run", "single", "--t-end", "60", "--out", str(out), *FAST],
        capture_output=True,
        text=True,
        timeout=300,
    )
    return out, proc


def test_run_writes_every_file(single_run):
    out, proc = single_run
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no progress bar when stderr is not a terminal
    names = {p.name for p in out.iterdir()}
    want = {"scenario.yaml", "trajectory.csv", "trajectory.parquet", "summary.json", "result.npz"}
    assert names == want
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temp folder


def test_run_prints_a_readable_summary(single_run):
    out, proc = single_run
    lines = proc.stdout.splitlines()
    assert lines[0].startswith(
        "single: max_time, run ended at t = 60 s (law exact, rtol 1e-08, atol 1e-10;"
    )
    assert any(line.startswith("  pair 0: not landed; landing error") for line in lines)
    assert any(line.startswith("  min clearance: uav_wall ") for line in lines)
    assert any(line.startswith("  L(0) = 89597.1 -> L(end) = ") for line in lines)
    assert lines[-1] == f"  wrote {out}/"


def test_scenario_yaml_is_the_resolved_scenario(single_run):
    out, _ = single_run
    s = load_scenario(out / "scenario.yaml")
    assert s == scenarios.single().with_updates(simulation={"t_end": 60.0})
    summary = json.loads((out / "summary.json").read_text())
    digest = hashlib.sha256((out / "scenario.yaml").read_bytes()).hexdigest()
    assert summary["scenario_sha256"] == digest


def test_summary_json(single_run):
    out, _ = single_run
    summary = json.loads((out / "summary.json").read_text())
    result = uavland.Result.load(out / "result.npz")
    assert summary["status"] == "max_time" == result.status.value
    assert summary["ok"] is True
    assert (summary["law"], summary["rtol"], summary["atol"]) == ("exact", 1e-8, 1e-10)
    assert summary["t_end"] == 60.0 == summary["t_final"]
    assert summary["versions"]["uavland"] == uavland.__version__
    assert {"numpy", "scipy", "pydantic", "python"} <= summary["versions"].keys()
    metrics = summary["metrics"]
    assert metrics["lyapunov_initial"] == result.metrics.lyapunov_initial
    assert metrics["pairs"][0]["landed"] is False
    assert summary["samples"] == result.t.size


def test_csv_and_parquet_hold_the_numbers_of_the_result(single_run):
    out, _ = single_run
    result = uavland.Result.load(out / "result.npz")
    want = trajectory_columns(result)
    csv = read_trajectory_csv(out / "trajectory.csv")
    table = pq.read_table(out / "trajectory.parquet")
    assert list(csv) == list(want) == table.column_names
    for name, values in want.items():
        # %.17g text is an exact float64 round trip; NaN marks kinds with nothing to measure.
        np.testing.assert_array_equal(csv[name], values, err_msg=name)
        np.testing.assert_array_equal(table[name].to_numpy(), values, err_msg=name)
    np.testing.assert_array_equal(csv["t"], result.t)
    np.testing.assert_array_equal(csv["uav0_z"], result.uav_pos[:, 0, 2])
    np.testing.assert_array_equal(csv["platform0_vx"], result.platform_vel[:, 0, 0])
    np.testing.assert_array_equal(csv["lyapunov"], result.lyapunov)
    assert len(csv["t"]) == result.t.size  # one row per output time


def test_run_matches_the_library(single_run):
    """The CLI adds nothing to the model: the same numbers as simulate() in-process."""
    out, _ = single_run
    saved = uavland.Result.load(out / "result.npz")
    fresh = uavland.simulate(scenarios.single(), t_end=60.0)
    np.testing.assert_array_equal(saved.t, fresh.t)
    np.testing.assert_array_equal(saved.y, fresh.y)


def test_dt_sets_the_output_times(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", "single", "--t-end", "10", "--dt", "2.5", "--out", str(out), *FAST]) == 0
    csv = read_trajectory_csv(out / "trajectory.csv")
    np.testing.assert_array_equal(csv["t"], [0, 2.5, 5, 7.5, 10])


def test_overrides_reach_the_run(tmp_path, capsys):
    out = tmp_path / "r"
    args = ["run", "paper", "--law", "paper", "--t-end", "5", "--rtol", "1e-6", "--atol", "1e-8"]
    assert main([*args, "--out", str(out), "--quiet", *FAST]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) == 1  # --quiet: one line
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["law"], summary["t_end"], summary["rtol"], summary["atol"]) == (
        "paper",
        5.0,
        1e-6,
        1e-8,
    )
    assert load_scenario(out / "scenario.yaml").simulation.law == "paper"


def test_collision_exits_3_and_still_writes_the_summary(tmp_path, capsys):
    scen = tmp_path / "collide.yaml"
    scen.write_text(COLLIDE)
    out = tmp_path / "r"
    assert main(["run", str(scen), "--out", str(out), *FAST]) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "collision" and summary["ok"] is False
    assert (summary["contact"]["body"], summary["contact"]["other"]) == ("uav 0", "obstacle 0")
    assert "uav 0 touched obstacle 0" in summary["message"]
    assert "collision" in capsys.readouterr().out.splitlines()[0]


def test_default_out_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "single", "--t-end", "1", *FAST]) == 0
    (run,) = (tmp_path / "runs").iterdir()
    assert run.name.startswith("single-") and (run / "summary.json").exists()


def test_existing_out_is_refused(tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["run", "single", "--out", str(out), *FAST]) == 2
    assert capsys.readouterr().err == f"error: --out: {out} already exists; choose a new folder\n"
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--law", "exct"], "error: --law: unknown law 'exct' (did you mean 'exact'?)\n"),
        (["run", "--t-end", "abc"], "error: argument --t-end: expected a number, got 'abc'"),
        (["run", "--rtol", "0"], "error: argument --rtol: must be a positive finite number"),
        (["run", "--atol", "nan"], "error: argument --atol: must be a positive finite number"),
        (["run", "cross"], "error: SCENARIO: 'cross' is neither a file nor a built-in"),
        (["run", "--bogus"], "error: unrecognized arguments: --bogus"),
        (["scenario", "show", "ring8"], "error: SCENARIO: 'ring8' is neither a file"),
        (["scenario", "random", "--pairs", "0"], "error: argument --pairs: must be at least 1"),
        (["scenario"], "error: choose an action: list, show, validate or random"),
        (["frobnicate"], "error: argument COMMAND: invalid choice: 'frobnicate'"),
        (
            ["scenario", "random", "--pairs", "500", "--workspace", "210", "150", "120"],
            "error: --workspace: 210 x 150 holds 6 blocks",
        ),
    ],
)
def test_bad_arguments_are_one_line_exit_2(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(message)
    assert captured.err.count("\n") == 1
    assert captured.out == ""
    assert list(tmp_path.iterdir()) == []


def test_every_command_has_help_with_an_example():
    parser = build_parser()
    commands = [
        ["run"],
        ["scenario"],
        ["scenario", "list"],
        ["scenario", "show"],
        ["scenario", "validate"],
        ["scenario", "random"],
        ["schema"],
        ["report"],
        ["animate"],
    ]
    for cmd in commands:
        sub = parser
        for word in cmd:
            action = next(a for a in sub._actions if a.__class__.__name__ == "_SubParsersAction")
            sub = action.choices[word]
        text = sub.format_help()
        assert "example:\n  uavland " in text, cmd
    assert "examples:" in parser.format_help()


def test_help_and_version_through_the_script():
    proc = subprocess.run([*UAVLAND, "--version"], capture_output=True, text=True, timeout=60)
    assert (proc.returncode, proc.stdout) == (0, f"uavland {uavland.__version__}\n")
    proc = subprocess.run([*UAVLAND, "run", "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "example:" in proc.stdout


def test_scenario_list(capsys):
    assert main(["scenario", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == scenarios.names()
    assert {"paper", "single", "crossing", "ring-8", "cluttered"} <= set(scenarios.names())
    for line in lines:
        assert len(line.split(maxsplit=1)) == 2  # every built-in has a docstring line


def test_scenario_show_yaml_and_json(capsys):
    from uavland.scenario import parse_scenario

    assert main(["scenario", "show", "ring-8"]) == 0
    assert parse_scenario(capsys.readouterr().out) == scenarios.ring_8()
    assert main(["scenario", "show", "cluttered", "--json"]) == 0
    assert parse_scenario(capsys.readouterr().out, "json") == scenarios.cluttered()


def test_scenario_random(tmp_path, capsys):
    from uavland.scenario import parse_scenario

    argv = ["scenario", "random", "--pairs", "6", "--obstacles", "2", "--seed", "4"]
    assert main(argv) == 0
    want = scenarios.random(pairs=6, obstacles=2, seed=4)
    assert parse_scenario(capsys.readouterr().out) == want
    out = tmp_path / "r.json"
    assert main([*argv, "--workspace", "300", "250", "120", "--out", str(out)]) == 0
    got = load_scenario(out)
    assert got == scenarios.random(pairs=6, obstacles=2, seed=4, workspace=(300, 250, 120))
    assert capsys.readouterr().out == f"wrote {out} (6 pairs, 2 obstacles)\n"


def test_scenario_validate_mixed(tmp_path, capsys):
    good = tmp_path / "good.yaml"
    scenarios.single().to_file(good)
    bad = Path(__file__).parent / "data" / "bad" / "uavs-overlap.yaml"
    assert main(["scenario", "validate", str(good), str(bad)]) == 2
    captured = capsys.readouterr()
    assert captured.out == f"{good}: ok (single: 1 pairs, 0 obstacles)\n"
    assert captured.err.startswith(f"error: {bad}: pairs[1].uav.position: overlaps pairs[0].uav")


@pytest.mark.parametrize("command", ["report", "animate"])
def test_report_and_animate_need_a_run_folder(command, tmp_path, capsys):
    assert main([command, str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"error: {tmp_path}: not a run folder (no result.npz); make one with `uavland run`\n"
    )
    assert main([command, str(tmp_path / "missing")]) == 2
    assert capsys.readouterr().err == f"error: {tmp_path / 'missing'}: no such run folder\n"


def test_swallowed_sigint_still_interrupts(tmp_path, monkeypatch, capsys):
    """A SIGINT whose KeyboardInterrupt is swallowed by C code calling back into Python (as
    numba's compiler callback does) still ends the run as interrupted, leaving nothing."""
    real = uavland.simulate

    def swallowing(scenario, **kw):
        try:
            os.kill(os.getpid(), signal.SIGINT)
        except KeyboardInterrupt:
            pass  # what an "Exception ignored in callback" amounts to
        return real(scenario, **kw)

    monkeypatch.setattr(uavland, "simulate", swallowing)
    out = tmp_path / "r"
    assert main(["run", "single", "--out", str(out), *FAST]) == 130
    assert capsys.readouterr().err == "interrupted; nothing written\n"
    assert list(tmp_path.iterdir()) == []


def test_interrupt_inside_the_run_leaves_nothing(tmp_path, monkeypatch, capsys):
    """KeyboardInterrupt in the middle of the integration (deterministic, in-process)."""
    real = uavland.simulate

    def interrupted(scenario, **kw):
        def progress(t):
            if t > 1.0:
                raise KeyboardInterrupt

        return real(scenario, **{**kw, "progress": progress})

    monkeypatch.setattr(uavland, "simulate", interrupted)
    out = tmp_path / "r"
    assert main(["run", "single", "--out", str(out), *FAST]) == 130
    assert capsys.readouterr().err == "interrupted; nothing written\n"
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def warm_kernels():
    """Compile (and cache on disk) the numba kernels before timing-sensitive subprocess tests.

    A cold first run spends seconds in LLVM; a SIGINT landing inside numba's compiler callback
    is swallowed there, and the bar's timing would measure the compiler, not the run.
    """
    uavland.simulate(scenarios.get("ring-8"), t_end=1.0, rtol=1e-12, atol=1e-13)


@pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal (pty)")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_inside_the_run_leaves_no_folder(tmp_path, warm_kernels, sig):
    """A real Ctrl-C (SIGINT) or SIGTERM to a real process while it integrates.

    Synchronised on an event, not a delay: the progress bar (stderr on a pty) is drawn from
    simulate()'s progress callback, so once it shows a simulated time of 1 s or more the
    process is inside the integration (of 2200 s, seconds of work left). ``--dt 0.05``
    (44,000 stored samples) keeps the run on the step-by-step path: plain, ring-8 now takes
    0.2 s in compiled code, over before a signal can be sent.
    """
    out = tmp_path / "r"
    argv = ["run", "ring-8", "--rtol", "1e-12", "--atol", "1e-13", "--dt", "0.05"]
    code, stdout, rest = _interrupt_when_running([*argv, "--out", str(out), *FAST], tmp_path, sig)
    assert code == 130, rest[-2000:]
    assert (
        rest.decode(errors="replace")
        .replace("\r", "")
        .rstrip()
        .endswith("interrupted; nothing written")
    )
    assert stdout == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal (pty)")
def test_progress_bar_on_a_terminal(tmp_path, warm_kernels):
    """With stderr on a terminal and a run over ~1 s, tqdm draws simulated time vs t_end."""
    import pty

    out = tmp_path / "r"
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [*UAVLAND, "run", "ring-8", "--rtol", "1e-12", "--atol", "1e-13", "--dt", "0.05"]
        + ["--out", str(out), *FAST],
        stdout=subprocess.PIPE,
        stderr=slave,
        # The bar appears only after ~1 s; this run may be faster than that, so no delay.
        env=dict(os.environ, COLUMNS="100", UAVLAND_PROGRESS_DELAY="0"),
    )
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    proc.wait(timeout=300)
    os.close(master)
    text = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 0
    assert "/2200 s" in text and "simulated:" in text


def test_plotting_failure_is_a_warning_not_a_lost_run(tmp_path, monkeypatch, capsys):

    def broken(*args, **kwargs):
        raise RuntimeError("no canvas")

    monkeypatch.setattr(plotting, "write_figures", broken)
    monkeypatch.setattr(plotting, "write_report", broken)
    out = tmp_path / "r"
    assert main(["run", "single", "--t-end", "5", "--out", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "warning: figures not written: RuntimeError: no canvas",
        "warning: report not written: RuntimeError: no canvas",
    ]
    assert (out / "summary.json").exists()


def test_run_calls_the_plotting_hooks_in_the_temp_folder(tmp_path, monkeypatch, capsys):
    calls = []

    def figures(result, out_dir, formats=("png",)):
        calls.append(("figures", out_dir.name, formats, result.t[-1]))
        paths = [out_dir / "one.png", out_dir / "one.svg"]
        for path in paths:
            path.write_bytes(path.suffix.encode())
        return paths

    def report(run_dir, pngs=None):
        # The report sees the finished data files, in the folder that is not yet renamed, and
        # embeds the PNGs just written instead of drawing them again.
        have = {p.name for p in run_dir.iterdir()}
        calls.append(("report", run_dir.name, {"result.npz", "summary.json"} <= have, pngs))
        return run_dir / "report.html"

    monkeypatch.setattr(plotting, "write_figures", figures)
    monkeypatch.setattr(plotting, "write_report", report)
    out = tmp_path / "r"
    assert main(["run", "single", "--t-end", "5", "--out", str(out), "--svg"]) == 0
    (fig_call, rep_call) = calls
    assert fig_call[0] == "figures" and fig_call[1] != "r" and fig_call[2] == ("png", "svg")
    assert rep_call == ("report", fig_call[1], True, {"one": b".png"})


def test_animate_passes_its_options(tmp_path, monkeypatch, capsys):
    run = tmp_path / "r"
    assert main(["run", "single", "--t-end", "5", "--out", str(run), *FAST]) == 0
    seen = {}

    def animate(run_dir, **kw):
        seen.update(kw, run_dir=run_dir)
        return run_dir / "animation.gif"

    monkeypatch.setattr(plotting, "animate_run", animate)
    argv = ["animate", str(run), "--fps", "12", "--duration", "3", "--format", "gif"]
    assert main(argv) == 0
    assert seen == {"run_dir": run, "fps": 12, "duration": 3.0, "fmt": "gif", "progress": False}
    assert capsys.readouterr().out.endswith(f"wrote {run / 'animation.gif'}\n")


@pytest.mark.slow
def test_full_run_with_figures_and_report(tmp_path):
    out = tmp_path / "paper"
    proc = subprocess.run(
        [*UAVLAND, "run", "--out", str(out)], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    names = {p.name for p in out.iterdir()}
    assert {"report.html", "summary.json", "result.npz"} <= names
    assert any(n.endswith(".png") for n in names)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "landed"


def _interrupt_when_running(argv: list[str], cwd: Path, sig=signal.SIGINT):
    """Run ``uavland ARGV`` with stderr on a pty, send ``sig`` once its progress bar shows a
    simulated time of 1 s or more (inside the integration); (exit status, stdout, what the
    pty showed after the signal)."""
    import pty
    import re

    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [*UAVLAND, *argv],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=slave,
        text=True,
        env=dict(os.environ, COLUMNS="100", UAVLAND_PROGRESS_DELAY="0"),
    )
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 120
    while not re.search(rb"\| *[1-9][0-9]*/2200 s", seen) and time.monotonic() < deadline:
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        seen += data
    assert re.search(rb"\| *[1-9][0-9]*/2200 s", seen), seen[-500:]
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(sig)
    rest = b""
    while True:  # drain the pty so the child never blocks on a full terminal
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        rest += data
    stdout, _ = proc.communicate(timeout=120)
    os.close(master)
    return proc.returncode, stdout, rest


@pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal (pty)")
@pytest.mark.parametrize("out", [None, "deep/er/r"], ids=["default-runs-folder", "new-parents"])
def test_ctrl_c_mid_run_leaves_no_empty_folder(tmp_path, warm_kernels, out):
    """Before: checking --out made its missing parents (runs/ for the default folder), and a
    Ctrl-C left them behind, empty. Now an interrupted run leaves nothing."""
    argv = ["run", "ring-8", "--rtol", "1e-12", "--atol", "1e-13", "--dt", "0.05", *FAST]
    argv += [] if out is None else ["--out", out]
    code, stdout, _ = _interrupt_when_running(argv, tmp_path)
    assert code == 130 and stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_a_second_ctrl_c_while_cleaning_up_still_leaves_nothing(tmp_path, monkeypatch, capsys):
    """Ctrl-C just before the run folder is committed (its files written in the temp folder),
    and a second Ctrl-C while the temp folder is being removed: nothing is left, neither the
    temp folder nor the parents that --out made."""
    import uavland.atomic
    import uavland.cli.commands

    real_check, calls = uavland.cli.commands._check_interrupt, []

    def interrupt_before_commit():
        calls.append(1)
        if len(calls) == 2:  # the first call is after simulate(), the second before commit
            raise KeyboardInterrupt
        real_check()

    real_rmtree = uavland.atomic.shutil.rmtree

    def rmtree_interrupted(path, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)  # the user presses Ctrl-C again
        real_rmtree(path, *args, **kwargs)

    monkeypatch.setattr(uavland.cli.commands, "_check_interrupt", interrupt_before_commit)
    monkeypatch.setattr(uavland.atomic.shutil, "rmtree", rmtree_interrupted)
    out = tmp_path / "a" / "b" / "r"
    assert main(["run", "single", "--t-end", "5", "--out", str(out), *FAST]) == 130
    assert capsys.readouterr().err == "interrupted; nothing written\n"
    assert len(calls) == 2
    assert list(tmp_path.iterdir()) == []
