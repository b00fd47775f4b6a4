"""Gain tuning with optuna: land fast, within the vehicle limits, at the controller's rate.

    from uavland import scenarios, tune
    study = tune(scenario, trials=100, out="tuned")     # resumable; returns a TuneResult
    study.best.objective, study.best_scenario           # slowest landing (s), the tuned file

Each trial picks the values of a :data:`DEFAULT_SPACE` (damping per body kind and axis, the
attraction shaping of :mod:`uavland.scenario.attraction`, the avoidance gains; every range
log-uniform),
builds the trial's scenario (:func:`apply_params`) and runs it once (or ``robust`` times with
disturbance seeds drawn from the trial, :func:`trial_seeds`) with :func:`uavland.simulate`.

Objective and constraints: :mod:`uavland.studies.tune_objective`.

The study lives in ``DIR/study.db``, optuna's RDB storage on SQLite: running the same settings
again continues it up to ``trials`` finished trials (a trial in progress when the process died
is marked failed and its values asked again first); other settings are an InputError. Trials
are evaluated in batches (optuna's ask/tell) on Dask, as :mod:`uavland.studies.robustness`. Outputs:
:mod:`uavland.studies.tune_report` (best.yaml, trials.csv, report.html).
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavland.fileformat import InputError
from uavland.scenario import Scenario
from uavland.simulation.ensemble import check_study, process_pool
from uavland.studies.dataset import _differences, fingerprint
from uavland.studies.execution import is_cluster, run_batches
from uavland.studies.tune_objective import (
    CONSTRAINTS,
    DEFAULT_SPACE,
    Evaluation,
    _check_space,
    _evaluate_batch,
    _evaluate_trial,
    apply_params,
    evaluate,
    lost_evaluation,
    trial_seeds,
)

__all__ = [
    "DEFAULT_SPACE",
    "CONSTRAINTS",
    "Evaluation",
    "TuneResult",
    "BestTrial",
    "apply_params",
    "evaluate",
    "trial_seeds",
    "tune",
    "tune_settings",
    "STUDY_DB",
]

STUDY_DB = "study.db"
STUDY_NAME = "uavland-tune"


def current_values(scenario: Scenario, space: Mapping) -> dict[str, float] | None:
    """The scenario's own value of each parameter of ``space``, or None if one is not a single
    number (a per-wall list, an attraction radius that is off) or lies outside its range."""
    gains, attraction = scenario.gains, scenario.attraction
    values = {}
    for key, (low, high) in space.items():
        kind, _, name = key.partition(".")
        if kind in ("delta_uav", "delta_platform"):
            value = np.broadcast_to(np.asarray(getattr(gains, kind), dtype=float), (3,))
            value = value["xyz".index(name)]
        else:
            value = getattr(gains if kind == "gains" else attraction, name)
        if not isinstance(value, (int, float, np.floating)) or not low <= value <= high:
            return None
        values[key] = float(value)
    return values


def tune_settings(
    base: Scenario,
    space: Mapping,
    margin: float,
    ground_tol: float,
    robust: int,
    seed: int,
    start: Mapping | None = None,
) -> dict:
    """What pins a study (a resumed one must have the same): not the trial count or workers."""
    return {
        "kind": "tune",
        "version": 1,
        "scenario": base.model_dump(mode="json"),
        "space": {k: list(v) for k, v in space.items()},
        "margin": margin,
        "ground_tol": ground_tol,
        "robust": robust,
        "seed": seed,
        "start": None if start is None else {k: float(v) for k, v in start.items()},
    }


@dataclass(frozen=True)
class BestTrial:
    """The best feasible trial: its number, values, objective (s) and evaluation attributes."""

    number: int
    params: dict[str, float]
    objective: float
    attrs: dict[str, Any]


@dataclass(frozen=True)
class TuneResult:
    """A finished (or continued) tuning study: folder, base scenario, counts and the best."""

    out: Path
    scenario: Scenario
    settings: dict
    trials: int  # finished trials in the study (complete)
    done_before: int
    ran: int
    feasible: int
    best: BestTrial | None
    best_scenario: Scenario | None
    files: list[Path] = field(default_factory=list)

    @property
    def storage_url(self) -> str:
        return f"sqlite:///{self.out / STUDY_DB}"


def _count(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(name, f"must be a whole number >= {minimum}, got {value!r}")
    return int(value)


def _open_study(out: Path, settings: dict, sampler_seed: Callable[[int], int]):
    """Create or open the optuna study in ``out``; InputError if its settings differ."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{out / STUDY_DB}")
    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    if STUDY_NAME in names:
        study = optuna.load_study(study_name=STUDY_NAME, storage=storage)
        stored = json.loads(study.user_attrs.get("uavland_settings", "null"))
        if fingerprint(stored or {}) != fingerprint(settings):
            raise InputError(
                "--out",
                f"{out} holds a tuning study with other settings "
                f"({', '.join(_differences(stored, json.loads(json.dumps(settings))))} differ); "
                "rerun that command to continue it, or choose a new folder",
            )
    else:
        study = optuna.create_study(study_name=STUDY_NAME, storage=storage, direction="minimize")
        study.set_user_attr("uavland_settings", json.dumps(settings, sort_keys=True))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study.sampler = optuna.samplers.TPESampler(
            seed=sampler_seed(len(study.trials)), multivariate=True, constant_liar=True
        )
    return study


