"""The law closing the loop on real vehicle dynamics: 6-DoF quadrotors and cars (plant: section).

References: the point-mass run of the same scenario (landing times within a stated margin),
the plants' own limits (a car's speed, its height), what a plant cannot follow (reported, never
hidden), and the named statuses of a plant that fails. The compiled quadrotor's equality with
RotorPy is tests/test_quadrotor_plant.py's.
"""

from __future__ import annotations

import copy
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import uavland
from uavland import Status
from uavland.scenario import builtins as scenarios
from uavland.solvers import plant_loop as pl

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper-realizable-quadrotor.yaml"
sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_touchdown import _drop  # noqa: E402

# docs/practice.md states it: the flown touchdowns come up to half again as late as the point
# masses' (the Crazyflie's aerodynamic drag, the car that cannot follow lateral commands)
MARGIN = 0.6


@pytest.fixture(scope="module")
def flown():
    return uavland.simulate(uavland.Scenario.from_file(EXAMPLE))


def test_the_example_lands_both_pairs_on_quadrotors_and_cars(flown):
    r = flown
    assert r.status is Status.LANDED, r.message
    s = r.scenario
    assert s.plant.uav.model == "quadrotor" and s.plant.platform.model == "car"
    assert all(p.touchdown_kind == "soft" for p in r.metrics.pairs)
    assert min(g for g in r.metrics.min_clearance.values() if g is not None) >= 0.5
    point = uavland.simulate(s.with_updates(plant={}))
    assert point.status is Status.LANDED, point.message
    for a, b in zip(r.metrics.pairs, point.metrics.pairs, strict=True):
        assert abs(a.touchdown_time - b.touchdown_time) <= MARGIN * b.touchdown_time
        assert a.touchdown_tilt <= s.landing.max_tilt


def test_a_car_platform_holds_its_height_and_its_limits_and_reports_what_it_cannot_follow(flown):
    r = flown
    car = r.scenario.plant.platform.car
    n = r.n
    assert np.all(r.platform_vel[:, :, 2] == 0.0)
    assert np.all(r.platform_pos[:, :, 2] == r.platform_pos[0, :, 2])
    speed = r.plant_rows[:, n:, 1]
    assert speed.max() <= car.max_speed * (1 + 1e-12)
    assert np.abs(r.plant_rows[:, n:, 0]).max() <= car.max_steer * (1 + 1e-12)
    report = r.sample_summary.plant_report
    # the law's platforms move in 3-D and sideways: a car follows neither
    assert np.all(report[n:, pl.C_T_VERTICAL] > 0)
    assert np.all(report[n:, pl.C_T_LATERAL] > 0)


def test_the_quadrotor_state_is_what_the_law_measures(flown):
    r = flown
    # recorded positions and velocities are one consistent trajectory: the velocity is the
    # derivative of the position to the sampling's second order
    k = slice(0, 2000)  # every sample recorded at the start (50 Hz)
    t = r.t[k]
    pos = r.uav_pos[k, 0]
    vel = r.uav_vel[k, 0]
    mid = (pos[2:] - pos[:-2]) / (t[2:] - t[:-2])[:, None]
    assert np.abs(mid - vel[1:-1]).max() <= 5e-3
    # the event search's quadratic stays within a millimetre of the 6-DoF path
    assert r.sample_summary.plant_report[: r.n, pl.Q_PATH_DEV].max() <= 1e-3
    tilt = r.plant_rows[:, : r.n, 0]
    assert 0 < tilt.max() <= math.radians(r.scenario.plant.uav.max_tilt) + 1e-9


def test_table_one_gains_on_a_quadrotor_end_at_once_with_a_named_status():
    s = scenarios.paper().with_updates(control={"rate": 50}, plant={"uav": {"model": "quadrotor"}})
    r = uavland.simulate(s)
    assert r.status is Status.UNSTABLE
    assert "delta*h" in r.message and r.t_final < 1.0
    assert np.all(np.isfinite(r.y))


def test_a_command_beyond_the_vehicle_saturates_and_stops():
    # a UAV 30 m from its deck pulled at 3 m/s^2 per metre: far beyond a Crazyflie's thrust
    s = _drop(uav_offset=(30.0, 0.0), height=20.0).with_updates(
        gains={"beta": 0.01, "gamma": 0.01, "delta_uav": 1.0, "delta_platform": 10.0},
        attraction={"uav_weight": 3.0},
        plant={"uav": {"model": "quadrotor", "max_saturation_time": 1.0}},
    )
    r = uavland.simulate(s)
    assert r.status is Status.PLANT_SATURATED, r.message
    assert "full thrust" in r.message and r.t_final < 10.0
    assert np.all(np.isfinite(r.y))


def test_a_quadrotor_that_flips_is_a_named_failure(monkeypatch):
    """A plant that fails (here a Crazyflie started upside down: its thrust points down and it
    tips past 90 deg at once) stops the run with PLANT_FAILED naming it, never a NaN."""
    from uavland.plants import quadrotor as quad

    level = quad.hover_state

    def upside_down(params, x, v=(0.0, 0.0, 0.0), yaw=0.0):
        s = level(params, x, v, yaw)
        s[quad.S_Q : quad.S_Q + 4] = (1.0, 0.0, 0.0, 0.0)  # 180 deg about x
        return s

    monkeypatch.setattr(quad, "hover_state", upside_down)
    r = uavland.simulate(_drop().with_updates(plant={"uav": {"model": "quadrotor"}}))
    assert r.status is Status.PLANT_FAILED, r.message
    assert "uav 0 (crazyflie) flipped" in r.message and r.t_final < 0.1
    assert np.all(np.isfinite(r.y))


