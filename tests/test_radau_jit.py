"""The compiled Radau back-end (``radau-jit``) against scipy's Radau, CVODE and the reference.

It is scipy's algorithm ported to numba, so it must take the same steps as scipy's stepper to
rounding, meet the regression bound of test_regression.py at every tolerance it is offered at
(rtol 1e-6 and 1e-8 here; 1e-8 for both laws also in test_backends.py), stop at the same
contact as CVODE, and report progress, t_eval samples and failures like the other back-ends.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import COLLIDE, grid_scenario

import uavland
from uavland.model.state import pack

REFERENCE = json.loads((Path(__file__).parent / "data" / "regression_table1.json").read_text())
GLOBAL_FACTOR = 10.0  # as tests/test_regression.py


def state(result, t):
    s = result.at(t)
    return pack(s.uav_pos, s.uav_vel, s.platform_pos, s.platform_vel)


def worst_error(result, law):
    """Largest |x - x_ref| / (rtol |x_ref| + atol) over the reference states."""
    worst = 0.0
    for entry in REFERENCE["laws"][law]["states"]:
        x_ref = np.asarray(entry["x"])
        scale = result.rtol * np.abs(x_ref) + result.atol
        worst = max(worst, float(np.max(np.abs(state(result, entry["t"]) - x_ref) / scale)))
    return worst


@pytest.mark.parametrize("rtol", [1e-6, 1e-8])
def test_meets_the_regression_bound_at_each_tolerance(paper, rtol):
    r = uavland.simulate(paper, solver="radau-jit", rtol=rtol, atol=rtol * 1e-2)
    assert r.stats.solver == "radau-jit"
    assert r.status.value == REFERENCE["laws"]["exact"]["status"]
    assert worst_error(r, "exact") <= GLOBAL_FACTOR
    got = [p.landing_time for p in r.metrics.pairs]
    # landing times move by (state error) / (approach speed): allow 1e-3 s at 1e-8, 0.1 s at 1e-6
    np.testing.assert_allclose(got, REFERENCE["laws"]["exact"]["landing_times"], atol=rtol * 1e5)


def test_takes_scipys_steps(paper):
    """The same algorithm as scipy's Radau: the same step count and cost to within a few steps
    (the LU solves differ by rounding), and the same states to a small part of the tolerance."""
    rtol, atol, t_end = 1e-8, 1e-10, 300.0
    ours = uavland.simulate(paper, t_end=t_end, solver="radau-jit")
    scipys = uavland.simulate(paper, t_end=t_end, solver="radau")
    assert abs(ours.stats.steps - scipys.stats.steps) <= max(3, 0.01 * scipys.stats.steps)
    assert abs(ours.stats.nfev - scipys.stats.nfev) <= 0.02 * scipys.stats.nfev
    for t in (1.0, 50.0, 150.0, t_end):
        a, b = state(ours, t), state(scipys, t)
        assert np.all(np.abs(a - b) <= 0.1 * (rtol * np.abs(b) + atol)), t


def test_agrees_with_cvode_on_table1(paper):
    """Both within the regression bound of the reference, so within twice it of each other."""
    ours = uavland.simulate(paper, solver="radau-jit")
    cvode = uavland.simulate(paper, solver="cvode")
    assert ours.status is cvode.status is uavland.Status.LANDED
    for entry in REFERENCE["laws"]["exact"]["states"]:
        a, b = state(ours, entry["t"]), state(cvode, entry["t"])
        assert np.all(np.abs(a - b) <= 2 * GLOBAL_FACTOR * (1e-8 * np.abs(b) + 1e-10))
    np.testing.assert_allclose(
        [p.landing_time for p in ours.metrics.pairs],
        [p.landing_time for p in cvode.metrics.pairs],
        atol=1e-3,
    )


def test_contact_time_matches_cvodes():
    sc = uavland.Scenario.from_yaml(COLLIDE)
    ours = uavland.simulate(sc, solver="radau-jit")
    cvode = uavland.simulate(sc, solver="cvode")
    assert ours.status is cvode.status is uavland.Status.COLLISION
    assert (ours.contact.body, ours.contact.other) == (cvode.contact.body, cvode.contact.other)
    # both locate the root of the gap on interpolants accurate to ~rtol |x| + atol: the gap
    # moves at 50 m/s, so 1e-6 m of interpolation error is 2e-8 s
    assert ours.contact_time == pytest.approx(cvode.contact_time, abs=1e-6)
    assert 0.0 < ours.contact.gap <= 1e-6  # just before the touch, never through it


def test_t_eval_and_progress(paper):
    times = np.array([0.0, 40.0, 410.0, 2200.0])
    seen = []
    r = uavland.simulate(paper, t_eval=times, solver="radau-jit", progress=seen.append)
    np.testing.assert_array_equal(r.t, times)
    assert len(seen) == r.stats.steps  # once per accepted step, in chunks of steps
    assert np.all(np.diff(seen) > 0) and seen[-1] == pytest.approx(2200.0)
    plain = uavland.simulate(paper, solver="radau-jit")
    assert plain.stats.steps == r.stats.steps  # chunking the loop does not change the steps
    np.testing.assert_allclose(r.y[1:], np.stack([state(plain, t) for t in times[1:]]), rtol=1e-12)


def test_relative_law_and_more_pairs_run():
    """The relative law (its own Jacobian rows) and n = 6 go through the same Schur solve."""
    sc = grid_scenario(6, True, seed=3)
    for law in ("relative", "exact"):
        ours = uavland.simulate(sc, t_end=20.0, law=law, solver="radau-jit")
        ref = uavland.simulate(sc, t_end=20.0, law=law, solver="radau")
        assert ours.status.ok and ours.stats.steps == pytest.approx(ref.stats.steps, abs=3)
        a, b = ours.y[-1], ref.y[-1]
        assert np.all(np.abs(a - b) <= 0.1 * (1e-8 * np.abs(b) + 1e-10))


def test_what_it_does_not_run_is_a_value_error(paper):
    with pytest.raises(ValueError, match="radau-jit.*interaction_radius"):
        uavland.simulate(paper, t_end=1.0, solver="radau-jit", interaction_radius=60.0)
    planar = uavland.Scenario.model_validate({**paper.model_dump(), "platform_motion": "planar"})
    with pytest.raises(ValueError, match="radau-jit.*planar"):
        uavland.simulate(planar, t_end=1.0, solver="radau-jit")


def test_a_non_finite_start_fails_without_looping(paper):
    """A non-finite RHS from the first call ends the compiled loop with no step taken."""
    from uavland.compiled import compiled_model
    from uavland.model.control import get_law
    from uavland.solvers import radau_loop as radau

    model = compiled_model(paper.params, get_law("exact"))
    x0 = paper.initial_state().copy()
    x0[0] = np.inf
    status, _, t_steps, *_ = radau.radau_run(
        radau.new_work(x0), *radau.radau_inputs(model), 10.0, 1e-8, 1e-10, 1000
    )
    assert status in (radau.FAILED, radau.NONFINITE)
    assert t_steps.size == 0


def test_a_non_finite_state_is_solver_failed(paper, monkeypatch):
    """The back-end turns a NONFINITE status into SOLVER_FAILED with its time."""
    from uavland.solvers import radau_loop as radau

    real = radau.radau_run

    def stops_non_finite(work, *args):
        status, t_stop, *steps = real(*((work, *args[:-1], 20)))
        return (radau.NONFINITE, t_stop, *steps)

    monkeypatch.setattr(radau, "radau_run", stops_non_finite)
    r = uavland.simulate(paper, t_end=10.0, solver="radau-jit")
    assert r.status is uavland.Status.SOLVER_FAILED
    assert r.message.startswith("non-finite state at t = ")
    assert r.stats.steps == 20 and np.all(np.isfinite(r.y))


def test_progress_is_reported_every_chunk_of_steps(paper, monkeypatch):
    """With progress the compiled loop hands back every PROGRESS_CHUNK steps, so progress is
    told while the run goes: step k's time comes from compiled call k // PROGRESS_CHUNK + 1."""
    from uavland.solvers import radau_loop as radau
    from uavland.solvers.radau_jit import PROGRESS_CHUNK

    calls = [0]
    real = radau.radau_run

    def counting(*args):
        calls[0] += 1
        return real(*args)

    monkeypatch.setattr(radau, "radau_run", counting)
    seen = []
    r = uavland.simulate(
        paper, t_end=300.0, solver="radau-jit", progress=lambda t: seen.append((t, calls[0]))
    )
    steps = r.stats.steps
    assert steps > 3 * PROGRESS_CHUNK and len(seen) == steps
    assert [c for _, c in seen] == [k // PROGRESS_CHUNK + 1 for k in range(steps)]
    assert [t for t, _ in seen] == r.t[1:].tolist()