def _finished(study) -> int:
    from optuna.trial import TrialState

    return sum(t.state == TrialState.COMPLETE for t in study.get_trials(deepcopy=False))


def _requeue_interrupted(study) -> int:
    """Trials left RUNNING by a killed process: marked FAIL, their values asked again first."""
    from optuna.trial import TrialState

    stale = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    for t in stale:
        study.tell(t.number, state=TrialState.FAIL)
        study.enqueue_trial(t.params, user_attrs={"retry_of": t.number})
    return len(stale)


def tune(
    scenario: Scenario,
    trials: int,
    out: str | os.PathLike = "tuned",
    *,
    space: Mapping[str, Any] | None = None,
    margin: float = 0.5,
    ground_tol: float = 1.5,
    robust: int = 0,
    start: Mapping[str, float] | None = None,
    seed: int = 0,
    scheduler: Any = "processes",
    num_workers: int | None = None,
    batch_size: int | None = None,
    progress: Callable[[int, int, int, float], None] | None = None,
    report: bool = True,
) -> TuneResult:
    """Run (or continue) a tuning study of ``scenario`` in the folder ``out``.

    trials: finished trials wanted in the study (>= 1; a rerun with more continues it).
    space: name -> (low, high) (default :data:`DEFAULT_SPACE`). margin: the clearance every
    kind must keep (m, >= 0). ground_tol: the height change a platform may have (m, >= 0).
    start: values of the first trial (a first guess; names of ``space``); None: the
    scenario's own values when every one of them lies inside the space (:func:`current_values`).
    robust: 0 runs each trial once with the scenario's own disturbance seed; K >= 1 runs it
    K times with seeds from :func:`trial_seeds` (objective and constraints: the worst of K).
    seed: seeds the sampler and those seeds.
    scheduler / num_workers / batch_size: the Dask executor ("processes" by default,
    "threads", "synchronous" or a ``dask.distributed.Client``) and trials asked at once
    (default 2 per worker). progress: called with (finished, infeasible, trials, best
    objective) after each batch. report: write best.yaml, trials.csv and report.html.
    Bad settings raise InputError before anything is written.
    """
    trials = _count("trials", trials, 1)
    robust = _count("robust", robust, 0)
    seed = _count("seed", seed, 0)
    for name, value in (("margin", margin), ("ground_tol", ground_tol)):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not (math.isfinite(value) and value >= 0)
        ):
            raise InputError(name, f"must be a finite number >= 0, got {value!r}")
    space = _check_space(DEFAULT_SPACE if space is None else space)
    if robust and not (scenario.disturbances.active or scenario.control.dropout > 0):
        raise InputError(
            "robust",
            "the scenario has no seeded disturbance (noise, wind, mismatch, dropout)"
            "; its K runs would be the same",
        )
    if start is None:
        start = current_values(scenario, space)
    else:
        for key, value in start.items():
            low, high = space.get(key, (math.nan, math.nan))
            if not (isinstance(value, (int, float)) and low <= value <= high):
                raise InputError(f"start.{key}", f"{value!r} is not in the space [{low}, {high}]")
    # the gain each tuned value is written into: delta_uav.x -> delta_uav, gains.beta -> beta
    tuned_gains = {k.split(".")[0] if k.startswith("delta") else k.split(".")[1] for k in space}
    for i, pair in enumerate(scenario.pairs):
        for key in sorted(tuned_gains):
            if pair.gains is not None and getattr(pair.gains, key, None) is not None:
                raise InputError(f"pairs[{i}].gains.{key}", "overrides a tuned gain; remove it")
    apply_params(scenario, {k: lo for k, (lo, _) in space.items()})  # the space is writable
    if scheduler == "processes":
        check_study("tune", [scenario], {})
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / STUDY_DB).is_file():
        raise InputError("--out", f"{out} is a folder that holds no tuning study")
    settings = tune_settings(scenario, space, float(margin), float(ground_tol), robust, seed, start)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        study = _open_study(out, settings, lambda k: trial_seeds(seed, 10**6 + k, 1)[0])
    except BaseException:
        if created:
            import shutil

            shutil.rmtree(out, ignore_errors=True)
        raise
    if start is not None and not study.trials:
        study.enqueue_trial(dict(start), user_attrs={"start": True})
    _requeue_interrupted(study)
    done_before = _finished(study)
    workers = num_workers or os.cpu_count() or 1
    size = batch_size or 2 * workers
    with _executor(scheduler, workers) as compute:
        while (finished := _finished(study)) < trials:
            batch = [study.ask() for _ in range(min(size, trials - finished))]
            seeds = [trial_seeds(seed, t.number, robust) if robust else None for t in batch]
            values = [
                {k: t.suggest_float(k, lo, hi, log=True) for k, (lo, hi) in space.items()}
                for t in batch
            ]
            results = compute(
                [
                    (scenario, p, float(margin), float(ground_tol), s)
                    for p, s in zip(values, seeds, strict=True)
                ]
            )
            for t, ev in zip(batch, results, strict=True):
                _tell(study, t, ev)
            if progress is not None:
                progress(*_progress(study, trials))
    return _result(study, out, scenario, settings, done_before, report)


