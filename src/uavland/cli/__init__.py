"""The ``uavland`` command: a thin front end over the library (docs/cli.md documents it).

Exit status: 0 success (a run that reached t_end), 2 bad input or an output that cannot be
written (one line on stderr, nothing written), 3 a run that ended in a collision, out of
bounds or a solver failure (its folder is still written and summary.json says why), 130
interrupted (nothing written; a sweep keeps its finished runs and resumes).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from uavland.compile_clock import CLOCK
from uavland.fileformat import InputError

__all__ = ["main", "build_parser"]

from uavland.cli.commands import (  # noqa: F401  (EXIT_RUN_FAILED: part of the module's API)
    _SIGNALLED,
    EXIT_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_RUN_FAILED,
    _cmd_animate,
    _cmd_check,
    _cmd_fly,
    _cmd_list,
    _cmd_random,
    _cmd_report,
    _cmd_robustness,
    _cmd_run,
    _cmd_schema,
    _cmd_show,
    _cmd_sweep,
    _cmd_validate,
    _raise_interrupt,
    close_clients,
    compile_note,
)
from uavland.cli.tune import cmd_tune as _cmd_tune


# -- argument parsing -------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``error: argument --t-end: ... (see ... --help)``."""

    def error(self, message: str):  # noqa: D102 - argparse API
        self.exit(EXIT_INPUT, f"error: {message} (see `{self.prog} --help`)\n")


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


