"""Events on every path: each wall, obstacles, UAV and platform pairs, under the compiled laws
(CVODE root function, ``contact_from_kernels``) and under a user-defined law (scipy Radau,
``find_contact`` and ``min_gap``); the CVODE drivers' (one call, step by step, Python or
compiled callbacks) event returns and failure branches; a contact with ``max_points``.

Every scenario has the gains of the avoided thing set to 1e-12 and a weak damping, so a body
launched at it reaches it in well under a second.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import one_pair, poison_compiled_rhs

import uavland
from uavland.model import clearances
from uavland.model.contact import find_contact, min_gap
from uavland.model.control import ExactGradientLaw

WALL_CASES = {
    "x = 0": ((6, 100, 60), (-60, 0, 0)),
    "y = 0": ((100, 6, 60), (0, -60, 0)),
    "z = 0": ((100, 100, 6), (0, 0, -60)),
    "x = max": ((194, 100, 60), (60, 0, 0)),
    "y = max": ((100, 194, 60), (0, 60, 0)),
    "z = max": ((100, 100, 114), (0, 0, 60)),
}


class UserLaw(ExactGradientLaw):
    """The exact law under another name: no compiled kernel, so it runs on scipy's Radau."""

    name = "user-exact"


LAWS = {"compiled": "exact", "user": UserLaw()}


def run(sc, law_key, **kw):
    return uavland.simulate(sc, t_end=kw.pop("t_end", 2.0), law=LAWS[law_key], **kw)


def pairs_scenario(platforms, velocities, **gains):
    """Two pairs, platform i at ``platforms[i]`` moving at ``velocities[i]`` and its target
    where it starts; each UAV on its landing point, moving with its platform."""
    return uavland.Scenario(
        name="platforms",
        workspace=(200, 200, 120),
        pairs=[
            {
                "uav": {
                    "position": np.add(platforms[i], (0, 0, 5)).tolist(),
                    "velocity": velocities[i],
                    "radius": 1,
                },
                "platform": {"position": platforms[i], "velocity": velocities[i], "radius": 4},
                "target": {"position": platforms[i]},
                "gains": {"delta_platform": 0.1, "delta_uav": 0.1, **gains},
            }
            for i in range(2)
        ],
    )


def check_contact(r, status, body, other, every_step=True):
    assert r.status is status, r.message
    assert (r.contact.body, r.contact.other) == (body, other)
    assert r.t[-1] == r.contact_time
    assert r.message == f"{body} touched {other} at t = {r.contact_time:.6g}"
    gap = min_gap(r.y[-1], r.scenario.params)
    assert abs(gap) <= 1e-6 and abs(r.contact.gap - gap) <= 1e-9
    assert np.all(np.isfinite(r.lyapunov))  # the stored state is just before the contact
    if every_step:  # no t_eval, no max_points: every accepted step is stored
        assert r.stats.steps == r.t.size - 1
    assert isinstance(r.stats.nfev, int) and r.stats.nfev >= r.stats.steps


@pytest.mark.parametrize("law_key", list(LAWS))
@pytest.mark.parametrize("wall", list(WALL_CASES))
def test_uav_strikes_each_wall(wall, law_key):
    pos, vel = WALL_CASES[wall]
    r = run(one_pair(pos, vel, beta=1e-12, delta_uav=0.1), law_key)
    check_contact(r, uavland.Status.OUT_OF_BOUNDS, "uav 0", f"wall {wall}")
    assert r.stats.solver == ("radau" if law_key == "user" else "cvode")


@pytest.mark.parametrize("law_key", list(LAWS))
def test_platform_strikes_a_wall(law_key):
    sc = pairs_scenario([(30, 100, 10), (150, 100, 10)], [(-60, 0, 0), (0, 0, 0)], gamma=1e-12)
    check_contact(run(sc, law_key), uavland.Status.OUT_OF_BOUNDS, "platform 0", "wall x = 0")


