"""The bodies of the ``uavland`` commands (cli/__init__.py parses the arguments and calls them).

Each ``_cmd_*`` takes the parsed arguments and returns the exit status; bad input is an
:class:`~uavland.fileformat.InputError`, which ``cli.main`` prints as one line (exit 2).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

from uavland.atomic import removing_new_parents
from uavland.compile_clock import CLOCK
from uavland.fileformat import InputError, check_writable, suggest, writing
from uavland.scenario import unknown_law

EXIT_OK = 0
EXIT_INPUT = 2
EXIT_RUN_FAILED = 3
EXIT_INTERRUPTED = 130


_SIGNALLED: list[int] = []


def _raise_interrupt(signum, frame):
    # Remember the signal too: a KeyboardInterrupt raised while C code is calling back into
    # Python (numba's compiler, a solver's callback) can be swallowed there, and the run must
    # still end as interrupted (see _check_interrupt).
    _SIGNALLED.append(signum)
    raise KeyboardInterrupt


def _check_interrupt() -> None:
    """Raise KeyboardInterrupt if SIGINT/SIGTERM arrived, even if it was swallowed."""
    if _SIGNALLED:
        raise KeyboardInterrupt


COMPILE_NOTE = (
    "note: numba is compiling uavland's kernels, once after an install or an upgrade (a minute "
    "or two on 2 cores); later runs load them from its cache"
)


def compile_note(args) -> Callable[[], None]:
    """What to do at the command's first numba compile: say so in one line on an interactive
    stderr (not with --quiet), above any progress bar."""

    def note() -> None:
        if getattr(args, "quiet", False) or not sys.stderr.isatty():
            return
        from tqdm import tqdm

        tqdm.write(COMPILE_NOTE, file=sys.stderr)

    return note


def _check_law_option(args) -> None:
    """--law must name a registered control law."""
    from uavland.model.control import LAWS

    if args.law is not None and args.law not in LAWS:
        raise InputError("--law", unknown_law(args.law))


# -- scenarios --------------------------------------------------------------------------------
def _resolve_scenario(spec: str):
    """A scenario from a file path or a built-in name; InputError otherwise."""
    from uavland.scenario import builtins as scenarios
    from uavland.scenario import load_scenario

    path = Path(spec)
    if path.exists() or path.suffix.lower() in (".yaml", ".yml", ".json"):
        return load_scenario(path), str(path)
    if spec in scenarios.BUILTIN:
        return scenarios.get(spec), spec
    raise InputError(
        "SCENARIO",
        f"{spec!r} is neither a file nor a built-in scenario{suggest(spec, scenarios.names())}"
        f"; built-in: {', '.join(scenarios.names())}",
    )


def _cmd_list(args) -> int:
    from uavland.scenario import builtins as scenarios

    width = max(len(name) for name in scenarios.names())
    for name in scenarios.names():
        doc = (scenarios.BUILTIN[name].__doc__ or "").strip().splitlines()
        print(f"{name:<{width}} {doc[0] if doc else ''}")
    return EXIT_OK


def _cmd_show(args) -> int:
    from uavland.scenario import scenario_to_json, scenario_to_yaml

    scenario, _ = _resolve_scenario(args.name)
    sys.stdout.write(scenario_to_json(scenario) if args.json else scenario_to_yaml(scenario))
    return EXIT_OK


def _cmd_validate(args) -> int:
    from uavland.scenario import load_scenario

    status = EXIT_OK
    for path in args.files:
        try:
            s = load_scenario(path)
        except InputError as exc:
            # File-level problems already name the file; field problems get it prepended.
            named = exc.path == str(path)
            print(f"error: {exc}" if named else f"error: {path}: {exc}", file=sys.stderr)
            status = EXIT_INPUT
        else:
            print(f"{path}: ok ({s.name}: {s.n} pairs, {s.q} obstacles)")
    return status


def _cmd_random(args) -> int:
    from uavland.scenario import builtins as scenarios
    from uavland.scenario import save_scenario, scenario_to_yaml

    try:
        scenario = scenarios.random(
            pairs=args.pairs,
            obstacles=args.obstacles,
            seed=args.seed,
            workspace=args.workspace,
            name=args.name,
        )
    except ValueError as exc:
        text = str(exc)
        path, _, problem = text.partition(": ")
        raise InputError(f"--{path}", problem or text) from None
    if args.out is None:
        sys.stdout.write(scenario_to_yaml(scenario))
    else:
        with writing(args.out, kind="file", probe=True):
            save_scenario(scenario, args.out)
        print(f"wrote {args.out} ({scenario.n} pairs, {scenario.q} obstacles)")
    return EXIT_OK


def _cmd_schema(args) -> int:
    from uavland.scenario import scenario_schema

    print(json.dumps(scenario_schema(), indent=2))
    return EXIT_OK


# -- run --------------------------------------------------------------------------------------
def _with_run_options(scenario, args):
    """The scenario with --law, --t-end, --rtol, --atol and --rate applied (InputError if bad)."""
    _check_law_option(args)
    settings = scenario.simulation.model_dump()
    if args.law is not None:
        settings["law"] = args.law
    for key in ("t_end", "rtol", "atol"):
        if getattr(args, key) is not None:
            settings[key] = getattr(args, key)
    scenario = scenario.model_copy(
        update={"simulation": scenario.simulation.model_validate(settings)}
    )
    if args.rate is not None:
        control = {**scenario.control.model_dump(), "rate": args.rate}
        try:
            scenario = scenario.with_updates(control=control)
        except ValueError as exc:  # pydantic's ValidationError and ScenarioError
            raise InputError("--rate", str(exc).splitlines()[0]) from None
    return scenario


def _every_sample(scenario) -> int | None:
    """max_points of ``uavland run``: every control sample for a sampled run with sensing (the
    report rebuilds the platform estimate from them), else simulate's default."""
    rate = scenario.control.rate
    if scenario.sensing is None or rate is None:
        return None
    return math.ceil(scenario.simulation.t_end * rate) + 2


