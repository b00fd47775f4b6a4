"""Run Table I with both control laws and compare them.

python examples/quickstart.py
"""

from __future__ import annotations

import uavland


def main() -> None:
    scenario = uavland.scenarios.paper()
    for law in ("exact", "paper"):
        result = uavland.simulate(scenario, law=law)
        m = result.metrics
        print(
            f"{law:>5}: {result.status.value}, L {m.lyapunov_initial:.6g} -> {m.lyapunov_final:.4g}"
        )
        for p in m.pairs:
            print(
                f"       pair {p.pair}: landed at t = {p.landing_time:.1f} s, platform "
                f"{p.final_target_distance:.3f} m from its target (inside: {p.inside_target})"
            )
        snap = result.at(410.0)
        print(f"       UAV 0 at t = 410 s: {snap.uav_pos[0].round(2)}")


if __name__ == "__main__":
    main()
