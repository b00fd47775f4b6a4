"""The closed loop on vehicle dynamics (``plant:``), side by side with its baselines, in one run.

    python benchmarks/closed_loop.py [--repeat 5] [--trials 1000] [--workers 2] [--skip-study]

* ``plant step``: RotorPy 3.0.0's own ``Multirotor.step`` (solve_ivp RK45, its default
  tolerances; rotor commands held for dt = 10 ms) against the compiled plant's ``step`` (RK4 at
  the step ``fly_interval`` uses) per 10 ms step, from Python and inside a compiled loop; and
  one 20 ms control interval (the 50 Hz law's command held, attitude loop at 500 Hz):
  ``fly_interval_rotorpy`` (SE3Control + ``Multirotor.step``) against ``fly_interval``.
  Crazyflie, best and mean of --repeat timed runs after a warm-up.
* ``example``: examples/paper-realizable-quadrotor.yaml to its end (``uavland.simulate``, two
  Crazyflies and two cars, 300 s at 50 Hz), against the same scenario on point masses
  (``plant: {}``); best and mean of --repeat warm runs, and the best CPU time (process_time:
  less sensitive to other jobs on shared cores than the wall clock).
* ``study``: a robustness study of that scenario (its disturbances redrawn per trial, plus
  initial-position jitter 0.2 m and gains within 5 %; Dask processes, --workers workers) of
  --trials trials, and the time for 1000 trials extrapolated linearly from it when --trials is
  smaller; the per-trial wall time inside the workers (mean of the rows' ``wall_s``); and 10
  trials one by one in this process: their CPU time per trial, and 1000 x that / --workers,
  what the study would take on idle cores if it scaled perfectly (an estimate, labelled so).

Prints the numbers and saves benchmarks/closed_loop.json (--json NAME: benchmarks/NAME.json).
The machine's load average is saved with them: on shared cores every time is inflated.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from quadrotor_plant import _fly_loop, _rk4_step, _step_loop, best_mean  # noqa: E402
from timing import machine_header, save_json  # noqa: E402

from uavland.plants import quadrotor as Q  # noqa: E402
from uavland.plants.quadrotor_params import QUAD_PARAMS  # noqa: E402

EXAMPLE = HERE.parent / "examples" / "paper-realizable-quadrotor.yaml"


def plant_step(repeat: int, vehicle: str = "crazyflie") -> dict:
    """RotorPy's Multirotor.step and fly_interval_rotorpy against the compiled plant, us."""
    from rotorpy.vehicles.multirotor import Multirotor

    qp = QUAD_PARAMS[vehicle]
    prm = Q.QuadrotorParams.from_quad_params(qp)
    settings = Q.LowLevelSettings()
    p, c = prm.pack(), settings.pack(prm)
    rng = np.random.default_rng(0)
    s = Q.hover_state(prm, [0.0, 0.0, 1.0])
    s[10:13] = 0.1 * rng.normal(size=3)
    cmd = prm.hover_rotor_speed * (1.0 + 0.01 * rng.normal(size=4))
    out = np.empty(Q.NS)
    dt = 0.01
    n_sub = int(np.ceil(dt / _rk4_step(prm) - 1e-9))
    state, control = Q.unpack_state(s), {"cmd_motor_speeds": cmd}
    rotorpy = Multirotor(qp)
    row: dict = {"vehicle": vehicle, "step_dt_s": dt, "rk4_substeps": n_sub}
    row["step_rotorpy_us"] = best_mean(
        lambda: [rotorpy.step(state, control, dt) for _ in range(200)], repeat, 200
    )
    row["step_ours_python_us"] = best_mean(
        lambda: [Q.step(s, cmd, dt, n_sub, p, out) for _ in range(5000)], repeat, 5000
    )
    row["step_ours_compiled_us"] = best_mean(
        lambda: _step_loop(s, cmd, dt, n_sub, p, out, 20_000), repeat, 20_000
    )
    tau, a, wind, report = 0.02, np.array([0.5, -0.3, 0.2]), np.zeros((1, 3)), np.empty(Q.NREP)
    pair = Q.rotorpy_pair(qp, settings)
    row["interval_s"] = tau
    row["interval_rotorpy_us"] = best_mean(
        lambda: [
            Q.fly_interval_rotorpy(*pair, Q.unpack_state(s), a, 0.0, tau, wind, c)
            for _ in range(20)
        ],
        max(2, repeat // 2),
        20,
    )
    row["interval_ours_compiled_us"] = best_mean(
        lambda: _fly_loop(s, a, tau, wind, p, c, out, report, 5000), repeat, 5000
    )
    row["step_ratio"] = row["step_rotorpy_us"]["best_us"] / row["step_ours_compiled_us"]["best_us"]
    row["interval_ratio"] = (
        row["interval_rotorpy_us"]["best_us"] / row["interval_ours_compiled_us"]["best_us"]
    )
    return row


def _timed_runs(scenario, repeat: int) -> tuple[dict, object]:
    import uavland

    result = uavland.simulate(scenario)  # warm: numba kernels loaded
    times, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        result = uavland.simulate(scenario)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    timing = {"best_s": min(times), "mean_s": float(np.mean(times)), "best_cpu_s": min(cpu)}
    return timing, result


def example(repeat: int) -> dict:
    """The example to its end on its plants and on point masses, s."""
    import uavland

    s = uavland.Scenario.from_file(EXAMPLE)
    flown_t, flown = _timed_runs(s, repeat)
    point_t, point = _timed_runs(s.with_updates(plant={}), repeat)
    samples = int(round(flown.t_final * s.control.rate))
    return {
        "scenario": s.name,
        "t_end_s": s.simulation.t_end,
        "control_rate_hz": s.control.rate,
        "samples": samples,
        "closed_loop": {**flown_t, "status": flown.status.value, "t_final": flown.t_final},
        "point_mass": {**point_t, "status": point.status.value, "t_final": point.t_final},
        "closed_loop_us_per_sample": 1e6 * flown_t["best_s"] / samples,
        "target_s": 1.0,
        "target_met": flown_t["best_s"] < 1.0,
    }


def study(trials: int, workers: int, serial: int = 10) -> dict:
    """A robustness study of the example on Dask processes; 1000 trials extrapolated. Also
    ``serial`` trials one by one in this process: their CPU time per trial (what a trial costs
    whatever the load) and the 1000-trial time it gives on ``workers`` idle cores."""
    import uavland
    from uavland.studies import robustness as rb

    base = uavland.Scenario.from_file(EXAMPLE)
    unc = rb.Uncertainties(jitter_uav=0.2, jitter_platform=0.2, gain_scale=0.05)
    rb.trial_row(base, unc, 0, 0)  # this process's kernels loaded (the workers load their own)
    c0, t0 = time.process_time(), time.perf_counter()
    for k in range(serial):
        rb.trial_row(base, unc, 2, k)
    serial_cpu = (time.process_time() - c0) / serial
    serial_wall = (time.perf_counter() - t0) / serial
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = rb.robustness(
            base,
            trials,
            1,
            Path(tmp) / "study",
            unc,
            scheduler="processes",
            num_workers=workers,
            report=False,
        )
        wall = time.perf_counter() - t0
    rows = result.rows
    per_trial = float(np.mean([r["wall_s"] for r in rows]))
    return {
        "trials": trials,
        "workers": workers,
        "uncertainties": {"jitter": 0.2, "gain_scale": 0.05},
        "wall_s": wall,
        "trials_per_s": trials / wall,
        "mean_trial_wall_s_in_worker": per_trial,
        "serial_trials": serial,
        "serial_trial_cpu_s": serial_cpu,
        "serial_trial_wall_s": serial_wall,
        "idle_cores_estimate_1000_s": 1000 * serial_cpu / workers,
        "extrapolated_1000_s": wall * 1000 / trials if trials < 1000 else wall,
        "extrapolated": trials < 1000,
        "success": result.stats.success,
        "status_counts": result.stats.status_counts,
        "target_s": 60.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip-study", action="store_true")
    ap.add_argument("--json", default="closed_loop", help="benchmarks/NAME.json")
    args = ap.parse_args()
    out: dict = machine_header()
    out["plant_step"] = plant_step(args.repeat)
    print("plant step:", out["plant_step"], flush=True)
    out["example"] = example(args.repeat)
    print("example:", out["example"], flush=True)
    if not args.skip_study:
        out["study"] = study(args.trials, args.workers)
        print("study:", out["study"], flush=True)
    out["load_average_end"] = os.getloadavg()
    save_json(HERE / f"{args.json}.json", out)
    print(f"saved {HERE / f'{args.json}.json'}")


if __name__ == "__main__":
    main()