@pytest.mark.parametrize("law_key", list(LAWS))
def test_platform_platform_collision(law_key):
    sc = pairs_scenario([(60, 100, 10), (100, 100, 10)], [(50, 0, 0), (-50, 0, 0)], psi=1e-12)
    r = run(sc, law_key)
    check_contact(r, uavland.Status.COLLISION, "platform 0", "platform 1")
    assert r.contact.kind == "platform" and not r.contact.out_of_bounds


@pytest.mark.parametrize("law_key", list(LAWS))
def test_platform_obstacle_collision(law_key):
    sc = pairs_scenario([(60, 100, 10), (150, 100, 10)], [(60, 0, 0), (0, 0, 0)], varsigma=1e-12)
    sc = sc.with_updates(obstacles=[{"center": (90, 100, 10), "radius": 5}])
    r = run(sc, law_key)
    check_contact(r, uavland.Status.COLLISION, "platform 0", "obstacle 0")


@pytest.mark.parametrize("law_key", list(LAWS))
def test_uav_uav_collision(law_key):
    # platforms 20 m apart, UAVs on their landing points flying at each other
    sc = pairs_scenario([(90, 100, 10), (110, 100, 10)], [(0, 0, 0), (0, 0, 0)], zeta=1e-12)
    data = sc.model_dump()
    for i, vx in enumerate((40, -40)):
        data["pairs"][i]["uav"]["velocity"] = (vx, 0, 0)
    sc = uavland.Scenario.model_validate(data)
    r = run(sc, law_key)
    check_contact(r, uavland.Status.COLLISION, "uav 0", "uav 1")
    assert r.contact.kind == "uav"


@pytest.mark.parametrize("law_key", list(LAWS))
def test_second_uav_hits_the_first_obstacle(law_key):
    """Pair 1's UAV against obstacle 0: the indices of body and obstacle differ."""
    sc = pairs_scenario([(40, 60, 10), (150, 60, 10)], [(0, 0, 0), (0, 0, 0)])
    data = sc.model_dump()
    data["pairs"][1]["uav"].update(position=(150, 100, 60), velocity=(0, 0, -50))
    data["pairs"][1]["gains"].update(alpha=1e-12)
    data["obstacles"] = [{"center": (150, 100, 40), "radius": 5}]
    seen = []
    r = run(uavland.Scenario.model_validate(data), law_key, progress=seen.append)
    check_contact(r, uavland.Status.COLLISION, "uav 1", "obstacle 0")
    assert r.contact.kind == "obstacle"
    assert len(seen) == r.stats.steps and all(isinstance(t, float) for t in seen)
    assert seen[-1] == r.contact_time


def test_find_contact_names_the_smallest_gap():
    sc = one_pair((100, 100, 60), (0, 0, 0), obstacles=[{"center": (100, 100, 57), "radius": 1}])
    x = sc.initial_state()
    gaps = clearances(x, sc.params)
    contact = find_contact(x, sc.params)
    # UAV at z = 60, radius 1: obstacle gap 3 - 2 = 1 m; next, the platform's floor gap, 6 m
    assert (contact.kind, contact.body, contact.other) == ("obstacle", "uav 0", "obstacle 0")
    assert contact.gap == pytest.approx(1.0, rel=1e-12) == float(gaps.uav_obstacle.min())
    assert min_gap(x, sc.params) == contact.gap
    assert not contact.out_of_bounds


