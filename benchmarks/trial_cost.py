"""Where a robustness trial's time goes, and a thousand trials on the old path and the new one.

    python benchmarks/trial_cost.py [--trials 1000] [--reps 2] [--profile 100] [--base b196fc9]

The scenario is examples/paper-realizable-disturbed.yaml (paper-realizable, a 50 Hz loop,
sensor noise and gusts; 400 s, 20,000 control samples a trial), trials differing only in their
seeds (``uavland robustness FILE --trials N``).

1. **Breakdown** (this process, one worker's view): ``--profile`` trials run under cProfile as
   the study runs them, old style (validated trial scenario, 200 recorded rows, one Parquet part
   per trial) and new (copied scenario, 2 recorded rows, one part per batch); the time of each
   stage per trial; then, inside the compiled loop, the cost per control sample of its parts
   (the law, the contact search, the tracker, the plant's exact step), each timed over the
   states of a recorded trial by a numba loop that calls the loop's own kernels.
2. **Side by side**: ``uavland robustness FILE --trials N -q`` from a checkout of ``--base`` (the
   old path, ``git archive``) and from this tree, in separate processes, interleaved ``--reps``
   times, on 2 workers (``processes``), with a shared numba cache warmed first. Both tables
   must be equal (every column but wall_s; checked).

Prints the numbers and saves benchmarks/trial_cost.json.
"""

from __future__ import annotations

import argparse
import cProfile
import csv
import json
import os
import pstats
import re
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCENARIO = ROOT / "examples" / "paper-realizable-disturbed.yaml"

# stage -> (file suffix, function name) whose cumulative time is the stage's
STAGES = {
    "trial scenario (build, validate)": ("", "trial_scenario"),
    "compiled model": ("compiled/kernels.py", "compiled_model"),
    "loop inputs": ("solvers/sampled.py", "__init__"),
    "random draws (numpy)": ("solvers/sampled.py", "draws"),
    "compiled loop (run_samples)": ("solvers/sampled_loop.py", "run_samples"),
    "final state observed": ("solvers/sampled_loop.py", "observe_final"),
    "recorded rows gathered": ("solvers/sampled.py", "_rows"),
    "diagnostics over recorded rows": ("analysis/metrics.py", "evaluate_trajectory"),
    "metrics": ("analysis/metrics.py", "compute_metrics"),
    "status": ("simulation/status.py", "classify"),
    "result (all of _result)": ("simulation/simulate.py", "_result"),
    "simulate() total": ("simulation/simulate.py", "simulate"),
    "summary row": ("studies/sweep.py", "summary_row"),
    "dataset append": ("studies/dataset.py", "append"),
}


def _stage_times(stats: pstats.Stats, trials: int) -> dict[str, float]:
    out = {}
    for stage, (suffix, name) in STAGES.items():
        total = sum(
            value[3]
            for (path, _, func), value in stats.stats.items()
            if path.endswith(suffix) and func == name
        )
        out[stage] = 1e3 * total / trials
    return out


