"""Issue 15, items 1 and 2: the compiled Radau loop (``radau-jit``) and ``simulate_many``,
side by side with today's paths in the same process, on the same load.

    python benchmarks/compiled_loop.py [--runs 200] [--repeat 5] [--skip-baseline]

Table I (exact law, t_end 2200, rtol 1e-8, atol 1e-10): warm whole-call ``simulate()`` and
integration-only (``integrate`` on a prebuilt model) for "cvode" (the default) and
"radau-jit", the vectorised numpy + scipy Radau baseline (benchmarks/baseline_vectorised.py)
once, and the whole-call ratios against it. Ensemble: ``--runs`` Table I variants
(gains.zeta = 1 .. runs) through ``sweep.run`` (Dask processes, 2 workers, cvode: the
``uavland sweep`` path) and ``simulate_many`` (2 spawned workers, radau-jit and cvode), each
including its pool start. Prints the numbers and saves them to benchmarks/compiled_loop.json,
with the load average before and after (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from baseline_vectorised import run_vectorised_baseline  # noqa: E402
from timing import best_mean_ms  # noqa: E402

import uavland  # noqa: E402
from uavland import scenarios, sweep  # noqa: E402
from uavland.integrate import integrate  # noqa: E402
from uavland.model.control import get_law  # noqa: E402
from uavland.model.kernels import compiled_model  # noqa: E402

SOLVERS = ("cvode", "radau-jit")


def table1(repeat: int, skip_baseline: bool) -> dict:
    sc = scenarios.paper()
    law = get_law("exact")
    params = sc.params
    x0 = sc.initial_state()
    model = compiled_model(params, law)
    out: dict = {}
    for solver in SOLVERS:
        whole = best_mean_ms(lambda s=solver: uavland.simulate(sc, solver=s), repeat)
        inner = best_mean_ms(
            lambda s=solver: integrate(x0, params, law, 2200.0, solver=s, model=model), repeat
        )
        r = uavland.simulate(sc, solver=solver)
        out[solver] = {
            "simulate_best_ms": round(whole[0], 2),
            "simulate_mean_ms": round(whole[1], 2),
            "integrate_best_ms": round(inner[0], 2),
            "integrate_mean_ms": round(inner[1], 2),
            "steps": r.stats.steps,
            "nfev": r.stats.nfev,
            "njev": r.stats.njev,
            "landing_times": [p.landing_time for p in r.metrics.pairs],
        }
        print(solver, out[solver], flush=True)
    if not skip_baseline:
        start = time.perf_counter()
        run_vectorised_baseline(sc, 2200.0, 1e-8, 1e-10)
        base = time.perf_counter() - start
        out["vectorised_baseline_s"] = round(base, 3)
        for solver in SOLVERS:
            out[solver]["ratio_vs_vectorised"] = round(
                base * 1e3 / out[solver]["simulate_best_ms"], 1
            )
        print("vectorised baseline", out["vectorised_baseline_s"], "s", flush=True)
    return out


def ensemble(runs: int) -> dict:
    grid = sweep.grid(scenarios.paper(), {"gains.zeta": list(range(1, runs + 1))})
    items = [r.scenario for r in grid]
    out: dict = {"runs": runs}
    start = time.perf_counter()
    table = sweep.run(grid, num_workers=2)
    out["sweep_run_processes_cvode_s"] = round(time.perf_counter() - start, 2)
    print("sweep.run", out["sweep_run_processes_cvode_s"], flush=True)
    for solver in ("radau-jit", "cvode"):
        start = time.perf_counter()
        results = uavland.simulate_many(items, workers=2, solver=solver)
        out[f"simulate_many_{solver}_s"] = round(time.perf_counter() - start, 2)
        print("simulate_many", solver, out[f"simulate_many_{solver}_s"], flush=True)
        landed = sum(r.status is uavland.Status.LANDED for r in results)
        out[f"simulate_many_{solver}_landed"] = landed
    out["sweep_landed"] = sum(row["status"] == "landed" for row in table)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--skip-baseline", action="store_true")
    args = parser.parse_args()
    numbers = {"load_average_before": [round(v, 2) for v in os.getloadavg()]}
    numbers["cpus"] = os.cpu_count()
    numbers["table1"] = table1(args.repeat, args.skip_baseline)
    numbers["ensemble"] = ensemble(args.runs)
    numbers["load_average_after"] = [round(v, 2) for v in os.getloadavg()]
    print(json.dumps(numbers, indent=2))
    (HERE / "compiled_loop.json").write_text(json.dumps(numbers, indent=2) + "\n")


if __name__ == "__main__":
    main()
