"""Reproduce the measured table of docs/model.md (exact vs printed law, vertical damping).

python docs/model_numbers.py
"""

from __future__ import annotations

import uavland


def main() -> None:
    base = uavland.scenarios.paper()
    print(
        "| delta_i6 | law | status | max dL/dt | largest rise of L"
        " | final platform z | height change |"
    )
    for delta_z in (1e6, 100.0, 1.0):
        gains = base.gains.model_copy(update={"delta_platform": (1e3, 1e3, delta_z)})
        scenario = base.with_updates(gains=gains)
        for law in ("exact", "paper"):
            r = uavland.simulate(scenario, law=law, solver="radau")
            m = r.metrics
            z = ", ".join(f"{v:.3f}" for v in r.platform_pos[-1, :, 2])
            dz = ", ".join(f"{p.max_height_change:.3f}" for p in m.pairs)
            print(
                f"| {delta_z:g} | {law} | {r.status.value} | {r.lyapunov_rate.max():.3g} |"
                f" {m.lyapunov_max_rise:.2g} | {z} | {dz} |"
            )


if __name__ == "__main__":
    main()
