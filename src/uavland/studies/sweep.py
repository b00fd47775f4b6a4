"""Many runs on Dask: parameter grids and scenario lists. Built on simulate(); adds no model.

    from uavland import scenarios
    from uavland.studies import sweep
    runs = sweep.grid(scenarios.paper(), {"gains.zeta": [1, 5, 25], "gains.alpha": [10, 100]})
    table = sweep.run(runs, law="exact", t_end=400)   # one row per run
    table.to_csv("sweep.csv")

Runs go to Dask in batches (:mod:`uavland.studies.execution`); ``scheduler`` picks where they
run: "processes" (default, one process per core), "threads", "synchronous" (in this process,
for debugging), or a ``dask.distributed.Client`` for a cluster (a run that kills every worker
it lands on is a row of status "worker_lost"). Only the summary row of each run
comes back, never its trajectory, so memory does not grow with the horizon.

:func:`run_into` is the resumable form: each worker appends the row of every run it finishes
to a :mod:`uavland.studies.dataset` folder, and runs already there are skipped, so a sweep that was
interrupted (Ctrl-C, ``kill -9``, a full disk) continues where it stopped when run again.
"""

from __future__ import annotations

import contextlib
import csv
import datetime as _dt
import errno
import itertools
import os
import re
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavland.analysis.plant import plant_columns
from uavland.atomic import atomic_path, atomic_write
from uavland.fileformat import InputError
from uavland.scenario import Scenario, scenario_from_data
from uavland.simulation.ensemble import check_study
from uavland.studies.dataset import Dataset, SettingsMismatch, open_dataset
from uavland.studies.execution import LOST, batches, run_batches

__all__ = [
    "SweepRun",
    "SweepTable",
    "SweepProgress",
    "SweepFile",
    "grid",
    "run",
    "run_into",
    "run_to_file",
    "summary_row",
    "summary_values",
]

_PATH_TOKEN = re.compile(r"([A-Za-z_]\w*)|\[(\d+)\]")


@dataclass(frozen=True)
class SweepRun:
    """One point of a sweep: a scenario and the parameter values that made it."""

    scenario: Scenario
    values: tuple[tuple[str, Any], ...] = ()


def _parse_path(path: str) -> list[str | int]:
    tokens: list[str | int] = []
    rebuilt = ""
    for name, index in _PATH_TOKEN.findall(path):
        if name:
            tokens.append(name)
            rebuilt += ("." if rebuilt else "") + name
        else:
            tokens.append(int(index))
            rebuilt += f"[{index}]"
    if not tokens or rebuilt != path:
        raise InputError(path, "not a field path (write e.g. gains.zeta or pairs[0].uav.radius)")
    return tokens


def _set_path(data: dict, path: str, value: Any) -> None:
    """Set ``data`` at a dotted path such as ``gains.zeta`` or ``pairs[1].uav.radius``."""
    tokens = _parse_path(path)
    node: Any = data
    created = False  # inside a section the file left out: any key, the model validates it
    for token in tokens:
        is_last = token is tokens[-1]
        if (
            isinstance(token, str)
            and not created
            and not (isinstance(node, dict) and token in node)
        ):
            raise InputError(path, f"no such field {token!r}")
        if isinstance(token, int) and not (isinstance(node, list) and token < len(node)):
            raise InputError(path, f"index {token} out of range")
        if is_last:
            node[token] = value
        else:
            if node[token] is None:  # e.g. pairs[0].gains left out: create it
                node[token] = {}
                created = True
            node = node[token]


def grid(base: Scenario, parameters: Mapping[str, Sequence[Any]]) -> list[SweepRun]:
    """The Cartesian product of ``parameters`` applied to ``base``.

    Keys are field paths of the scenario file (``gains.zeta``, ``gains.delta_platform``,
    ``pairs[0].uav.position``, ``obstacles[1].radius`` ...). Every combination is validated up
    front; an invalid one raises :class:`ScenarioError` naming the combination.
    """
    names = list(parameters)
    runs = []
    for combo in itertools.product(*(parameters[name] for name in names)):
        data = base.model_dump()
        values = tuple(zip(names, combo, strict=True))
        for name, value in values:
            _set_path(data, name, value)
        label = ", ".join(f"{k}={v}" for k, v in values)
        data["name"] = f"{base.name}[{label}]" if label else base.name
        try:
            scenario = scenario_from_data(data)
        except InputError as err:
            raise InputError(err.path, f"{err.problem} (sweep point {label})") from None
        runs.append(SweepRun(scenario, values))
    return runs


def summary_values(values: Iterable[tuple[str, Any]]) -> dict[str, Any]:
    """A sweep point's parameter values as row columns (a value that is no scalar as text)."""
    return {
        name: value if isinstance(value, (int, float, str, bool)) else str(value)
        for name, value in values
    }