def test_both_contact_finders_name_a_uav_at_another_pairs_platform():
    """UAV 0 2 m beside platform 1 (its own is 40 m away): the numpy and the compiled finder
    both name kind "platform", body "uav 0", other "platform 1", with that clearance."""
    from uavland.compiled import compiled_model
    from uavland.model.contact import contact_from_kernels
    from uavland.model.control import get_law

    sc = pairs_scenario([(60, 100, 10), (100, 100, 10)], [(0, 0, 0), (0, 0, 0)])
    data = sc.model_dump()
    data["pairs"][0]["uav"]["position"] = (100, 107, 10)
    sc = uavland.Scenario.model_validate(data)
    x = sc.initial_state()
    gap = float(clearances(x, sc.params).uav_platform[0, 1])
    assert 0.0 < gap == min_gap(x, sc.params)
    model = compiled_model(sc.params, get_law("exact"))
    for contact in (find_contact(x, sc.params), contact_from_kernels(model, x)):
        assert (contact.kind, contact.body, contact.other) == ("platform", "uav 0", "platform 1")
        assert contact.gap == pytest.approx(gap, rel=1e-12)
        assert contact.describe() == "uav 0 touched platform 1" and not contact.out_of_bounds
    # UAV 0 2 m beside its own platform instead (at its centre's height): "own_platform"
    data["pairs"][0]["uav"]["position"] = (60, 107, 10)
    x = uavland.Scenario.model_validate(data).initial_state()
    own = float(clearances(x, sc.params).uav_own_platform[0])
    assert 0.0 < own == min_gap(x, sc.params)
    for contact in (find_contact(x, sc.params), contact_from_kernels(model, x)):
        assert (contact.kind, contact.other) == ("own_platform", "platform 0")
        assert contact.describe() == "uav 0 struck its own platform from the side"


COLLIDE = one_pair(
    (100, 100, 75),
    (0, 0, -50),
    obstacles=[{"center": (100, 100, 60), "radius": 10}],
    alpha=1e-12,
    delta_uav=0.1,
)


@pytest.fixture(scope="module")
def one_call():
    return uavland.simulate(COLLIDE, t_end=10.0)


def test_step_by_step_cvode_stops_at_the_same_contact(one_call):
    seen = []
    r = uavland.simulate(COLLIDE, t_end=10.0, progress=seen.append)
    check_contact(r, uavland.Status.COLLISION, "uav 0", "obstacle 0")
    assert r.contact_time == pytest.approx(one_call.contact_time, rel=0, abs=1e-9)
    assert seen[-1] == pytest.approx(r.contact_time, abs=1e-6)


@pytest.mark.parametrize("solver", ["cvode", "radau"])
def test_contact_with_max_points(one_call, solver):
    r = uavland.simulate(COLLIDE, t_end=10.0, max_points=4, solver=solver)
    check_contact(r, uavland.Status.COLLISION, "uav 0", "obstacle 0", every_step=False)
    assert r.t.size <= 5 and r.t[0] == 0.0
    assert r.contact_time == pytest.approx(one_call.contact_time, rel=0, abs=1e-6)


def test_no_contact_when_the_gain_is_real():
    sc = one_pair((100, 100, 75), (0, 0, -5), obstacles=[{"center": (100, 100, 60), "radius": 10}])
    for law_key in LAWS:
        r = run(sc, law_key, t_end=2.0)
        assert r.contact is None and r.contact_time is None and r.status.ok, r.message


@pytest.mark.parametrize("driver", ["one call", "step by step"])
def test_cvode_failure_is_solver_failed(paper, monkeypatch, driver):
    """A RHS that turns NaN mid-run: CVODE fails, on the one-call driver (scikit-sundae's
    solve) and the step-by-step one (progress), as SOLVER_FAILED at the last step it took."""
    poison_compiled_rhs(monkeypatch)
    seen = []
    progress = seen.append if driver == "step by step" else None
    r = uavland.simulate(paper, t_end=100.0, solver="cvode", progress=progress)
    assert r.status is uavland.Status.SOLVER_FAILED
    assert r.t.size > 2 and 0.0 < r.t[-1] < 100.0
    assert r.message.startswith(f"solver failed at t = {r.t[-1]:.6g}: "), r.message
    assert np.all(np.isfinite(r.y)) and r.contact is None


def test_cvode_failure_before_the_first_t_eval_time_is_solver_failed(paper):
    """A step-by-step run that fails before its first t_eval time (none at t = 0) ends
    SOLVER_FAILED with its last good state as the stop time's sample."""
    r = uavland.simulate(paper, t_end=10.0, rtol=1e-17, atol=1e-19, t_eval=[5.0, 10.0])
    assert r.status is uavland.Status.SOLVER_FAILED
    assert r.t.size == 1 and 0.0 <= r.t[0] < 5.0 and np.all(np.isfinite(r.y))


