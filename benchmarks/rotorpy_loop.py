"""The closed loop flown by RotorPy itself (``plant.uav.dynamics: rotorpy``) against the compiled
plant, side by side in one run.

    python benchmarks/rotorpy_loop.py [--seconds 5] [--repeat 3] [--full]

* ``flight``: the first --seconds of examples/paper-realizable-quadrotor.yaml (two Crazyflies
  at a 200 Hz attitude loop on two cars, 50 Hz law, sensor noise and gusts; both UAVs in flight
  throughout) on the compiled plant, on RotorPy's own ``Multirotor`` and ``SE3Control`` with
  its default solve_ivp (RK45), and on RotorPy with DOP853 at rtol = atol = 1e-12 (the
  equality tests' reference): wall and CPU time per second of flight (best of --repeat warm
  runs; one run for the RotorPy rows when --repeat is 1), per UAV and control sample, the
  ratio to the compiled plant, and the largest UAV position difference from the tight
  RotorPy run.
* ``full`` (--full): the example to its end (300 s; the pairs touch down near 200 s, after
  which the landed UAVs' plants rest) once on each of the compiled plant and RotorPy's RK45,
  with the touchdown times.

Prints the numbers and saves benchmarks/rotorpy_loop.json (--json NAME: benchmarks/NAME.json).
The machine's load average is saved with them: on shared cores every time is inflated.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from timing import machine_header, save_json  # noqa: E402

import uavland  # noqa: E402

EXAMPLE = HERE.parent / "examples" / "paper-realizable-quadrotor.yaml"
TIGHT = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}
PLANTS = {
    "compiled": {},
    "rotorpy_rk45": {"dynamics": "rotorpy"},
    "rotorpy_dop853_1e-12": {"dynamics": "rotorpy", "rotorpy_integrator": TIGHT},
}


def _scenario(t_end: float | None, **uav) -> uavland.Scenario:
    data = uavland.Scenario.from_file(EXAMPLE).model_dump(mode="json")
    data["plant"]["uav"].update(uav)
    if t_end is not None:
        data["simulation"]["t_end"] = t_end
    return uavland.Scenario.model_validate(data)


def _timed(scenario, repeat: int):
    """(best wall s, best CPU s, the last result) of ``repeat`` runs after a warm-up run."""
    result = uavland.simulate(scenario)
    walls, cpus = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        result = uavland.simulate(scenario)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(walls), min(cpus), result


def flight(seconds: float, repeat: int) -> dict:
    """Wall and CPU time per second of flight on each plant."""
    rows, results = {}, {}
    for name, uav in PLANTS.items():
        s = _scenario(seconds, **uav)
        runs = repeat if name == "compiled" else max(1, repeat // 2)
        wall, cpu, results[name] = _timed(s, runs)
        samples = int(round(seconds * s.control.rate)) * s.n  # UAV control intervals flown
        rows[name] = {
            "runs": runs,
            "wall_s": wall,
            "cpu_s": cpu,
            "wall_s_per_flight_s": wall / seconds,
            "cpu_s_per_flight_s": cpu / seconds,
            "us_per_uav_interval": 1e6 * wall / samples,
        }
    ref = results["rotorpy_dop853_1e-12"].uav_pos
    for name, row in rows.items():
        row["ratio_to_compiled"] = row["wall_s"] / rows["compiled"]["wall_s"]
        row["max_uav_pos_diff_from_tight_m"] = float(np.abs(results[name].uav_pos - ref).max())
    s = _scenario(seconds)
    return {
        "scenario": s.name,
        "flight_s": seconds,
        "control_rate_hz": s.control.rate,
        "inner_rate_hz": s.plant.uav.inner_rate,
        "uavs": s.n,
        "plants": rows,
    }


def full() -> dict:
    """The example to its end, once on the compiled plant and once on RotorPy's RK45."""
    out = {}
    for name in ("compiled", "rotorpy_rk45"):
        s = _scenario(None, **PLANTS[name])
        uavland.simulate(_scenario(0.1, **PLANTS[name]))  # kernels loaded
        t0, c0 = time.perf_counter(), time.process_time()
        r = uavland.simulate(s)
        out[name] = {
            "wall_s": time.perf_counter() - t0,
            "cpu_s": time.process_time() - c0,
            "status": r.status.value,
            "t_final": r.t_final,
            "touchdown_s": [p.touchdown_time for p in r.metrics.pairs],
        }
    c, p = out["compiled"], out["rotorpy_rk45"]
    out["ratio"] = p["wall_s"] / c["wall_s"]
    out["touchdown_difference_s"] = [
        abs(a - b) for a, b in zip(c["touchdown_s"], p["touchdown_s"], strict=True)
    ]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--json", default="rotorpy_loop", help="benchmarks/NAME.json")
    args = ap.parse_args()
    out: dict = machine_header()
    out["flight"] = flight(args.seconds, args.repeat)
    for name, row in out["flight"]["plants"].items():
        print(
            f"{name:>22}: {row['wall_s_per_flight_s']:.4g} s per s of flight "
            f"(CPU {row['cpu_s_per_flight_s']:.4g}), {row['us_per_uav_interval']:.4g} us per UAV "
            f"interval, x{row['ratio_to_compiled']:.4g}; "
            f"{row['max_uav_pos_diff_from_tight_m']:.3g} m from RotorPy at 1e-12",
            flush=True,
        )
    if args.full:
        out["full"] = full()
        print("full:", out["full"], flush=True)
    out["load_average_end"] = os.getloadavg()
    save_json(HERE / f"{args.json}.json", out)
    print(f"saved {HERE / f'{args.json}.json'}")


if __name__ == "__main__":
    main()