def _tell(study, trial, ev: Evaluation) -> None:
    for key, value in ev.constraints.items():
        trial.set_constraint(key, value)
        trial.set_user_attr(f"constraint_{key}", value)  # also for the table and report
    attrs = {
        "status": ev.status,
        "message": ev.message[:500],
        "feasible": ev.feasible,
        "slowest_landing": ev.slowest_landing,
        "min_clearance": ev.min_clearance,
        "uav_peak_accel": ev.uav_peak_accel,
        "uav_peak_speed": ev.uav_peak_speed,
        "platform_peak_accel": ev.platform_peak_accel,
        "platform_peak_speed": ev.platform_peak_speed,
        "runs": ev.runs,
        "wall_s": ev.wall_s,
    }
    for key, value in attrs.items():
        if isinstance(value, float) and not math.isfinite(value):
            value = None  # JSON in the database has no nan
        trial.set_user_attr(key, value)
    study.tell(trial, ev.objective)


def _progress(study, trials: int) -> tuple[int, int, int, float]:
    from optuna.trial import TrialState

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    feasible = [t for t in done if t.user_attrs.get("feasible")]
    best = min((t.value for t in feasible), default=math.nan)
    return len(done), len(done) - len(feasible), trials, best


class _executor:
    """A callable that evaluates a list of trials on Dask (one persistent process pool)."""

    def __init__(self, scheduler: Any, workers: int):
        self.scheduler = scheduler
        self.workers = workers
        self.pool = None

    def __enter__(self):
        if self.scheduler == "processes":
            self.pool = process_pool(self.workers)
        return self

    def __exit__(self, *exc) -> None:
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)

    def __call__(self, items: list[tuple]) -> list[Evaluation]:
        import dask

        if is_cluster(self.scheduler):  # one trial per task; a lost one is a failed trial
            results: dict[int, Evaluation] = {}
            run_batches(
                _evaluate_batch,
                [[k] for k in range(len(items))],
                (items,),
                scheduler=self.scheduler,
                num_workers=None,
                on_done=lambda batch, out: results.update(zip(batch, out, strict=True)),
                on_lost=lambda k, reason: results.update({k: lost_evaluation(*items[k], reason)}),
            )
            return [results[k] for k in range(len(items))]
        tasks = [dask.delayed(_evaluate_trial)(*item) for item in items]
        options: dict[str, Any] = {"scheduler": self.scheduler}
        if self.pool is not None:
            options["pool"] = self.pool
        else:
            options["num_workers"] = self.workers
        with dask.config.set(chunksize=1):  # one trial per process task, not 6
            return list(dask.compute(*tasks, **options))


def _result(study, out, scenario, settings, done_before, report) -> TuneResult:
    from optuna.trial import TrialState

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    feasible = [t for t in done if t.user_attrs.get("feasible")]
    best = best_scenario = None
    if feasible:
        t = min(feasible, key=lambda t: (t.value, t.number))
        best = BestTrial(t.number, dict(t.params), float(t.value), dict(t.user_attrs))
        best_scenario = apply_params(scenario, t.params, name=f"{scenario.name}-tuned")
    result = TuneResult(
        out,
        scenario,
        settings,
        len(done),
        done_before,
        len(done) - done_before,
        len(feasible),
        best,
        best_scenario,
    )
    if report:
        from uavland.studies.tune_report import write_outputs

        files = write_outputs(study, result)
        result = TuneResult(**{**result.__dict__, "files": files})
    return result
