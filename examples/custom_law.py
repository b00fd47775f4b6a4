"""A new control law is one small class: here, the exact law with every avoidance force doubled.

python examples/custom_law.py
"""

from __future__ import annotations

import numpy as np

import uavland
from uavland.model import potentials


@uavland.register_law
class StrongerAvoidance(uavland.ControlLaw):
    """f = gradient of L with the repulsive part scaled by 2 (not a gradient law any more)."""

    name = "stronger-avoidance"
    description = "exact attraction, avoidance forces doubled"

    def force(self, x: np.ndarray, params) -> np.ndarray:
        s = uavland.model.unpack(x)
        aux = potentials.auxiliary(np.array(s.uav_pos), np.array(s.platform_pos), params)
        attraction = potentials.attraction_gradient(aux, params.n)
        full = potentials.gradient(x, params)
        return attraction + 2.0 * (full - attraction)

    # force_jacobian is inherited: central differences (slower, but correct).


def main() -> None:
    scenario = uavland.scenarios.paper()
    for law in ("exact", "stronger-avoidance"):
        r = uavland.simulate(scenario, law=law, t_end=200.0, solver="radau")
        gaps = r.metrics.min_clearance
        print(
            f"{law:>18}: {r.status.value}, smallest UAV-obstacle gap {gaps['uav_obstacle']:.2f} m,"
            f" largest rise of L {r.metrics.lyapunov_max_rise:.3g}"
        )


if __name__ == "__main__":
    main()