def test_the_failure_names_the_quadrotor_that_flipped(monkeypatch):
    """Two pairs, only the second UAV started upside down: the failure names uav 1."""
    from uavland.plants import quadrotor as quad

    level = quad.hover_state

    def second_upside_down(params, x, v=(0.0, 0.0, 0.0), yaw=0.0):
        s = level(params, x, v, yaw)
        if x[0] > 55.0:  # the second pair's UAV
            s[quad.S_Q : quad.S_Q + 4] = (1.0, 0.0, 0.0, 0.0)
        return s

    monkeypatch.setattr(quad, "hover_state", second_upside_down)
    data = _drop().model_dump()
    second = copy.deepcopy(data["pairs"][0])
    for body in ("uav", "platform", "target"):
        x, y, z = second[body]["position"]
        second[body]["position"] = (x + 10.0, y, z)
    data["pairs"].append(second)
    data["plant"] = {"uav": {"model": "quadrotor"}}
    r = uavland.simulate(uavland.Scenario.model_validate(data))
    assert r.status is Status.PLANT_FAILED, r.message
    assert r.message.startswith("uav 1 (crazyflie) flipped"), r.message


def test_a_car_at_rest_starts_headed_for_its_target():
    # the target 20 m back along x and 20 m along y from the car: heading 135 deg
    data = _drop().model_dump()
    data["pairs"][0]["target"]["position"] = (30.0, 70.0, 5.0)
    data["plant"] = {"platform": {"model": "car"}}
    r = uavland.simulate(uavland.Scenario.model_validate(data), t_end=0.1)
    steer, speed, heading = r.plant_rows[0, r.n, :3]  # the car's row at t = 0
    assert (steer, speed) == (0.0, 0.0)
    assert heading == pytest.approx(math.radians(135.0), rel=1e-12)


def test_a_car_at_its_top_speed_is_not_over_the_speed_limit():
    """A Jackal car (top speed 2 m/s, the jackal preset's max_speed) driving to a target 40 m
    away cruises at exactly its top speed: at the limit, never over it."""
    data = _drop().model_dump()
    data["pairs"][0]["target"]["position"] = (90.0, 50.0, 5.0)
    data["plant"] = {"platform": {"model": "car"}}
    data["vehicles"] = {"platform": "jackal"}
    data["control"] = {"rate": 50, "saturate": True}
    s = uavland.Scenario.model_validate(data)
    limit = s.vehicles.platform.max_speed
    assert s.plant.platform.car.max_speed == limit
    r = uavland.simulate(s, t_end=20.0)
    speed = r.plant_rows[:, r.n, 1]
    assert np.count_nonzero(speed == limit) > 100  # cruising at the limit
    p = r.metrics.pairs[0]
    assert p.platform_peak_speed == pytest.approx(limit, rel=1e-12)
    assert p.platform_time_over_speed == 0.0 and r.metrics.envelope_ok


def test_a_quadrotor_lands_on_a_resting_deck():
    r = uavland.simulate(_drop().with_updates(plant={"uav": {"model": "quadrotor"}}))
    assert r.status is Status.LANDED, r.message
    p = r.metrics.pairs[0]
    assert p.touchdown_kind == "soft" and p.touchdown_offset < 0.05
    assert p.touchdown_tilt < 1.0  # deg: level at touchdown


def test_a_quadrotors_touchdown_tilt_is_its_attitude_at_touchdown():
    """A touchdown 0.3 m off the deck's centre (the UAV tilts to align): the tilt recorded
    with the touchdown is the quadrotor's at that instant, so within one sample's change of
    the tilt at the sample before it (the plant rows; 0 after it, once landed)."""
    s = _drop(uav_offset=(0.3, 0.0)).with_updates(plant={"uav": {"model": "quadrotor"}})
    r = uavland.simulate(s, max_points=100_000)
    assert r.status is Status.LANDED, r.message
    (p,) = r.metrics.pairs
    tilt = np.degrees(r.plant_rows[:, 0, 0])
    k = int(np.searchsorted(r.t, p.touchdown_time)) - 1
    assert r.t[k] <= p.touchdown_time < r.t[k + 1]
    change = abs(tilt[k] - tilt[k - 1])
    assert tilt[k] > 2 * change
    assert abs(p.touchdown_tilt - tilt[k]) <= change


def test_plants_need_a_sampled_controller_and_real_values():
    data = scenarios.single().model_dump()
    data["plant"] = {"uav": {"model": "quadrotor"}}
    with pytest.raises(ValueError, match="plant.uav.model: needs a sampled controller"):
        uavland.Scenario.model_validate(data)
    data["control"] = {"rate": 50}
    data["plant"] = {"uav": {"model": "quadrotor", "max_tilt": 95}}
    with pytest.raises(ValueError, match="plant.uav.max_tilt: must be below 90 deg"):
        uavland.Scenario.model_validate(data)
    data["plant"] = {"uav": {"model": "helicopter"}}
    with pytest.raises(ValueError, match="plant.uav.model"):
        uavland.Scenario.model_validate(data)


def test_a_saved_closed_loop_run_keeps_its_plant_rows(flown, tmp_path):
    back = uavland.Result.load(flown.save(tmp_path / "r.npz"))
    np.testing.assert_array_equal(back.plant_rows, flown.plant_rows)
    assert back.metrics.to_dict() == flown.metrics.to_dict()