def breakdown(trials: int) -> dict:
    """Per-trial stage times (ms), old style and new, one process."""
    import uavland.studies.robustness as rb
    from uavland.scenario import load_scenario
    from uavland.simulation.simulate import simulate
    from uavland.studies.dataset import open_dataset
    from uavland.studies.sweep import summary_row

    base = load_scenario(SCENARIO)
    unc = rb.Uncertainties()

    def trial_scenario(k: int):  # as robustness.trial_scenario built it at --base
        data = base.model_dump(mode="json")
        data["disturbances"]["seed"] = rb.trial_seed(0, k)
        data["name"] = f"{base.name}[trial {k} of seed 0]"
        return rb.scenario_from_data(data)

    def old_trial(k: int, ds) -> None:  # the trial as the study ran it at --base
        start = time.perf_counter()
        scenario = trial_scenario(k)
        row = summary_row(simulate(scenario, max_points=200), (), time.perf_counter() - start)
        ds.append([{"trial": k, "seed": rb.trial_seed(0, k), **row}])

    def new_batch(ks: list[int], ds) -> None:
        ds.append(rb._trial_rows(ks, base, unc, 0))

    for k in range(3):  # numba kernels loaded
        rb.trial_row(base, unc, 0, k)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for style in ("old", "new"):
            ds = open_dataset(Path(tmp) / style, {"style": style}, key="trial")
            ks = list(range(100, 100 + trials))
            start = time.perf_counter()
            if style == "old":
                for k in ks:
                    old_trial(k, ds)
            else:
                for j in range(0, trials, 32):
                    new_batch(ks[j : j + 32], ds)
            plain = (time.perf_counter() - start) / trials * 1e3
            profile = cProfile.Profile()
            profile.enable()
            if style == "old":
                for k in ks:
                    old_trial(k, ds)
            else:
                for j in range(0, trials, 32):
                    new_batch(ks[j : j + 32], ds)
            profile.disable()
            stages = _stage_times(pstats.Stats(profile), trials)
            out[style] = {"ms_per_trial_unprofiled": plain, "stages_ms_per_trial": stages}
    return out


def law_harness():
    """A compiled loop that evaluates the sampled loop's law (``sampled_loop._law``, force and
    L's parts, work arrays made once) at every state row of Y: (Y, n, code, args, pairs, cut,
    delta, held) -> the sum of L, for timing."""
    import numba
    import numpy as np

    from uavland.compiled.forces import force_with_work
    from uavland.solvers.sampled_loop import _law

    @numba.njit
    def h_law(Y, n, code, args, pairs, cut, delta, held):
        xdot, out, s = np.empty(Y.shape[1]), np.empty((2 * n, 3)), 0.0
        work = force_with_work(n)
        for k in range(Y.shape[0]):
            s += _law(Y[k], n, code, args, pairs, cut, delta, xdot, out, held, work)
        return s

    return h_law