def summary_row(result, values: Iterable[tuple[str, Any]] = (), wall_s: float = 0.0) -> dict:
    """The flat summary of one run that a sweep keeps (JSON/CSV-friendly scalars)."""
    m = result.metrics
    row: dict[str, Any] = {"scenario": result.scenario.name, **summary_values(values)}
    row.update(
        status=result.status.value,
        message=result.message,
        t_final=result.t_final,
        all_landed=m.all_landed,
        lyapunov_initial=m.lyapunov_initial,
        lyapunov_final=m.lyapunov_final,
        lyapunov_max_rise=m.lyapunov_max_rise,
        envelope_ok=m.envelope_ok,
        uav_peak_accel=max(p.uav_peak_accel for p in m.pairs),
        platform_peak_accel=max(p.platform_peak_accel for p in m.pairs),
        steps=m.steps,
        nfev=m.nfev,
        njev=m.njev,
        wall_s=wall_s,
    )
    row.update(plant_columns(result))
    for kind, gap in m.min_clearance.items():
        row[f"min_clearance_{kind}"] = gap
    for p in m.pairs:
        row[f"landing_time_{p.pair}"] = p.landing_time
        row[f"inside_target_{p.pair}"] = p.inside_target
    return row


def _numba_threads(one_thread: bool):
    """numba on one thread while the runs themselves share the cores (a parallel scheduler:
    see uavland.simulation.ensemble), else numba's own setting."""
    from uavland.simulation.ensemble import single_threaded_numba

    return single_threaded_numba() if one_thread else contextlib.nullcontext()


def _simulate_rows(
    batch: list[tuple[int, SweepRun]], options: dict, one_thread: bool = False
) -> list[dict]:
    from uavland.simulation.simulate import simulate

    rows = []
    with _numba_threads(one_thread):
        for _, sweep_run in batch:
            start = time.perf_counter()
            result = simulate(sweep_run.scenario, **options)
            rows.append(summary_row(result, sweep_run.values, time.perf_counter() - start))
    return rows


def _simulate_into(
    batch: list[tuple[int, SweepRun]], options: dict, dataset: Dataset, one_thread: bool = False
) -> int:
    """Simulate each (index, run) and append its row, keyed by ``run``, as soon as it ends."""
    from uavland.simulation.simulate import simulate

    with _numba_threads(one_thread):
        for index, sweep_run in batch:
            start = time.perf_counter()
            result = simulate(sweep_run.scenario, **options)
            row = summary_row(result, sweep_run.values, time.perf_counter() - start)
            dataset.append([{"run": index, **row}])
    return len(batch)