@pytest.mark.parametrize("solver", ["radau", "bdf", "lsoda"])
def test_a_scipy_stepper_that_fails_keeps_its_t_eval_samples_and_its_last_good_state(solver):
    """A user law that turns NaN below z = 70 (at about 0.5 s), t_eval times on both sides:
    the scipy steppers (Radau and BDF fail, LSODA steps to a non-finite state) keep the times
    reached and end with the last good state at the stop time, SOLVER_FAILED."""

    class Broken(ExactGradientLaw):
        name = "broken-t-eval"

        def force(self, x, params):
            f = super().force(x, params)
            return f * np.nan if x[2] < 70.0 else f

    sc = one_pair((100, 100, 75), (0, 0, -10))
    r = uavland.simulate(sc, t_end=5.0, law=Broken(), solver=solver, t_eval=[0.1, 0.2, 0.3, 4.0])
    assert r.status is uavland.Status.SOLVER_FAILED, r.message
    np.testing.assert_array_equal(r.t[:3], [0.1, 0.2, 0.3])
    assert r.t.size == 4 and 0.3 < r.t[3] < 4.0
    stop = float(r.message.split("at t = ")[1].split(":")[0])
    assert r.t[3] <= stop  # the last good state is that of the failed step's start
    assert np.all(np.isfinite(r.y)) and r.y[3, 2] >= 70.0 - 1e-9


def test_one_call_run_cuts_before_a_non_finite_state():
    """The one-call drivers' run dict: a non-finite row ends the run before it, as DIVERGED
    with its time, and no contact (the touch flag dropped); a failure keeps the samples."""
    from uavland.solvers.base import Outcome
    from uavland.solvers.cvode import _one_call_run

    t = np.array([0.0, 0.5, 1.25, 2.0])
    y = np.arange(12.0).reshape(4, 3)
    y[2, 1] = np.nan
    run = _one_call_run(t, y, "", True)
    assert run["outcome"] is Outcome.DIVERGED and run["hit"] is False
    assert run["message"] == "non-finite state at t = 1.25"
    np.testing.assert_array_equal(run["t"], t[:2])
    np.testing.assert_array_equal(run["steps_y"], y[:2])
    assert run["steps"] == 1
    y[2, 1] = 7.0
    run = _one_call_run(t, y, "too much work", False)
    assert run["outcome"] is Outcome.SOLVER_FAILED and run["steps"] == 3
    assert run["message"] == "solver failed at t = 2: too much work"


def test_python_callbacks_stop_at_the_compiled_runs_contact():
    """scikit-sundae's one-call solve (Python callbacks) finds the root the compiled
    callbacks find: the same contact, at the same time (the same CVODE on the same kernels)."""
    from uavland.compiled import compiled_model
    from uavland.model.control import get_law
    from uavland.solvers.cvode import integrate_cvode

    model = compiled_model(COLLIDE.params, get_law("exact"))
    x0 = COLLIDE.initial_state()
    python, compiled = (integrate_cvode(x0, model, 10.0, compiled=c) for c in (False, True))
    assert python.contact is not None and compiled.contact is not None
    assert python.contact.describe() == compiled.contact.describe() == "uav 0 touched obstacle 0"
    assert python.contact_time == pytest.approx(compiled.contact_time, rel=0, abs=1e-9)
    assert 0.0 < python.contact_time < 10.0 and python.t[-1] == python.contact_time


def test_user_law_that_returns_nan_is_solver_failed():
    class Broken(ExactGradientLaw):
        name = "broken"

        def force(self, x, params):
            f = super().force(x, params)
            return f * np.nan if x[2] < 70.0 else f  # NaN once UAV 0 is below z = 70

    sc = one_pair((100, 100, 75), (0, 0, -10))
    r = uavland.simulate(sc, t_end=5.0, law=Broken())
    assert r.status is uavland.Status.SOLVER_FAILED, r.message
    assert r.message.startswith(("solver failed at t = ", "non-finite state at t = "))
    assert np.all(np.isfinite(r.y))