def _nonnegative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def _count(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        return value

    return parse


def _add(sub, name: str, help_: str, example: str) -> _Parser:
    return sub.add_parser(
        name,
        help=help_,
        description=help_,
        epilog=f"example:\n  {example}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


# Options shared by several commands, declared once: name -> (flags, argparse keywords).
# A command adds one with _option(parser, name, help=...) (keywords given there override).
_OPTIONS: dict[str, tuple[tuple[str, ...], dict]] = {
    "scenario": (("scenario",), {"nargs": "?", "default": "paper", "metavar": "SCENARIO"}),
    "law": (("--law",), {"help": "control law: exact (default), paper or relative"}),
    "t_end": (("--t-end",), {"type": _positive, "metavar": "T", "help": "final time (s)"}),
    "rtol": (("--rtol",), {"type": _positive, "metavar": "R", "help": "relative tolerance"}),
    "atol": (("--atol",), {"type": _positive, "metavar": "A", "help": "absolute tolerance"}),
    "quiet": (("--quiet", "-q"), {"action": "store_true", "help": "no progress bar"}),
    "rate": (("--rate",), {"type": _positive, "metavar": "HZ", "help": "control rate (Hz)"}),
    "run_dir": (("run_dir",), {"type": Path, "metavar": "RUN_DIR"}),
}


def _option(parser: _Parser, name: str, **overrides) -> None:
    flags, keywords = _OPTIONS[name]
    parser.add_argument(*flags, **{**keywords, **overrides})


def _add_simulation_options(parser: _Parser) -> None:
    """--law, --t-end, --rtol, --atol: override the scenario's ``simulation`` settings."""
    for name in ("law", "t_end", "rtol", "atol"):
        _option(parser, name)


def build_parser() -> _Parser:
    """The argument parser of ``uavland`` (every command has ``--help`` with an example)."""
    from uavland.version import __version__

    parser = _Parser(
        prog="uavland",
        description="Simulate Lyapunov-based landing of UAVs on moving ground platforms.",
        epilog=(
            "examples:\n"
            "  uavland run                          # the paper's Table I\n"
            "  uavland scenario show paper > mine.yaml\n"
            "  uavland scenario validate mine.yaml\n"
            "  uavland run mine.yaml --t-end 600 --out runs/mine"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"uavland {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add_run(sub)
    _add_scenario(sub)
    _add_schema(sub)
    _add_report(sub)
    _add_animate(sub)
    _add_sweep(sub)
    _add_robustness(sub)
    _add_tune(sub)
    _add_fly(sub)
    _add_check(sub)
    return parser


def _add_run(sub) -> None:
    """The ``run`` command."""
    run = _add(
        sub,
        "run",
        "Simulate a scenario and write a run folder.",
        "uavland run crossing --t-end 600 --out runs/crossing",
    )
    _option(
        run,
        "scenario",
        help="a scenario file (.yaml, .yml, .json) or a built-in name (default: paper)",
    )
    _add_simulation_options(run)
    run.add_argument(
        "--dt",
        type=_positive,
        metavar="S",
        help="store the state every S seconds (default: every solver step)",
    )
    run.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="run folder to create (default runs/<name>-<timestamp>/); must not exist",
    )
    _option(run, "quiet", help="no progress bar; print one line only")
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.add_argument("--no-report", action="store_true", help="skip report.html")
    run.add_argument("--svg", action="store_true", help="write SVG figures next to the PNGs")
    _option(run, "rate", help="a sampled (digital) controller at HZ: sets control.rate")
    run.set_defaults(func=_cmd_run)


def _add_scenario(sub) -> None:
    """The ``scenario`` command."""
    scen = _add(
        sub,
        "scenario",
        "List, show, validate or generate scenarios.",
        "uavland scenario show paper > mine.yaml",
    )
    scen_sub = scen.add_subparsers(dest="action", metavar="ACTION", parser_class=_Parser)
    s_list = _add(scen_sub, "list", "List the built-in scenarios.", "uavland scenario list")
    s_list.set_defaults(func=_cmd_list)
    s_show = _add(
        scen_sub,
        "show",
        "Print a scenario, every default filled in, as YAML you can save and edit.",
        "uavland scenario show ring-8 > ring.yaml",
    )
    s_show.add_argument("name", metavar="NAME", help="a built-in name or a scenario file")
    s_show.add_argument("--json", action="store_true", help="print JSON instead of YAML")
    s_show.set_defaults(func=_cmd_show)
    s_val = _add(
        scen_sub,
        "validate",
        "Check scenario files; one line per file, exit status 2 if any is invalid.",
        "uavland scenario validate mine.yaml other.json",
    )
    s_val.add_argument("files", nargs="+", metavar="FILE", type=Path)
    s_val.set_defaults(func=_cmd_validate)
    s_rand = _add(
        scen_sub,
        "random",
        "Write a valid random scenario (Table I radii and gains, no initial overlap).",
        "uavland scenario random --pairs 20 --obstacles 5 --seed 1 --out random20.yaml",
    )
    s_rand.add_argument(
        "--pairs", type=_count(1), required=True, metavar="N", help="number of pairs (>= 1)"
    )
    s_rand.add_argument(
        "--obstacles", type=_count(0), default=0, metavar="Q", help="number of obstacles (0)"
    )
    s_rand.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (0)")
    s_rand.add_argument(
        "--workspace",
        type=_positive,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="box size (m); default grows with N",
    )
    s_rand.add_argument("--name", help="scenario name (default random-n<N>-q<Q>-s<S>)")
    s_rand.add_argument(
        "--out", type=Path, metavar="FILE", help="write here (.json for JSON) instead of stdout"
    )
    s_rand.set_defaults(func=_cmd_random)
    scen.set_defaults(func=lambda args: _missing_action(scen))


def _add_schema(sub) -> None:
    """The ``schema`` command."""
    schema = _add(
        sub,
        "schema",
        "Print the JSON Schema of scenario files (generated from the pydantic models).",
        "uavland schema > uavland-scenario.schema.json",
    )
    schema.set_defaults(func=_cmd_schema)


def _add_report(sub) -> None:
    """The ``report`` command."""
    report = _add(
        sub,
        "report",
        "Write report.html into a run folder made by `uavland run`.",
        "uavland report runs/paper-20260101-120000",
    )
    _option(report, "run_dir")
    report.set_defaults(func=_cmd_report)


def _add_animate(sub) -> None:
    """The ``animate`` command."""
    anim = _add(
        sub,
        "animate",
        "Render an animation of a run folder made by `uavland run`.",
        "uavland animate runs/paper-20260101-120000 --fps 30 --duration 20 --format gif",
    )
    _option(anim, "run_dir")
    anim.add_argument("--fps", type=_count(1), default=30, help="frames per second (30)")
    anim.add_argument(
        "--duration", type=_positive, default=20.0, help="length of the video in s (20)"
    )
    anim.add_argument("--format", choices=("mp4", "gif"), default="mp4", dest="fmt")
    _option(anim, "quiet")
    anim.set_defaults(func=_cmd_animate)


def _add_sweep(sub) -> None:
    """The ``sweep`` command."""
    sweep = _add(
        sub,
        "sweep",
        "Run a grid of parameter values on Dask and write one summary row per run.",
        "uavland sweep paper --set gains.zeta 1 5 25 --set gains.alpha 10 100 --t-end 600",
    )
    _option(sweep, "scenario", help="the base scenario: a file or a built-in name (default: paper)")
    sweep.add_argument(
        "--set",
        nargs="+",
        action="append",
        default=[],
        metavar=("FIELD", "VALUE"),
        help="a field path and its values, e.g. --set gains.zeta 1 5 25 or "
        "--set gains.delta_uav [10,10,10] [20,20,20]; repeat for a grid",
    )
    _add_simulation_options(sweep)
    sweep.add_argument(
        "--scheduler",
        default="processes",
        metavar="NAME|ADDRESS",
        help="processes (default), threads, synchronous, or a dask.distributed "
        "scheduler address such as tcp://host:8786 (its workers must share the file system)",
    )
    sweep.add_argument("--workers", type=_count(1), metavar="N", help="worker count (all cores)")
    sweep.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        help="table to write, .csv or .parquet (default sweeps/<name>-<timestamp>.csv)",
    )
    _option(sweep, "quiet")
    sweep.set_defaults(func=_cmd_sweep)


def _add_robustness(sub) -> None:
    """The ``robustness`` command."""
    rob = _add(
        sub,
        "robustness",
        "Run many seeded trials of a scenario (disturbances, jitter, gain perturbations) on Dask;"
        " success rate with a Wilson 95-percent interval, report.html; resumable.",
        "uavland robustness soft.yaml --trials 200 --seed 1 --out study --jitter-uav 0.5",
    )
    _option(rob, "scenario", help="a scenario file or a built-in name (default: paper)")
    rob.add_argument("--trials", type=_count(1), required=True, metavar="N", help="trial count")
    rob.add_argument("--seed", type=_count(0), default=0, metavar="S", help="study seed (0)")
    rob.add_argument("--out", type=Path, required=True, metavar="DIR", help="study folder")
    for flag, what in (("--jitter-uav", "UAV"), ("--jitter-platform", "platform")):
        rob.add_argument(
            flag,
            type=_nonnegative,
            metavar="M",
            help=f"std (m) of the {what}s' initial-position jitter per axis (0)",
        )
    rob.add_argument(
        "--gain-scale", type=_nonnegative, metavar="F", help="each gain times U(1-F, 1+F), F < 1"
    )
    rob.add_argument(
        "--radius-scale",
        type=_nonnegative,
        metavar="F",
        help="each UAV and platform radius times U(1-F, 1+F), F < 1 (0)",
    )
    rob.add_argument(
        "--jitter-target", type=_nonnegative, metavar="M", help="std (m) of target x, y jitter"
    )
    rob.add_argument(
        "--study",
        type=Path,
        metavar="FILE",
        help="YAML study file: uncertainties: {jitter_uav: M, ...}; flags given override it",
    )
    _add_simulation_options(rob)
    _option(rob, "rate")
    rob.add_argument(
        "--scheduler",
        default="processes",
        metavar="NAME|ADDRESS",
        help="processes (default), threads, synchronous, or a dask.distributed "
        "scheduler address such as tcp://host:8786",
    )
    rob.add_argument("--workers", type=_count(1), metavar="N", help="worker count (all cores)")
    _option(rob, "quiet")
    rob.set_defaults(func=_cmd_robustness)


def _add_tune(sub) -> None:
    """The ``tune`` command."""
    tune = _add(
        sub,
        "tune",
        "Tune the gains and attraction shaping with optuna (SQLite study in DIR, resumable) for"
        " the fastest landing within the vehicle limits and clearances; writes best.yaml,"
        " trials.csv, report.html.",
        "uavland tune paper-realizable --trials 100 --out tuned --t-end 900",
    )
    _option(tune, "scenario", help="a scenario file or a built-in name (default: paper)")
    tune.add_argument(
        "--trials",
        type=_count(1),
        required=True,
        metavar="N",
        help="finished trials wanted in the study (a rerun continues it)",
    )
    tune.add_argument("--out", type=Path, required=True, metavar="DIR", help="study folder")
    tune.add_argument("--seed", type=_count(0), default=0, metavar="S", help="sampler seed (0)")
    tune.add_argument(
        "--margin",
        type=_nonnegative,
        default=0.5,
        metavar="M",
        help="clearance every kind must keep, m (0.5)",
    )
    tune.add_argument(
        "--ground-tol",
        type=_nonnegative,
        default=1.5,
        metavar="M",
        help="largest height change of a platform, m (1.5)",
    )
    tune.add_argument(
        "--robust",
        type=_count(0),
        default=0,
        metavar="K",
        help="score each trial by its worst of K disturbed runs (0: one run)",
    )
    tune.add_argument(
        "--space",
        type=Path,
        metavar="FILE",
        help="YAML mapping parameter: [low, high] (default: docs/practice.md)",
    )
    _add_simulation_options(tune)
    _option(tune, "rate")
    tune.add_argument(
        "--scheduler",
        default="processes",
        metavar="NAME|ADDRESS",
        help="processes (default), threads, synchronous, or a dask.distributed address",
    )
    tune.add_argument("--workers", type=_count(1), metavar="N", help="worker count (all cores)")
    tune.add_argument(
        "--batch", type=_count(1), metavar="B", help="trials asked of optuna at once (2 per worker)"
    )
    _option(tune, "quiet")
    tune.set_defaults(func=_cmd_tune)


def _add_fly(sub) -> None:
    """The ``fly`` command."""
    fly = _add(
        sub,
        "fly",
        "Fly a run's plan: a RotorPy quadrotor per UAV, a car per platform; writes flight.json,"
        " flight.png (needs the extra uavland[quadrotor]).",
        "uavland fly runs/paper-20260101-120000 --vehicle hummingbird --wind gust:2,0,0:1:2",
    )
    fly.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    fly.add_argument(
        "--vehicle",
        default="crazyflie",
        metavar="NAME|FILE",
        help="crazyflie (default), crazyflie-brushless, hummingbird, px4-sih, or a YAML/JSON"
        " file of RotorPy quad_params",
    )
    fly.add_argument(
        "--wind",
        default="none",
        help="none (default) | constant:WX,WY,WZ |"
        " sinusoid:AX,AY,AZ:FX,FY,FZ | gust:MX,MY,MZ:SIGMA:TAU[:SEED] (m/s, Hz, s)",
    )
    fly.add_argument(
        "--rate",
        type=_positive,
        default=100.0,
        metavar="HZ",
        help="control and sampling rate (100)",
    )
    fly.add_argument("--t-end", type=_positive, metavar="T", help="fly only t in [0, T] s")
    fly.add_argument(
        "--tolerance",
        type=_positive,
        default=1.0,
        metavar="M",
        help="tracking error counted as lost (1 m)",
    )
    fly.add_argument("--no-cars", action="store_true", help="skip the platforms' cars")
    fly.set_defaults(func=_cmd_fly)


def _add_check(sub) -> None:
    """The ``check`` command."""
    check = _add(
        sub,
        "check",
        "Before any run: peak accelerations at t = 0 against the vehicle limits and the lowest "
        "stable control rate per damping gain (exit 0 feasible, 3 not).",
        "uavland check paper --rate 50",
    )
    _option(check, "scenario")
    _option(check, "rate", help="control rate of a sampled controller")
    _option(check, "law", metavar="NAME", help="control law (the scenario's by default)")
    check.add_argument("--json", action="store_true", help="print the items as JSON")
    check.set_defaults(func=_cmd_check)


def _missing_action(parser: _Parser) -> int:
    print(
        f"error: choose an action: list, show, validate or random (see `{parser.prog} --help`)",
        file=sys.stderr,
    )
    return EXIT_INPUT


# -- entry point ------------------------------------------------------------------------------
def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``uavland`` command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already printed
        return exc.code if isinstance(exc.code, int) else EXIT_INPUT
    args.argv = argv
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_INPUT
    previous = {}
    _SIGNALLED.clear()
    with contextlib.suppress(ValueError):  # not the main thread: keep the default handlers
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, _raise_interrupt)
    try:
        with CLOCK.on_first_compile(compile_note(args)):
            return args.func(args)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `uavland scenario show paper | head`
        # Python would complain again while flushing stdout at exit; point it at devnull.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_OK
    finally:
        close_clients()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == "__main__":
    sys.exit(main())