class SweepTable(list):
    """The rows of a sweep (a list of dicts, one per run, in input order)."""

    @property
    def columns(self) -> list[str]:
        seen: dict[str, None] = {}
        for row in self:
            seen.update(dict.fromkeys(row))
        return list(seen)

    def status_counts(self) -> dict[str, int]:
        """How many rows have each status, sorted by status."""
        counts: dict[str, int] = {}
        for row in self:
            counts[row["status"]] = counts.get(row["status"], 0) + 1
        return dict(sorted(counts.items()))

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the rows as CSV, atomically."""

        def write(fh) -> None:
            writer = csv.DictWriter(fh, fieldnames=self.columns)
            writer.writeheader()
            writer.writerows(self)

        return atomic_write(path, write, binary=False)

    def to_arrow(self):
        """The rows as a ``pyarrow.Table``."""
        import pyarrow as pa

        columns = self.columns
        return pa.table({c: [row.get(c) for row in self] for c in columns})

    def to_parquet(self, path: str | os.PathLike) -> Path:
        """Write the rows as Parquet, atomically."""
        import pyarrow.parquet as pq

        with atomic_path(path) as tmp:
            pq.write_table(self.to_arrow(), tmp)
        return Path(path)


def run(
    runs: Iterable[SweepRun | Scenario],
    *,
    scheduler: Any = "processes",
    num_workers: int | None = None,
    batch_size: int | None = None,
    progress: bool = False,
    **simulate_options: Any,
) -> SweepTable:
    """Simulate every run on Dask and return one summary row per run, in input order.

    ``simulate_options`` go to :func:`uavland.simulate` (law, t_end, rtol, atol, solver,
    landing ...). ``scheduler``: "processes", "threads", "synchronous", or a
    ``dask.distributed.Client``. Runs go to the workers in batches of ``batch_size`` (default:
    about four batches per worker). ``progress`` shows Dask's progress bar (local schedulers).
    Under any scheduler but "synchronous" numba runs on one thread inside each batch (the
    runs already share the cores; see :mod:`uavland.simulation.ensemble`).
    """
    items = [r if isinstance(r, SweepRun) else SweepRun(r) for r in runs]
    simulate_options.pop("progress", None)
    simulate_options.pop("throw", None)
    if scheduler == "processes":
        check_study("sweep", [item.scenario for item in items], simulate_options)
    table: list[dict | None] = [None] * len(items)

    def done(batch: list[tuple[int, SweepRun]], rows: list[dict]) -> None:
        for (index, _), row in zip(batch, rows, strict=True):
            table[index] = row

    if items:
        run_batches(
            _simulate_rows,
            batches(list(enumerate(items)), num_workers, batch_size),
            (simulate_options, scheduler != "synchronous"),
            scheduler=scheduler,
            num_workers=num_workers,
            on_done=done,
            on_lost=lambda item, reason: table.__setitem__(item[0], _lost_row(item, reason)),
            bar=progress,
        )
    return SweepTable(table)


def _lost_row(item: tuple[int, SweepRun], reason: str) -> dict:
    """The row of a run that killed every worker it ran on (see uavland.studies.execution)."""
    _, sweep_run = item
    row = {"scenario": sweep_run.scenario.name, **summary_values(sweep_run.values)}
    return {**row, "status": LOST, "message": reason}


@dataclass(frozen=True)
class SweepProgress:
    """What :func:`run_into` did: runs in the sweep, found done already, and run now."""

    total: int
    done_before: int
    ran: int


def run_into(
    dataset: Dataset,
    runs: Iterable[SweepRun | Scenario],
    *,
    scheduler: Any = "processes",
    num_workers: int | None = None,
    batch_size: int | None = None,
    progress: bool = False,
    **simulate_options: Any,
) -> SweepProgress:
    """Simulate the runs not yet in ``dataset``, each row appended as its run finishes.

    ``dataset``: opened with key ``"run"`` (:func:`uavland.studies.dataset.open_dataset`) and
    settings
    that pin the runs and options, so that run ``k`` means the same run on every resume; the
    rows carry ``run`` (the index in ``runs``) before the :func:`summary_row` columns. The
    other arguments are those of :func:`run`. Workers write the parts themselves, so a
    ``dask.distributed`` cluster needs the folder on a shared file system. Read the rows with
    ``dataset.rows()`` (in run order).
    """
    if dataset.key != "run":
        raise ValueError(f"dataset key must be 'run', got {dataset.key!r}")
    items = [r if isinstance(r, SweepRun) else SweepRun(r) for r in runs]
    simulate_options.pop("progress", None)
    simulate_options.pop("throw", None)
    if scheduler == "processes":
        check_study("sweep", [item.scenario for item in items], simulate_options)
    done = dataset.done_keys()
    todo = [(k, item) for k, item in enumerate(items) if k not in done]
    if todo:
        run_batches(
            _simulate_into,
            batches(todo, num_workers, batch_size),
            (simulate_options, dataset, scheduler != "synchronous"),
            scheduler=scheduler,
            num_workers=num_workers,
            on_done=lambda batch, count: None,
            on_lost=lambda item, why: dataset.append([{"run": item[0], **_lost_row(item, why)}]),
            bar=progress,
        )
    return SweepProgress(len(items), len(items) - len(todo), len(todo))


@dataclass(frozen=True)
class SweepFile:
    """What :func:`run_to_file` wrote: the table file, its rows, and how the runs went."""

    path: Path
    table: SweepTable
    progress: SweepProgress


def settings_of(
    base: Scenario, parameters: Mapping[str, Sequence[Any]], options: Mapping[str, Any]
) -> dict:
    """What decides the rows of ``grid(base, parameters)`` run with ``options``: the settings
    a resumed sweep must share (the base scenario, the grid, the simulate options)."""
    return {
        "scenario": base.model_dump(mode="json"),
        "grid": dict(parameters),
        "options": dict(options),
    }


def default_file(name: str) -> Path:
    """sweeps/<name>-<timestamp>.csv: where `uavland sweep` writes without --out."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip("-.") or "sweep"
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("sweeps") / f"{safe}-{stamp}.csv"


def parts_folder(out: str | os.PathLike) -> Path:
    """Where the rows of the sweep writing ``out`` are kept until it is done: ``<out>.parts``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


def run_to_file(
    out: str | os.PathLike, runs: Sequence[SweepRun], settings: Mapping[str, Any], **options: Any
) -> SweepFile:
    """Run a sweep into ``out`` (.csv or .parquet), resumably; what ``uavland sweep`` does.

    The rows go to the dataset :func:`parts_folder` (``out.parts/``) as the runs finish
    (:func:`run_into`); once every run is there, ``out`` is written from it, atomically, and
    the folder is removed. Called again after an interruption, with the same ``settings``,
    it runs only what is missing. ``settings`` must pin the runs (the base scenario, the
    grid, the simulate options); other settings on an existing ``out.parts`` raise
    an :class:`InputError` naming those that differ, and an ``out`` that exists without its parts
    folder is a ``FileExistsError``. ``options`` go to :func:`run_into`.
    """
    out = Path(out)
    parts = parts_folder(out)
    if out.exists() and not parts.exists():
        raise FileExistsError(errno.EEXIST, "already exists", str(out))
    try:
        dataset = open_dataset(parts, settings, key="run")
    except SettingsMismatch as exc:
        raise InputError(
            "--out",
            f"{out} belongs to a sweep with other settings ({', '.join(exc.differences)} "
            "differ); rerun that command to finish it, or choose a new file",
        ) from None
    progress = run_into(dataset, runs, **options)
    table = SweepTable({k: v for k, v in row.items() if k != "run"} for row in dataset.rows())
    if out.suffix.lower() == ".parquet":
        table.to_parquet(out)
    else:
        table.to_csv(out)
    dataset.remove()
    return SweepFile(out, table, progress)
