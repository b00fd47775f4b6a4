"""Regenerate tests/data/regression_table1.json: Table I at tight tolerance, both laws.

Run from the repository root:

    python tests/data/make_regression.py

It integrates with scipy Radau at rtol = 1e-12, atol = 1e-14 (analytic Jacobian) and stores the
state at REGRESSION_TIMES from the solver's dense output, with L at those times.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

import uavland
from uavland.model.potentials import lyapunov

REGRESSION_TIMES = [10.0, 40.0, 410.0, 1000.0, 2200.0]
RTOL, ATOL = 1e-12, 1e-14


def main() -> None:
    scenario = uavland.scenarios.paper()
    out = {
        "command": "python tests/data/make_regression.py",
        "solver": "scipy Radau, analytic Jacobian",
        "rtol": RTOL,
        "atol": ATOL,
        "times": REGRESSION_TIMES,
        "laws": {},
    }
    for law in ("exact", "paper"):
        start = time.perf_counter()
        result = uavland.simulate(scenario, law=law, rtol=RTOL, atol=ATOL, solver="radau")
        states = []
        for t in REGRESSION_TIMES:
            snap = result.at(t)
            x = uavland.model.pack(snap.uav_pos, snap.uav_vel, snap.platform_pos, snap.platform_vel)
            states.append({"t": t, "x": x.tolist(), "lyapunov": lyapunov(x, scenario.params)})
        out["laws"][law] = {
            "status": result.status.value,
            "steps": result.stats.steps,
            "wall_s": round(time.perf_counter() - start, 2),
            "landing_times": [p.landing_time for p in result.metrics.pairs],
            "states": states,
        }
        print(law, result.status.value, result.stats, f"{time.perf_counter() - start:.1f} s")
    path = Path(__file__).with_name("regression_table1.json")
    path.write_text(json.dumps(out, indent=1) + "\n")
    print("wrote", path)


if __name__ == "__main__":
    np.set_printoptions(precision=17)
    main()