def _cmd_run(args) -> int:
    import numpy as np

    from uavland import simulate
    from uavland.output import runfolder

    scenario, source = _resolve_scenario(args.scenario)
    scenario = _with_run_options(scenario, args)
    t_end = scenario.simulation.t_end
    t_eval = None
    if args.dt is not None and scenario.control.rate is not None:
        raise InputError("--dt", "a sampled run (control.rate) stores its control samples")
    if args.dt is not None:
        t_eval = np.unique(np.append(np.arange(0.0, t_end, args.dt), t_end))
    out = args.out if args.out is not None else runfolder.default_folder(scenario.name)
    if out.exists():
        raise InputError("--out", f"{out} already exists; choose a new folder")
    # the parents that checking --out makes go again if the run is interrupted or fails:
    # what is left is the complete run folder or nothing
    with removing_new_parents(out):
        check_writable(out)  # before the run, not after it
        show_bar = not args.quiet and sys.stderr.isatty()
        start, compiling = time.perf_counter(), CLOCK.seconds
        with runfolder.progress_bar(t_end, show_bar) as update:
            result = simulate(
                scenario, t_eval=t_eval, max_points=_every_sample(scenario), progress=update
            )
        _check_interrupt()
        wall, compiling = time.perf_counter() - start, CLOCK.seconds - compiling
        with writing(out):
            written = runfolder.write_run(
                result,
                out,
                scenario_source=source,
                wall_time_s=wall,
                compile_time_s=compiling,
                command=["uavland", *args.argv],
                figures=not args.no_figures,
                svg=args.svg,
                report=not args.no_report,
                before_commit=_check_interrupt,
            )
    for w in written.warnings:
        print(f"warning: {w}", file=sys.stderr)
    lines = runfolder.summary_lines(result, out, wall, compiling)
    print(lines[0] if args.quiet else "\n".join(lines))
    return EXIT_OK if result.status.ok else EXIT_RUN_FAILED


def _cmd_check(args) -> int:
    from uavland.analysis.feasibility import check_scenario
    from uavland.output import runfolder

    scenario, _ = _resolve_scenario(args.scenario)
    _check_law_option(args)
    if args.rate is None and getattr(scenario, "control", None) is not None:
        args.rate = scenario.control.rate
    result = check_scenario(scenario, rate=args.rate, law=args.law)
    text = json.dumps(runfolder.json_safe(result.to_dict()), indent=2) if args.json else None
    print(text or "\n".join(result.lines()))
    return EXIT_OK if result.feasible else EXIT_RUN_FAILED


