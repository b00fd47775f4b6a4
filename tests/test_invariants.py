"""The "L never rises" check of tests/invariants.py must be able to fail.

Two faults, each a law that is almost right:
* the exact gradient law plus a push of 1e-3 N/kg on one UAV (a stray constant term): L rises by
  1.8e-9 L(0) once the UAV has passed its landing point (measured);
* the printed law with delta_i6 = 100 (docs/model.md): L rises by 1.0e-11 L(0) on Table I.
The same scenario under the exact law passes the check.
"""

from __future__ import annotations

import numpy as np
import pytest
from invariants import LYAPUNOV_RISE, assert_lyapunov_never_rises

import uavland
from uavland.model.control import ExactGradientLaw


class PushedLaw(ExactGradientLaw):
    """The exact law with a constant extra acceleration of ``push`` m/s^2 on UAV 0 along +x."""

    name = "pushed-test-law"

    def __init__(self, push: float):
        self.push = push

    def force(self, x, params):
        f = super().force(x, params)
        f[0, 0] -= self.push  # acceleration is -(delta v + f)
        return f


def sideways_landing() -> uavland.Scenario:
    """One pair: the UAV 10 m to the side of its landing point, platform on its target,
    damping near critical so that the run settles in 60 s."""
    return uavland.Scenario(
        name="sideways",
        workspace=(100, 100, 60),
        pairs=[
            {
                "uav": {"position": (40, 50, 15), "radius": 1},
                "platform": {"position": (50, 50, 10), "radius": 4},
                "target": {"position": (50, 50, 10)},
                "gains": {"delta_uav": 3.0, "delta_platform": [3.0, 3.0, 1e6]},
            }
        ],
    )


@pytest.fixture(scope="module")
def sideways_runs():
    sc = sideways_landing()
    return {
        "exact": uavland.simulate(sc, t_end=60.0, law=ExactGradientLaw()),
        "pushed": uavland.simulate(sc, t_end=60.0, law=PushedLaw(1e-3)),
    }


def test_exact_law_passes_the_invariant(sideways_runs):
    r = sideways_runs["exact"]
    assert r.status is uavland.Status.LANDED
    assert_lyapunov_never_rises(r.lyapunov, r.metrics.lyapunov_max_rise)


def test_invariants_fail_on_a_faulty_law(sideways_runs):
    r = sideways_runs["pushed"]
    L = r.lyapunov
    rise = r.metrics.lyapunov_max_rise
    # The fault is small (below 1e-8 L(0)) and the metric sees it (two-sided).
    assert 1e-9 * L[0] < rise < 1e-8 * L[0], rise / L[0]
    assert rise == pytest.approx(np.max(L - np.minimum.accumulate(L)), rel=0, abs=0)
    with pytest.raises(AssertionError, match="L rose"):
        assert_lyapunov_never_rises(L, rise)
    # Also step to step: one step alone rises by > 1e-10 L(0), above the bound.
    assert np.max(np.diff(L)) > 100 * LYAPUNOV_RISE * L[0]


def test_printed_law_with_weak_vertical_damping_fails_the_invariant(paper):
    gains = paper.gains.model_copy(update={"delta_platform": (1e3, 1e3, 100.0)})
    r = uavland.simulate(paper.with_updates(gains=gains), law="paper")
    rise = r.metrics.lyapunov_max_rise
    assert rise > 5e-12 * r.lyapunov[0], rise  # measured 1.0e-11 L(0)
    with pytest.raises(AssertionError, match="L rose"):
        assert_lyapunov_never_rises(r.lyapunov, rise)


def test_the_numpy_diagnostics_and_the_kernels_agree(sideways_runs):
    """evaluate_trajectory's two paths on the same states: the numpy loop (the reference, as a
    law without kernels gets) and the compiled kernels, which also give the commanded
    acceleration (uavland.model.control.accelerations's, to rounding)."""
    from uavland.analysis.metrics import evaluate_trajectory
    from uavland.model.control import accelerations

    r = sideways_runs["exact"]
    y, params, law = r.y[:: max(1, r.t.size // 8)], r.scenario.params, ExactGradientLaw()
    loop = evaluate_trajectory(y, params, law, compiled=False)
    kernels = evaluate_trajectory(y, params, law)
    scale = float(np.max(loop.lyapunov))
    np.testing.assert_allclose(
        sum(loop.breakdown.values()), loop.lyapunov, rtol=0, atol=1e-12 * scale
    )
    assert loop.breakdown.keys() == kernels.breakdown.keys()
    for key, part in loop.breakdown.items():
        np.testing.assert_allclose(kernels.breakdown[key], part, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(kernels.lyapunov, loop.lyapunov, rtol=0, atol=1e-12 * scale)
    assert loop.accel is None and kernels.accel is not None
    expected = np.stack([accelerations(x, params, law) for x in y])
    accel_scale = float(np.max(np.abs(expected)))
    np.testing.assert_allclose(kernels.accel, expected, rtol=0, atol=1e-12 * accel_scale)
