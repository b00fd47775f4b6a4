"""Robustness studies: many seeded trials of one scenario, resumable, on Dask.

    from uavland import scenarios
    from uavland.studies import robustness
    study = robustness.robustness(scenario, trials=200, seed=1, out="study",
                                  uncertainties=robustness.Uncertainties(jitter_uav=0.5))
    study.stats.success, study.stats.interval     # success rate and its Wilson 95 % interval

Trial k of a study with seed S draws everything from ``numpy.random.SeedSequence(S,
spawn_key=(k,))`` (what ``SeedSequence(S).spawn(...)[k]`` gives): the trial's seed (a
uint32, written into ``disturbances.seed``, so sensor noise, gusts and dropouts are drawn
from it) and the uncertainties (initial-position jitter per body kind, gain and radius
perturbations, target jitter; :class:`Uncertainties`, or a study file, :func:`load_study_file`).
So a trial's row depends only on (scenario, uncertainties, S, k): the same on 1 or N workers
and after a resume. Each trial is one :func:`uavland.simulate` of the trial's scenario
(:func:`trial_scenario`), which is a valid scenario file: ``uavland run`` replays it exactly.

Trials run in batches (Dask: "processes" by default, "synchronous", "threads" or a
``dask.distributed.Client``: :mod:`uavland.studies.execution`); this process appends each
batch's rows to the :mod:`uavland.studies.dataset` folder ``DIR/trials.parts`` as the batch
comes back, so a cluster's workers write nothing. On a cluster a trial whose worker died is run
again on another; one that killed every worker it ran on is a row of status "worker_lost"
(:func:`lost_row`). A rerun with the same settings runs only the missing trials; other
settings are an :class:`~uavland.fileformat.InputError`. Statistics and ``DIR/report.html``:
:mod:`uavland.studies.study_report`.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uavland.fileformat import InputError
from uavland.scenario import Scenario, scenario_from_data
from uavland.simulation.ensemble import check_study
from uavland.studies.dataset import Dataset, SettingsMismatch, open_dataset
from uavland.studies.execution import LOST, batches, run_batches
from uavland.studies.sweep import summary_row

if TYPE_CHECKING:
    from uavland.studies.study_report import StudyStats

__all__ = [
    "Uncertainties",
    "Study",
    "robustness",
    "trial_seed",
    "trial_scenario",
    "trial_row",
    "lost_row",
    "is_success",
    "study_settings",
    "load_study_file",
    "PARTS",
]

PARTS = "trials.parts"
_FAILED = (
    "collision",
    "out_of_bounds",
    "solver_failed",
    "unstable",
    "rejected",
    "plant_failed",
    "plant_saturated",
    LOST,
)


@dataclass(frozen=True)
class Uncertainties:
    """What a trial perturbs beyond the scenario's seeded ``disturbances:``; all off by default.

    jitter_uav, jitter_platform: std (m) of a Gaussian added to each axis of each UAV's /
        platform's initial position.
    gain_scale: F in [0, 1): every scenario gain (each component of the vector ones) is
        multiplied by its own factor drawn uniformly from [1 - F, 1 + F].
    radius_scale: F in [0, 1): every UAV's and platform's radius times its own U(1 - F, 1 + F).
    jitter_target: std (m) of a Gaussian added to x and y of each platform's target (z stays:
        the targets lie on the ground plane).
    """

    jitter_uav: float = 0.0
    jitter_platform: float = 0.0
    gain_scale: float = 0.0
    radius_scale: float = 0.0
    jitter_target: float = 0.0

    def __post_init__(self) -> None:
        for name in _UNCERTAINTIES:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(name, f"expected a number, got {value!r}")
            if not math.isfinite(value) or value < 0:
                raise InputError(name, f"must be a finite number >= 0, got {value}")
        for name, what in (("gain_scale", "gains"), ("radius_scale", "radii")):
            if getattr(self, name) >= 1:
                raise InputError(
                    name, f"must be below 1 ({what} stay > 0), got {getattr(self, name)}"
                )


_UNCERTAINTIES = ("jitter_uav", "jitter_platform", "gain_scale", "radius_scale", "jitter_target")
# Added later: left out of a study's settings while off, so older study folders still resume.
_LATER = ("radius_scale", "jitter_target")


def load_study_file(path: str | os.PathLike) -> Uncertainties:
    """A study file: YAML/JSON ``uncertainties: {jitter_uav: 0.2, gain_scale: 0.05, ...}``
    (the :class:`Uncertainties` fields, each optional). InputError naming a bad field."""
    from uavland.fileformat import read_document, suggest

    data = read_document(path)
    if not isinstance(data, dict) or set(data) - {"uncertainties"}:
        extra = sorted(set(data) - {"uncertainties"}) if isinstance(data, dict) else []
        raise InputError(
            f"{path}: {extra[0]}" if extra else str(path),
            "a study file has one section, uncertainties: {jitter_uav: M, ...}",
        )
    values = data.get("uncertainties") or {}
    if not isinstance(values, dict):
        raise InputError(f"{path}: uncertainties", "expected a mapping of name: value")
    for key in values:
        if key not in _UNCERTAINTIES:
            raise InputError(
                f"{path}: uncertainties.{key}",
                f"unknown uncertainty{suggest(str(key), _UNCERTAINTIES)}; "
                f"one of {', '.join(_UNCERTAINTIES)}",
            )
    try:
        return Uncertainties(**values)
    except InputError as exc:
        raise InputError(f"{path}: uncertainties.{exc.path}", exc.problem) from None


def trial_seed(seed: int, trial: int) -> int:
    """The uint32 seed of trial ``trial`` of a study seeded ``seed`` (SeedSequence spawn key)."""
    return int(np.random.SeedSequence(seed, spawn_key=(trial,)).generate_state(1)[0])


def trial_scenario(base: Scenario, uncertainties: Uncertainties, seed: int, trial: int) -> Scenario:
    """The scenario trial ``trial`` runs: ``base`` with its uncertainties drawn and
    ``disturbances.seed`` set to :func:`trial_seed`. Raises InputError if the draw is not a
    valid scenario (e.g. a jittered body starts inside another)."""
    sequence = np.random.SeedSequence(seed, spawn_key=(trial,))
    name = f"{base.name}[trial {trial} of seed {seed}]"
    if uncertainties == Uncertainties():  # only the seed changes: base is valid as it is
        disturbances = base.disturbances.model_copy(
            update={"seed": int(sequence.generate_state(1)[0])}
        )
        return base.model_copy(update={"disturbances": disturbances, "name": name})
    data = base.model_dump(mode="json")
    data["disturbances"]["seed"] = int(sequence.generate_state(1)[0])
    # the uncertainties come from a child of the trial's sequence, so switching one on leaves
    # the disturbance seed (and so the noise) of every trial as it was
    rng = np.random.default_rng(sequence.spawn(1)[0])
    for pair in data["pairs"]:
        for kind, std in (
            ("uav", uncertainties.jitter_uav),
            ("platform", uncertainties.jitter_platform),
        ):
            jitter = rng.normal(0.0, 1.0, 3) * std
            pair[kind]["position"] = [
                float(p + d) for p, d in zip(pair[kind]["position"], jitter, strict=True)
            ]
    scale = uncertainties.gain_scale
    for name, value in data["gains"].items():
        if isinstance(value, list):
            factors = rng.uniform(1 - scale, 1 + scale, len(value))
            data["gains"][name] = [float(v * f) for v, f in zip(value, factors, strict=True)]
        else:
            data["gains"][name] = float(value * rng.uniform(1 - scale, 1 + scale))
    # drawn after the others, and only when on: switching one on leaves the draws before it
    if uncertainties.radius_scale > 0:
        f = uncertainties.radius_scale
        for pair in data["pairs"]:
            for kind in ("uav", "platform"):
                pair[kind]["radius"] = float(pair[kind]["radius"] * rng.uniform(1 - f, 1 + f))
    if uncertainties.jitter_target > 0:
        for pair in data["pairs"]:
            dx, dy = rng.normal(0.0, 1.0, 2) * uncertainties.jitter_target
            x, y, z = pair["target"]["position"]
            pair["target"]["position"] = [float(x + dx), float(y + dy), float(z)]
    data["name"] = name
    return scenario_from_data(data)


def is_success(row: dict) -> bool:
    """Landed (every pair), no contact (no collision, wall strike, instability), envelope ok."""
    return bool(row["all_landed"]) and row["status"] not in _FAILED and bool(row["envelope_ok"])


TRIAL_MAX_POINTS = 2  # rows a sampled trial records: its ends (its metrics use every sample)
BATCH_MAX = 64  # trials per task at most


def trial_row(base: Scenario, uncertainties: Uncertainties, seed: int, trial: int) -> dict:
    """Run trial ``trial`` and return its row (the :func:`uavland.studies.sweep.summary_row` columns
    plus ``trial``, ``seed`` and ``success``). A draw that is not a valid scenario is a row of
    status "rejected" with the reason in ``message``."""
    from uavland.simulation.simulate import simulate

    start = time.perf_counter()
    try:
        scenario = trial_scenario(base, uncertainties, seed, trial)
    except InputError as exc:
        row = {
            "scenario": base.name,
            "status": "rejected",
            "message": str(exc),
            "all_landed": False,
            "envelope_ok": False,
            "wall_s": time.perf_counter() - start,
        }
    else:
        # a sampled trial's metrics come from every control sample (the compiled loop's
        # tracking), whatever it records, so a trial records only its first and last sample:
        # the row is the same as a plain simulate()'s (tested), and no diagnostics are
        # computed over rows the row does not read
        sampled = scenario.control.rate is not None
        result = simulate(scenario, max_points=TRIAL_MAX_POINTS if sampled else None)
        row = summary_row(result, (), time.perf_counter() - start)
    row = {"trial": trial, "seed": trial_seed(seed, trial), **row}
    row["success"] = is_success(row)
    return row


def lost_row(base: Scenario, seed: int, trial: int, reason: str) -> dict:
    """The row of a trial that killed every worker it ran on (a cluster's ``KilledWorker``):
    status "worker_lost", not a success; its seed replays it (``uavland run`` on its file)."""
    return {
        "trial": trial,
        "seed": trial_seed(seed, trial),
        "scenario": f"{base.name}[trial {trial} of seed {seed}]",
        "status": LOST,
        "message": reason,
        "all_landed": False,
        "envelope_ok": False,
        "success": False,
    }


def _trial_rows(batch: list[int], base: Scenario, unc: Uncertainties, seed: int) -> list[dict]:
    """The rows of a batch of trials (on a worker; the study's process writes them), numba's
    parallel kernels on one thread (the workers already fill the cores)."""
    from uavland.simulation.ensemble import single_threaded_numba

    with single_threaded_numba():
        return [trial_row(base, unc, seed, trial) for trial in batch]


def study_settings(base: Scenario, trials: int, seed: int, uncertainties: Uncertainties) -> dict:
    """What pins a study's rows: a resumed study must have the same (workers may differ)."""
    return {
        "kind": "robustness",
        "scenario": base.model_dump(mode="json"),
        "trials": trials,
        "seed": seed,
        "uncertainties": {
            k: v for k, v in asdict(uncertainties).items() if k not in _LATER or v != 0
        },
    }


@dataclass(frozen=True)
class Study:
    """A finished study: its folder, rows (in trial order), what this call ran, the statistics."""

    out: Path
    scenario: Scenario
    seed: int
    uncertainties: Uncertainties
    rows: list[dict]
    done_before: int
    ran: int
    stats: StudyStats

    @property
    def dataset(self) -> Path:
        return self.out / PARTS


def _check_count(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(name, f"must be a whole number >= {minimum}, got {value!r}")
    return int(value)


def robustness(
    scenario: Scenario,
    trials: int,
    seed: int = 0,
    out: str | os.PathLike = "study",
    uncertainties: Uncertainties | None = None,
    *,
    scheduler: Any = "processes",
    num_workers: int | None = None,
    batch_size: int | None = None,
    progress: Callable[[int, int, int], None] | None = None,
    report: bool = True,
) -> Study:
    """Run (or resume) a robustness study of ``scenario`` into the folder ``out``.

    trials: how many trials (>= 1); seed: the study's seed (>= 0). The scenario carries the
    simulation settings (t_end, law, control rate, disturbances); its ``disturbances.seed``
    is replaced per trial. progress: called with (trials done, of them failed, total) as
    batches finish. report: write ``out/report.html`` and ``out/stats.json``.
    Settings that differ from those of an existing ``out`` raise InputError; nothing is written.
    """
    from uavland.studies.study_report import statistics, write_outputs

    trials = _check_count("trials", trials, 1)
    seed = _check_count("seed", seed, 0)
    uncertainties = Uncertainties() if uncertainties is None else uncertainties
    if scheduler == "processes":
        check_study("robustness", [scenario], {})
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / PARTS).is_dir():
        raise InputError("--out", f"{out} is a folder that holds no study; choose a new folder")
    settings = study_settings(scenario, trials, seed, uncertainties)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        dataset = open_dataset(out / PARTS, settings, key="trial")
    except SettingsMismatch as exc:
        raise InputError(
            "--out",
            f"{out} holds a study with other settings ({', '.join(exc.differences)} differ); "
            "rerun that command to finish it, or choose a new folder",
        ) from None
    except BaseException:
        if created:
            import shutil

            shutil.rmtree(out, ignore_errors=True)
        raise
    done = dataset.done_keys()
    todo = [k for k in range(trials) if k not in done]
    if todo:
        _run(
            todo,
            scenario,
            uncertainties,
            seed,
            dataset,
            scheduler,
            num_workers,
            batch_size,
            progress,
            done=len(done),
            total=trials,
        )
    rows = dataset.rows()
    stats = statistics(rows)
    study = Study(out, scenario, seed, uncertainties, rows, len(done), len(todo), stats)
    if report:
        write_outputs(study, lambda k: trial_scenario(scenario, uncertainties, seed, k))
    return study


def _run(
    todo: list[int],
    scenario: Scenario,
    unc: Uncertainties,
    seed: int,
    dataset: Dataset,
    scheduler: Any,
    num_workers: int | None,
    batch_size: int | None,
    progress: Callable[[int, int, int], None] | None,
    *,
    done: int,
    total: int,
) -> None:
    """Run the trials ``todo`` in batches; this process appends each batch's rows as one part
    as it comes back (so on a cluster the workers write nothing)."""
    workers = num_workers or os.cpu_count() or 1
    # smaller batches than a sweep's, so the progress bar moves: ~16 per worker, at most
    # BATCH_MAX trials (what a Ctrl-C or a lost worker costs)
    size = batch_size or min(BATCH_MAX, max(1, math.ceil(len(todo) / (16 * workers))))
    counts = {"done": done, "failed": 0}

    def finished(rows: list[dict]) -> None:
        dataset.append(rows)
        counts["done"] += len(rows)
        counts["failed"] += sum(not r["success"] for r in rows)
        if progress is not None:
            progress(counts["done"], counts["failed"], total)

    if progress is not None:
        progress(done, 0, total)
    run_batches(
        _trial_rows,
        batches(todo, num_workers, size),
        (scenario, unc, seed),
        scheduler=scheduler,
        num_workers=num_workers,
        on_done=lambda batch, rows: finished(rows),
        on_lost=lambda trial, reason: finished([lost_row(scenario, seed, trial, reason)]),
    )