# -- report / animate -------------------------------------------------------------------------
def _run_dir(path: Path) -> Path:
    if not path.is_dir():
        raise InputError(str(path), "no such run folder")
    if not (path / "result.npz").is_file():
        raise InputError(str(path), "not a run folder (no result.npz); make one with `uavland run`")
    return path


def _cmd_report(args) -> int:
    from uavland.output.plotting import write_report

    run_dir = _run_dir(args.run_dir)
    with writing(run_dir / "report.html", "RUN_DIR", kind="file"):
        path = write_report(run_dir)
    print(f"wrote {path}")
    return EXIT_OK


def _cmd_animate(args) -> int:
    from uavland.output.plotting import animate_run

    run_dir = _run_dir(args.run_dir)
    with writing(run_dir / f"animation.{args.fmt}", "RUN_DIR", kind="file", probe=True):
        path = animate_run(
            run_dir,
            fps=args.fps,
            duration=args.duration,
            fmt=args.fmt,
            progress=not args.quiet and sys.stderr.isatty(),
        )
    print(f"wrote {path}")
    return EXIT_OK


# -- sweep ------------------------------------------------------------------------------------
def _sweep_values(items: list[str]) -> tuple[str, list]:
    import yaml

    if len(items) < 2:
        raise InputError("--set", f"give a field and at least one value, got {' '.join(items)!r}")
    field, *texts = items
    values = []
    for text in texts:
        try:
            values.append(yaml.safe_load(text))
        except yaml.YAMLError:
            raise InputError(f"--set {field}", f"cannot read value {text!r}") from None
    return field, values