def loop_parts() -> dict:
    """us per control sample of the compiled loop's parts, over a recorded trial's states."""
    import numba
    import numpy as np

    import uavland.studies.robustness as rb
    from uavland.analysis.metrics import LandingCriteria
    from uavland.compiled import compiled_model, forces
    from uavland.compiled.bundles import PLATFORM, UAV
    from uavland.compiled.forces import NO_ROWS
    from uavland.model.control import get_law
    from uavland.scenario import load_scenario
    from uavland.simulation.simulate import simulate
    from uavland.solvers import sampled as sm
    from uavland.solvers import sampled_loop as sk
    from uavland.solvers import tracking as tr

    base = load_scenario(SCENARIO)
    scenario = rb.trial_scenario(base, rb.Uncertainties(), 0, 1)
    res = simulate(scenario, max_points=None)
    Y = np.ascontiguousarray(res.y[:-1])
    A = np.ascontiguousarray(res.accel[:-1])
    model = compiled_model(scenario.params, get_law("exact"), None)
    inputs = sm._Inputs(scenario, model, 400.0, None, LandingCriteria())
    code, args, pairs, cut, delta, held, _, _ = inputs.law
    rp, rv, eta, oc, ro, cross = inputs.geometry
    kd, n = inputs.plant.kd, inputs.n
    contact, propagate = sk._earliest_contact, sk.propagate
    force_into, work_of = forces.force_parts_into, forces.force_with_work
    h_law = law_harness()

    @numba.njit
    def h_force_preallocated(Y, n, code, args, pairs, cut):
        work, s = work_of(n), 0.0
        for k in range(Y.shape[0]):
            force_into(Y[k], n, code, args[0], args[1], args[2], args[3], args[4], args[5],
                       args[6], args[7], args[8], args[9], args[10], args[11], pairs, cut, True,
                       NO_ROWS, work)  # fmt: skip
            s += work[1].sum()
        return s

    @numba.njit
    def h_contact(Y, A, n, kd, tau, rp, rv, eta, oc, ro):
        reach, s = np.empty(2 * n), 0.0
        for k in range(Y.shape[0]):
            s += contact(Y[k], n, A[k], kd, tau, rp, rv, eta, oc, ro, reach)
        return s

    @numba.njit
    def h_observe(Y, n, rp, rv, eta, oc, ro, pu, pv, cross, track):
        for k in range(Y.shape[0]):
            tr.observe(Y[k], k, k * 0.02, 1.0, n, rp, rv, eta, oc, ro, pu, pv, cross, track)

    @numba.njit
    def h_propagate(Y, A, n, kd, tau):
        out, s = np.empty(Y.shape[1]), 0.0
        for k in range(Y.shape[0]):
            propagate(Y[k], n, A[k], kd, tau, out)
            s += out[0]
        return s

    @numba.njit
    def h_track_rest(Y, A, n, tau, rp, rv, track):
        for k in range(Y.shape[0]):
            tr.landing_segments(track, k, Y[k], A[k], n, k * tau, tau)
            tr.hold(A[k], tau, track)
            tr.interval_end(Y[k], Y[k], A[k], n, k * tau, tau, k + 1, rp, rv, track)

    def per_sample(f, *a) -> float:
        f(*a)
        best = min(_timed(f, *a) for _ in range(7))
        return 1e6 * best / Y.shape[0]

    track = inputs.track
    parts = {
        "law at one state (force + L's parts; twice a sample with sensor noise)": per_sample(
            h_law, Y, n, code, args, pairs, cut, delta, held
        ),
        "the same force + parts into work arrays made once": per_sample(
            h_force_preallocated, Y, n, code, args, pairs, cut
        ),
        "contact search": per_sample(h_contact, Y, A, n, kd, 0.02, rp, rv, eta, oc, ro),
        "tracker: observe": per_sample(
            h_observe, Y, n, rp, rv, eta, oc, ro, pairs[UAV], pairs[PLATFORM], cross, track
        ),
        "tracker: segments, hold, interval end": per_sample(
            h_track_rest, Y, A, n, 0.02, rp, rv, track
        ),
        "plant: exact step": per_sample(h_propagate, Y, A, n, kd, 0.02),
    }
    fresh = sm._Inputs(scenario, model, 400.0, 2, LandingCriteria())
    start = time.perf_counter()
    for _ in range(5):
        for k0 in range(0, fresh.total, sm.CHUNK):
            fresh.draws(min(sm.CHUNK, fresh.total - k0))
    parts["random draws (numpy, per chunk)"] = 1e6 * (time.perf_counter() - start) / 5 / 20000
    start = time.perf_counter()
    for _ in range(5):
        sm._run_chunks(sm._Inputs(scenario, model, 400.0, 2, LandingCriteria()), 400.0, None)
    parts["whole loop (draws included)"] = 1e6 * (time.perf_counter() - start) / 5 / 20000
    return parts


def _rows_of(batch: list[int]) -> list[dict]:
    """A batch's rows without the trials: what a study ships besides the physics."""
    return [{"trial": k, "status": "landed", "message": "x" * 200, "t_final": 400.0,
             **{f"column_{j}": float(j) for j in range(24)}} for k in batch]  # fmt: skip


def task_overhead(trials: int, workers: int = 2) -> dict:
    """The study's machinery without the physics: ``trials`` rows made by a no-op in batches of
    32 on Dask's process scheduler, each batch appended as a part (s, whole and per trial)."""
    from uavland.studies.dataset import open_dataset
    from uavland.studies.execution import batches, run_batches

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for scheduler in ("synchronous", "processes"):
            ds = open_dataset(Path(tmp) / scheduler, {"s": scheduler}, key="trial")
            start = time.perf_counter()
            run_batches(_rows_of, batches(list(range(trials)), workers, 32), (),
                        scheduler=scheduler, num_workers=workers,
                        on_done=lambda batch, rows, ds=ds: ds.append(rows))  # fmt: skip
            wall = time.perf_counter() - start
            out[scheduler] = {"s": wall, "ms_per_trial": 1e3 * wall / trials}
    return out


