"""Run folders: the files of one run, written and read in one place.

A run folder (what ``uavland run`` writes; docs/cli.md lists every file) holds
``scenario.yaml``, ``result.npz`` (:meth:`uavland.simulation.result.Result.save`),
``trajectory.csv`` and
``trajectory.parquet`` (:func:`uavland.output.tables.trajectory_columns`), ``summary.json``, the
figures
and ``report.html`` (:mod:`uavland.output.plotting`). :func:`write_run` writes them all into a
temporary folder renamed into place at the end, so a folder is complete or absent;
:func:`load_run` reads one back; :func:`progress_bar` is the bar ``uavland run`` shows.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import hashlib
import json
import math
import os
import platform
import re
import shutil
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from uavland.analysis.plant import plant_summary
from uavland.atomic import atomic_dir
from uavland.compile_clock import CLOCK
from uavland.output import plotting
from uavland.output.tables import trajectory_columns, write_trajectory_csv, write_trajectory_parquet
from uavland.scenario import scenario_to_yaml
from uavland.simulation.result import Result

__all__ = [
    "RESULT_NAME",
    "WrittenRun",
    "LoadedRun",
    "write_run",
    "load_run",
    "summary_of",
    "summary_lines",
    "default_folder",
    "progress_bar",
    "json_safe",
]

RESULT_NAME = "result.npz"


@dataclass(frozen=True)
class WrittenRun:
    """What :func:`write_run` wrote: the folder, and warnings (figures or report that failed)."""

    path: Path
    warnings: list[str]


@dataclass(frozen=True, eq=False)
class LoadedRun:
    """A run folder read back: its folder, its Result, its summary.json (None if absent)."""

    path: Path
    result: Result
    summary: dict | None


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in ("uavland", "numpy", "scipy", "pydantic", "pyyaml", "pyarrow", "matplotlib"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


# the run's progress bar lives with the run folder it fills
@contextlib.contextmanager
def progress_bar(t_end: float, enabled: bool) -> Iterator[Callable[[float], None] | None]:
    """A tqdm bar of simulated time on stderr, shown only if the run lasts more than 1 s.

    The seconds numba spends compiling during the run are left out of the bar's rate and so
    of its time left, which would otherwise promise years after a first-run compile (the
    elapsed time stays the wall time; the command line says that it compiles,
    :func:`uavland.cli.commands.compile_note`)."""
    if not enabled:
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(
        total=t_end,
        unit="s",
        unit_scale=False,
        desc="simulated",
        file=sys.stderr,
        # Shown only for runs over about a second; UAVLAND_PROGRESS_DELAY overrides (tests).
        delay=float(os.environ.get("UAVLAND_PROGRESS_DELAY", "1.0")),
        # tqdm draws nothing on a terminal that reports a 0 x 0 size (some ptys, CI);
        # shutil falls back to $COLUMNS/$LINES and then to 80 x 24.
        ncols=min(shutil.get_terminal_size().columns, 120),
        nrows=shutil.get_terminal_size().lines,
        bar_format=(
            "{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]"
        ),
    )

    compiled = CLOCK.seconds

    def update(t: float) -> None:
        nonlocal compiled
        if CLOCK.seconds > compiled:
            # tqdm's rate is over the time since its last print (time.time), here numba's
            bar.last_print_t = time.time()
            compiled = CLOCK.seconds
        bar.update(min(t, t_end) - bar.n)

    try:
        yield update
    finally:
        bar.close()


def _json_safe(value):
    """Non-finite floats -> None so summary.json is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


json_safe = _json_safe  # public: `uavland check --json` prints with it too


