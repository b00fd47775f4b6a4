"""The plain baseline of issue 5: what a researcher would write first.

The numpy right-hand side of :mod:`uavland.model.control` and scipy's
``solve_ivp(method="Radau")`` with its own finite-difference Jacobian; no events, no
compiled code. Kept here only to measure the library against.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from uavland.model.control import closed_loop_rhs, get_law
from uavland.scenario import Scenario


def run_baseline(scenario: Scenario, t_end: float, rtol: float, atol: float, law: str = "exact"):
    """solve_ivp's OdeResult (with dense output ``sol``) for the scenario's closed loop."""
    params = scenario.params
    control = get_law(law)
    return solve_ivp(
        lambda _t, x: closed_loop_rhs(x, params, control),
        (0.0, t_end),
        np.asarray(scenario.initial_state(), dtype=float),
        method="Radau",
        rtol=rtol,
        atol=atol,
        dense_output=True,
    )