def _timed(f, *a) -> float:
    start = time.perf_counter()
    f(*a)
    return time.perf_counter() - start


def _checkout(commit: str, where: Path) -> Path:
    archive = where / "old.tar"
    with open(archive, "wb") as fh:
        subprocess.run(["git", "archive", commit, "src"], cwd=ROOT, stdout=fh, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(where / "old", filter="data")
    return where / "old" / "src"


def _study(
    src: Path, out: Path, trials: int, env: dict, scenario: Path = SCENARIO, flags=()
) -> dict:
    """``uavland robustness scenario --trials trials`` (and ``flags``) in a fresh process on 2
    workers, from the sources at ``src``: its wall time, the time it printed, the load."""
    argv = [sys.executable, "-m", "uavland.cli", "robustness", str(scenario), "--trials",
            str(trials), "--out", str(out), "-q", "--workers", "2", *flags]  # fmt: skip
    load = os.getloadavg()[0]
    start = time.perf_counter()
    proc = subprocess.run(argv, env={**env, "PYTHONPATH": str(src)}, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    printed = re.search(r"(\d+) trials in ([0-9.]+) s", proc.stdout)
    return {
        "wall_s": wall,
        "study_s": float(printed.group(2)),
        "load_average_1min_before": load,
        "load_average_1min_after": os.getloadavg()[0],
    }


def _table(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(fh)]


def side_by_side(trials: int, reps: int, base: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "numba"))
        paths = {"old": _checkout(base, tmp), "new": ROOT / "src"}
        for name, src in paths.items():  # compile / load the kernels into the shared cache
            _study(src, tmp / f"warm-{name}", 4, env)
        runs: dict[str, list] = {"old": [], "new": []}
        for rep in range(reps):
            for name in ("old", "new") if rep % 2 == 0 else ("new", "old"):
                out = tmp / f"{name}-{rep}"
                runs[name].append(_study(paths[name], out, trials, env))
                print(f"  {name} rep {rep}: {runs[name][-1]}", flush=True)
        same = _table(tmp / "old-0" / "trials.csv") == _table(tmp / "new-0" / "trials.csv")
    return {"base_commit": base, "runs": runs, "tables_equal": same}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--reps", type=int, default=2)
    parser.add_argument("--profile", type=int, default=100, help="trials profiled per style")
    parser.add_argument("--base", default="b196fc9", help="commit of the old path")
    parser.add_argument("--json", default="trial_cost", help="benchmarks/NAME.json")
    args = parser.parse_args()
    result = {"scenario": str(SCENARIO.relative_to(ROOT)), "cpu_count": os.cpu_count()}
    result["breakdown_ms_per_trial"] = breakdown(args.profile)
    print(json.dumps(result["breakdown_ms_per_trial"], indent=2), flush=True)
    result["loop_us_per_sample"] = loop_parts()
    print(json.dumps(result["loop_us_per_sample"], indent=2), flush=True)
    result["tasks_without_physics"] = task_overhead(args.trials)
    print(json.dumps(result["tasks_without_physics"], indent=2), flush=True)
    result["side_by_side"] = side_by_side(args.trials, args.reps, args.base)
    result["trials"] = args.trials
    for name in ("old", "new"):
        walls = [r["wall_s"] for r in result["side_by_side"]["runs"][name]]
        print(f"{name}: {args.trials} trials, wall {min(walls):.1f}-{max(walls):.1f} s")
    print("tables equal:", result["side_by_side"]["tables_equal"])
    (HERE / f"{args.json}.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
