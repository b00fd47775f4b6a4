"""Table I with the paper's free platforms (held down by delta_i6 = 1e6) and with planar ones.

    python benchmarks/planar.py

``platform_motion: planar`` (not the paper) holds every platform at its initial height, so the
stiff z damping delta_i6 = 1e6 of Table I no longer enters the closed loop. Each row is Table I
to t_end = 2200 s at the scenario's tolerances, on CVODE with the dense and the Krylov linear
solver, under the exact and the printed law; one more pair of rows softens delta_i6 to 1e3 to
show what the free platforms then do. Prints and saves benchmarks/planar.json: status, landing
times, smallest clearance of every kind, the platforms' largest height change and z speed,
solver steps, RHS and Jacobian counts, L(0) -> L(end), wall time (best of REPEATS warm runs).
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np

import uavland
from uavland.model.state import unpack

REPEATS = 7
ROOT = Path(__file__).resolve().parents[1]


def variant(scenario: uavland.Scenario, motion: str, delta_z: float | None = None):
    data = {**scenario.model_dump(), "platform_motion": motion}
    if delta_z is not None:
        data["gains"] = {**data["gains"], "delta_platform": [1000.0, 1000.0, delta_z]}
    return uavland.Scenario.model_validate(data)


def measure(scenario: uavland.Scenario, law: str, solver: str) -> dict:
    uavland.simulate(scenario, law=law, solver=solver, t_end=5.0)  # numba cache warm
    best = np.inf
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = uavland.simulate(scenario, law=law, solver=solver)
        best = min(best, time.perf_counter() - start)
    m = result.metrics
    s = unpack(result.y)
    return {
        "status": result.status.value,
        "landing_times_s": [p.landing_time for p in m.pairs],
        "min_clearance_m": m.min_clearance,
        "platform_max_height_change_m": float(
            np.max(np.abs(s.platform_pos[..., 2] - s.platform_pos[0, :, 2]))
        ),
        "platform_max_z_speed_m_s": float(np.max(np.abs(s.platform_vel[..., 2]))),
        "steps": m.steps,
        "nfev": m.nfev,
        "njev": m.njev,
        "lyapunov_initial": m.lyapunov_initial,
        "lyapunov_final": m.lyapunov_final,
        "lyapunov_max_rise": m.lyapunov_max_rise,
        "wall_s": best,
    }


def main() -> None:
    paper = uavland.scenarios.paper()
    cases = [
        (motion, law, solver, None)
        for solver in ("cvode-dense", "cvode-krylov")
        for law in ("exact", "paper")
        for motion in ("free", "planar")
    ] + [("free", "exact", "cvode-dense", 1e3), ("planar", "exact", "cvode-dense", 1e3)]
    rows = []
    for motion, law, solver, delta_z in cases:
        row = {
            "platform_motion": motion,
            "law": law,
            "solver": solver,
            "delta_i6": 1e6 if delta_z is None else delta_z,
            **measure(variant(paper, motion, delta_z), law, solver),
        }
        rows.append(row)
        land = ", ".join("-" if t is None else f"{t:.2f}" for t in row["landing_times_s"])
        c = row["min_clearance_m"]
        print(
            f"{motion:6s} {law:5s} {solver:12s} d6={row['delta_i6']:7.0e} {row['status']:8s} "
            f"land {land} | uav_obst {c['uav_obstacle']:.3f} uav_uav {c['uav_uav']:.2f} "
            f"plat_obst {c['platform_obstacle']:.3f} plat_plat {c['platform_platform']:.2f} "
            f"uav_plat {c['uav_platform']:.2f} | dz {row['platform_max_height_change_m']:.3g} "
            f"| {row['steps']} steps {row['nfev']} RHS {row['njev']} Jac | "
            f"{row['wall_s']:.3f} s"
        )
    meta = {
        "command": "python benchmarks/planar.py",
        "scenario": "Table I (t_end 2200 s, rtol 1e-8, atol 1e-10)",
        "repeats": REPEATS,
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs (shared with other jobs)",
    }
    out = ROOT / "benchmarks" / "planar.json"
    out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n")
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