def _cmd_sweep(args) -> int:
    from uavland.studies import sweep

    base, _ = _resolve_scenario(args.scenario)
    if not args.set:
        raise InputError("--set", "give at least one --set FIELD VALUE... to sweep")
    grid = dict(_sweep_values(items) for items in args.set)
    _check_law_option(args)
    out = args.out if args.out is not None else sweep.default_file(base.name)
    if out.suffix.lower() not in (".csv", ".parquet"):
        raise InputError("--out", f"{out}: write .csv or .parquet")
    runs = sweep.grid(base, grid)
    options = {k: getattr(args, k) for k in ("law", "t_end", "rtol", "atol")}
    settings = sweep.settings_of(base, grid, options)
    scheduler = dask_scheduler(args.scheduler)  # before anything is written
    start = time.perf_counter()
    try:
        with writing(out, kind="file", probe=True):
            written = sweep.run_to_file(
                out,
                runs,
                settings,
                scheduler=scheduler,
                num_workers=args.workers,
                progress=not args.quiet and sys.stderr.isatty(),
                **{k: v for k, v in options.items() if v is not None},
            )
    except KeyboardInterrupt:
        print(
            f"interrupted; finished runs kept in {sweep.parts_folder(out)}/, the same "
            "command resumes",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    wall = time.perf_counter() - start
    table, done = written.table, written.progress
    if done.done_before:
        print(f"resumed: {done.done_before} of {done.total} runs were done; ran {done.ran}")
    statuses = ", ".join(f"{n} {status}" for status, n in table.status_counts().items())
    print(f"{len(table)} runs in {wall:.1f} s ({args.scheduler}): {statuses}; wrote {out}")
    return EXIT_OK if all(row["status"] in ("landed", "max_time") for row in table) else 3


# -- robustness -------------------------------------------------------------------------------
CLIENTS: list = []  # the cluster clients a command opened; cli.main closes them


def dask_scheduler(name: str):
    """--scheduler: a local Dask scheduler's name, or a ``dask.distributed.Client`` for an
    address (InputError if it cannot connect)."""
    if name in ("processes", "threads", "synchronous"):
        return name
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputError(
            "--scheduler", "a cluster address needs pip install 'uavland[cluster]'"
        ) from None
    try:
        client = Client(name, timeout=10)
    except (OSError, ValueError) as exc:
        raise InputError("--scheduler", f"cannot connect to {name}: {exc}") from None
    CLIENTS.append(client)
    return client


def close_clients() -> None:
    """Close the cluster clients opened by :func:`dask_scheduler` (the cluster stays up)."""
    while CLIENTS:
        CLIENTS.pop().close()


def _cmd_robustness(args) -> int:
    from uavland.studies import robustness as rb

    scenario, _ = _resolve_scenario(args.scenario)
    scenario = _with_run_options(scenario, args)
    base = rb.Uncertainties() if args.study is None else rb.load_study_file(args.study)
    flags = {
        name: getattr(args, name)
        for name in ("jitter_uav", "jitter_platform", "gain_scale", "radius_scale", "jitter_target")
        if getattr(args, name) is not None
    }
    try:
        uncertainties = dataclasses.replace(base, **flags)
    except InputError as exc:
        raise InputError("--" + exc.path.replace("_", "-"), exc.problem) from None
    scheduler = dask_scheduler(args.scheduler)
    if not args.out.exists():
        check_writable(args.out)
    show_bar = not args.quiet and sys.stderr.isatty()
    start = time.perf_counter()

    def bar(done: int, failed: int, total: int) -> None:
        rate = (done - first[0]) / max(time.perf_counter() - start, 1e-9)
        print(
            f"\r{done}/{total} trials, {failed} failed, {rate:.1f} trials/s",
            end="",
            file=sys.stderr,
            flush=True,
        )

    first = [None]

    def progress(done: int, failed: int, total: int) -> None:
        if first[0] is None:
            first[0] = done
        if show_bar:
            bar(done, failed, total)

    try:
        with writing(args.out):
            study = rb.robustness(
                scenario,
                args.trials,
                args.seed,
                args.out,
                uncertainties,
                scheduler=scheduler,
                num_workers=args.workers,
                progress=progress,
            )
    except KeyboardInterrupt:
        print(
            f"\ninterrupted; finished trials kept in {args.out / rb.PARTS}/, the same command "
            "resumes",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if show_bar:
        print(file=sys.stderr)
    wall = time.perf_counter() - start
    stats = study.stats
    if study.done_before:
        print(f"resumed: {study.done_before} of {stats.trials} trials were done; ran {study.ran}")
    counts = ", ".join(f"{n} {s}" for s, n in stats.status_counts.items())
    lo, hi = stats.interval
    print(f"{stats.trials} trials in {wall:.1f} s: {counts}")
    print(
        f"success {stats.successes}/{stats.trials} = {100 * stats.success:.1f} % "
        f"(Wilson 95 %: {100 * lo:.1f}-{100 * hi:.1f} %); wrote {args.out}/report.html"
    )
    for w in stats.worst:
        if not w.success:
            print(
                f"worst: trial {w.trial} (seed {w.seed}) {w.status}; replay: uavland run "
                f"{args.out}/replay/trial-{w.trial:06d}.yaml"
            )
    return EXIT_OK


# -- fly ---------------------------------------------------------------------------------------
def _cmd_fly(args) -> int:
    from uavland.flight import (
        CarParams,
        RotorPyMissing,
        fly_run_dir,
        load_vehicle,
        make_wind,
        require_rotorpy,
    )

    run_dir = _run_dir(args.run_dir)
    try:
        require_rotorpy()
    except RotorPyMissing as exc:
        raise InputError("", str(exc)) from None
    try:
        vehicle = load_vehicle(args.vehicle)
    except ValueError as exc:
        raise InputError("--vehicle", str(exc)) from None
    try:
        wind = make_wind(args.wind)
    except ValueError as exc:
        raise InputError("--wind", str(exc)) from None
    files = fly_run_dir(
        run_dir,
        vehicle,
        wind=wind,
        rate=args.rate,
        t_end=args.t_end,
        tolerance=args.tolerance,
        car=None if args.no_cars else CarParams(),
    )
    print("\n".join(files.report.lines()))
    print(f"wrote {files.json_path} and {files.figure_path}")
    return EXIT_OK if files.report.ok else EXIT_RUN_FAILED