def summary_of(
    result: Result,
    *,
    scenario_text: str,
    scenario_source: str,
    wall_time_s: float,
    command: Sequence[str],
    compile_time_s: float | None = None,
) -> dict:
    """The content of summary.json for ``result`` (docs/cli.md lists the keys)."""
    return {
        "status": result.status.value,
        "ok": result.status.ok,
        "message": result.message,
        "scenario": result.scenario.name,
        "scenario_source": scenario_source,
        "scenario_sha256": hashlib.sha256(scenario_text.encode()).hexdigest(),
        "law": result.law,
        "lyapunov_function": result.lyapunov_function,
        "pairing": result.pairing,
        "platform_motion": result.scenario.platform_motion,
        "rtol": result.rtol,
        "atol": result.atol,
        "t_end": result.t_end,
        "t_final": result.t_final,
        "solver": result.stats.solver,
        "contact": None if result.contact is None else vars(result.contact),
        "contact_time": result.contact_time,
        "wall_time_s": wall_time_s,
        "compile_time_s": compile_time_s,
        "samples": int(result.t.size),
        "envelope_ok": result.metrics.envelope_ok,
        "metrics": result.metrics.to_dict(),
        "plant": plant_summary(result),
        "safety": getattr(result.sample_summary, "safety", None),
        "versions": _versions(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": list(command),
    }


def _write_plots(result: Result, folder: Path, figures: bool, svg: bool, report: bool):
    """Figures and report; a failure there is a warning, not a lost run.

    An ``OSError`` (disk full, no permission) is not: the folder could not be written whole,
    so it propagates and the caller's atomic folder is removed.
    """
    warnings = []
    pngs = None
    if figures:
        try:
            formats = ("png", "svg") if svg else ("png",)
            written = plotting.write_figures(result, folder, formats=formats)
            # the report embeds these files rather than drawing each figure again
            pngs = {p.stem: p.read_bytes() for p in written if p.suffix == ".png"}
        except OSError:
            raise
        except Exception as exc:  # noqa: BLE001 - the simulation data must survive
            warnings.append(f"figures not written: {type(exc).__name__}: {exc}")
    if report:
        try:
            # from the folder's own result.npz: what `uavland report` would show later
            plotting.write_report(folder, pngs=pngs)
        except OSError:
            raise
        except Exception as exc:  # noqa: BLE001
            warnings.append(f"report not written: {type(exc).__name__}: {exc}")
    return warnings


def write_run(
    result: Result,
    folder: str | os.PathLike,
    *,
    scenario_source: str = "<python>",
    wall_time_s: float = float("nan"),
    compile_time_s: float | None = None,
    command: Sequence[str] = (),
    figures: bool = True,
    svg: bool = False,
    report: bool = True,
    before_commit: Callable[[], None] | None = None,
) -> WrittenRun:
    """Write the run folder of ``result`` at ``folder`` (which must not exist), atomically.

    scenario_source: the file or built-in name the scenario came from (summary.json);
    wall_time_s: seconds the simulation took; compile_time_s: how many of them numba spent
    compiling kernels (None: not measured); command: the command line, for the record;
    figures, svg, report: which plots to write (a plot that fails is a warning);
    before_commit: called just before the folder is renamed into place (raise to abandon it,
    e.g. on an interrupt).
    """
    if Path(folder).exists():
        raise FileExistsError(
            errno.EEXIST, "already exists (a run folder is written once)", str(folder)
        )
    scenario_text = scenario_to_yaml(result.scenario)
    with atomic_dir(folder) as tmp:
        (tmp / "scenario.yaml").write_text(scenario_text, encoding="utf-8")
        result.save(tmp / RESULT_NAME)
        columns = trajectory_columns(result)
        write_trajectory_csv(columns, tmp / "trajectory.csv")
        write_trajectory_parquet(columns, tmp / "trajectory.parquet")
        summary = summary_of(
            result,
            scenario_text=scenario_text,
            scenario_source=scenario_source,
            wall_time_s=wall_time_s,
            compile_time_s=compile_time_s,
            command=command,
        )
        (tmp / "summary.json").write_text(
            json.dumps(_json_safe(summary), indent=2, allow_nan=False) + "\n", encoding="utf-8"
        )
        warnings = _write_plots(result, tmp, figures, svg, report)
        if before_commit is not None:
            before_commit()
    return WrittenRun(Path(folder), warnings)


def load_run(folder: str | os.PathLike) -> LoadedRun:
    """Read a run folder; FileNotFoundError (one line, naming the file) without result.npz."""
    folder = Path(folder)
    source = folder / RESULT_NAME
    if not source.is_file():
        raise FileNotFoundError(f"{source}: not found (a run folder holds {RESULT_NAME})")
    summary_path = folder / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else None
    return LoadedRun(folder, Result.load(source), summary)


def default_folder(name: str) -> Path:
    """runs/<name>-<timestamp>/ (with -2, -3 ... if taken): where `uavland run` writes."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip("-.") or "run"
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path("runs") / f"{safe}-{stamp}"
    k = 1
    while out.exists():
        k += 1
        out = Path("runs") / f"{safe}-{stamp}-{k}"
    return out


def _fmt(value: float | None, unit: str = "", spec: str = ".4g") -> str:
    return "-" if value is None else f"{value:{spec}}{unit}"


def summary_lines(result: Result, out: Path, wall: float, compiling: float = 0.0) -> list[str]:
    """The lines `uavland run` prints about a finished run (the first one alone with -q);
    ``compiling``: seconds of ``wall`` numba spent compiling (named from half a second)."""
    m = result.metrics
    compiled = f", {compiling:.1f} s of it compiling numba kernels" if compiling >= 0.5 else ""
    lines = [
        f"{result.scenario.name}: {result.status.value}, run ended at t = {result.t_final:.6g} s "
        f"(law {result.law}, rtol {result.rtol:g}, atol {result.atol:g}; "
        f"{m.steps} steps, {wall:.1f} s{compiled})",
    ]
    if result.status.value != "landed" or result.message != "reached t_end; every pair landed":
        lines.append(f"  {result.message}")  # also a landed run's notes (e.g. L rose)
    if result.pairing != list(range(result.scenario.n)):
        pairs = ", ".join(f"{i} -> {k}" for i, k in enumerate(result.pairing))
        lines.append(f"  pairing auto (UAV -> platform in the file): {pairs}")
    if result.scenario.platform_motion == "planar":
        lines.append("  platform_motion planar: every platform held at its initial height")
    if not result.scenario.plant.point_mass:
        lines.append(f"  plant: {result.scenario.plant.description}")
    shown = m.pairs if len(m.pairs) <= 12 else m.pairs[:10]
    for p in shown:
        landed = f"landed at t = {p.landing_time:.6g} s" if p.landed else "not landed"
        if p.touchdown_kind is not None:
            landed = (
                f"touched down ({p.touchdown_kind}) at t = {p.touchdown_time:.6g} s, "
                f"{p.touchdown_vertical_speed:.3g} m/s down, {p.touchdown_horizontal_speed:.3g} "
                f"m/s across, {p.touchdown_offset:.3g} m off the deck centre"
            )
        inside = "inside" if p.inside_target else "outside"
        lines.append(
            f"  pair {p.pair}: {landed}; landing error {p.final_landing_error:.3g} m; "
            f"platform {p.final_target_distance:.3g} m from its target ({inside})"
        )
    if len(shown) < len(m.pairs):
        n_landed = sum(p.landed for p in m.pairs)
        lines.append(
            f"  ... {len(m.pairs) - len(shown)} more pairs; {n_landed}/{len(m.pairs)} landed"
        )
    gaps = ", ".join(f"{k} {_fmt(v, ' m', '.3g')}" for k, v in m.min_clearance.items())
    lines.append(f"  min clearance: {gaps}")
    L = result.lyapunov_function.split(" ")[0]  # "L", or "L_rel" for the relative law
    lines.append(
        f"  {L}(0) = {m.lyapunov_initial:.6g} -> {L}(end) = {m.lyapunov_final:.6g} "
        f"(largest rise {m.lyapunov_max_rise:.3g})"
    )
    peak_a = max(max(p.uav_peak_accel, p.platform_peak_accel) for p in m.pairs)
    limits = (
        "no vehicle limits set"
        if not result.scenario.vehicles.limited
        else ("within the vehicle limits" if m.envelope_ok else "OVER the vehicle limits")
    )
    lines.append(f"  peak commanded |a| {peak_a:.4g} m/s^2; {limits}")
    lines.append(f"  wrote {out}/")
    return lines
