"""The sampled-data loop: exact propagation and contacts, convergence, outcomes, disturbances;
the step-wise Controller."""

from __future__ import annotations

import dataclasses
from decimal import Decimal, getcontext

import numpy as np
import pytest
import yaml
from conftest import grid_scenario, one_pair, perturbed_state
from scipy.optimize import brentq

import uavland
from uavland import cli
from uavland.analysis.feasibility import time_over
from uavland.model import control as law_module
from uavland.model.state import unpack
from uavland.solvers.sampled import SAMPLED_MAX_POINTS, recorded_rows
from uavland.solvers.sampled_loop import propagate


def _soft(paper, **sections):
    """Table I with a platform damping a 50-400 Hz controller can realise (10 1/s)."""
    data = paper.model_dump()
    data["gains"]["delta_platform"] = [10.0, 10.0, 10.0]
    for key, value in sections.items():
        data[key] = value
    return uavland.Scenario.model_validate(data)


@pytest.fixture(scope="module")
def soft(paper):
    return _soft(paper)


# -- Controller ---------------------------------------------------------------------------------
def test_controller_command_is_the_law_of_simulate(paper):
    ctrl = uavland.Controller(paper)
    x = perturbed_state(paper)
    s = unpack(x)
    cmd = ctrl.command(s.uav_pos, s.uav_vel, s.platform_pos, s.platform_vel)
    reference = law_module.accelerations(x, paper.params, law_module.get_law("exact"))  # numpy
    n = paper.n
    scale = np.max(np.abs(reference))
    np.testing.assert_allclose(cmd.uav_acc, reference[:n], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(cmd.platform_acc, reference[n:], rtol=0, atol=1e-12 * scale)
    assert ctrl.lyapunov(*s) == pytest.approx(uavland.model.lyapunov(x, paper.params), rel=1e-12)


def test_controller_matches_the_first_sampled_command(soft):
    r = uavland.simulate(soft, t_end=1.0, rate=50)
    s = unpack(soft.initial_state())
    cmd = uavland.Controller(soft).command(*s)
    np.testing.assert_array_equal(r.accel[0], np.concatenate([cmd.uav_acc, cmd.platform_acc]))


def test_controller_saturates_and_checks_shapes(paper):
    data = paper.model_dump()
    data["vehicles"] = {"uav": "crazyflie"}
    limited = uavland.Scenario.model_validate(data)
    s = unpack(limited.initial_state())
    cmd = uavland.Controller(limited, saturate=True).command(*s)
    assert np.all(np.linalg.norm(cmd.uav_acc, axis=1) <= 9.32 * (1 + 1e-12))
    with pytest.raises(ValueError, match="uav_pos: expected shape"):
        uavland.Controller(paper).command(np.zeros((3, 3)), *s[1:])
    with pytest.raises(ValueError, match="saturate"):
        uavland.Controller(paper, saturate=True)


# -- exact propagation and contacts between samples ------------------------------------------
def test_propagate_is_the_exact_solution_with_damping():
    rng = np.random.default_rng(3)
    n = 2
    x = rng.normal(size=12 * n)
    b = rng.normal(size=(2 * n, 3))
    kd = np.array([0.0, 0.7, 1e-4, 30.0])  # 1e-4: the series branch of phi1, phi2
    out = np.empty_like(x)
    t = 0.37
    propagate(x, n, b, kd, t, out)
    blocks = x.reshape(n, 4, 3)
    got = out.reshape(n, 4, 3)
    getcontext().prec = 50  # the closed form cancels for small kd t: evaluate it in decimal

    def exact(p0, v0, b, k):
        p0, v0, b, k, tt = (Decimal(float(q)) for q in (p0, v0, b, k, t))
        if k == 0:
            return float(p0 + v0 * tt + b * tt * tt / 2), float(v0 + b * tt)
        e = (-k * tt).exp()
        v = v0 * e + b * (1 - e) / k
        p = p0 + v0 * (1 - e) / k + b / k * (tt - (1 - e) / k)
        return float(p), float(v)

    for body in range(2 * n):
        i, slot = (body, 0) if body < n else (body - n, 2)
        for a in range(3):
            p, v = exact(blocks[i, slot, a], blocks[i, slot + 1, a], b[body, a], kd[body])
            assert got[i, slot, a] == pytest.approx(p, rel=1e-14, abs=1e-14)
            assert got[i, slot + 1, a] == pytest.approx(v, rel=1e-14, abs=1e-14)


def _graze(drag: float):
    """A UAV at 40 m/s whose path crosses a 2 m obstacle between two samples of a 2 Hz loop."""
    s = one_pair(
        (36, 30, 20),
        (40, 0, 0),
        obstacles=[{"center": (48, 30, 20), "radius": 2}],
        alpha=1e-3,  # weak avoidance gains: the UAV flies straight into the obstacle
        beta=1e-3,
        gamma=1e-3,
        varsigma=1e-3,
        delta_uav=0.1,
        delta_platform=0.5,
    )
    data = s.model_dump()
    data["control"] = {"rate": 2.0}
    data["disturbances"] = {"wind": {"drag": drag}}
    return uavland.Scenario.model_validate(data)


@pytest.mark.parametrize("drag", [0.0, 0.5])
def test_contact_between_two_samples_is_found_exactly(drag):
    s = _graze(drag)
    r = uavland.simulate(s, t_end=5.0)
    assert r.status is uavland.Status.COLLISION
    assert r.contact.other == "obstacle 0" and r.contact.body == "uav 0"
    # independently: the first interval holds a0 = the law at x0 (UAV 0)
    st = unpack(s.initial_state())
    a0 = uavland.Controller(s).command(*st).uav_acc[0]
    p0, v0, c = st.uav_pos[0], st.uav_vel[0], np.array([48.0, 30, 20])

    def gap(t):
        if drag == 0:
            p = p0 + v0 * t + 0.5 * a0 * t**2
        else:
            e = np.exp(-drag * t)
            p = p0 + v0 * (1 - e) / drag + a0 / drag * (t - (1 - e) / drag)
        return np.linalg.norm(p - c) - 3.0

    grid = np.linspace(0, 0.5, 2001)
    first = np.flatnonzero([gap(t) <= 0 for t in grid])[0]
    expected = brentq(gap, grid[first - 1], grid[first], xtol=1e-14)
    assert gap(0.5) > 0  # both samples are clear: only between-sample detection sees it
    assert r.contact_time == pytest.approx(expected, abs=1e-9)
    assert 0 < r.contact_time < 0.5
    assert np.all(np.isfinite(r.y)) and r.contact.gap > -1e-9


# -- convergence, outcomes ------------------------------------------------------------------------
def test_sampled_run_converges_to_the_continuous_one_first_order(soft):
    t_end = 20.0
    ref = uavland.simulate(soft, t_end=t_end, rtol=1e-11, atol=1e-12).y[-1]
    rates = [50.0, 100.0, 200.0, 400.0]
    errors = [
        np.max(np.abs(uavland.simulate(soft, t_end=t_end, rate=f).y[-1] - ref)) for f in rates
    ]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.diff(errors) < 0)
    assert np.all((orders > 0.85) & (orders < 1.15)), orders  # a zero-order hold: O(h)


def test_paper_gains_at_50_hz_say_why_they_fail(paper):
    r = uavland.simulate(paper, rate=50)
    assert r.status is uavland.Status.UNSTABLE
    assert r.message.startswith("delta_platform[z] = 1e+06 at 50 Hz: delta*h = 2e+04 > 2")
    assert np.all(np.isfinite(r.y)) and r.t_final < 1.0


def test_long_sampled_run_lands_and_reports_l_rise(soft):
    r = uavland.simulate(soft, rate=100)  # 220,000 samples; a plain call records 10,000 rows
    assert r.t.size <= SAMPLED_MAX_POINTS and r.status is uavland.Status.LANDED
    np.testing.assert_array_equal(r.t[:5000], np.arange(5000) * (1 / 100))  # sample by sample
    assert "L is not monotone" in r.message  # ZOH breaks dL/dt <= 0 near t = 0
    assert r.stats.solver == "sampled-zoh 100 Hz" and r.stats.steps == 220_000


def test_saturation_and_delay(paper):
    s = _soft(paper, vehicles={"uav": "px4-1kg", "platform": "jackal"})
    r = uavland.simulate(s, t_end=10.0, rate=50, saturate=True, delay=0.04)
    assert np.all(r.accel[:2] == 0)  # the first command arrives two samples late
    n = s.n
    acc = np.linalg.norm(r.accel, axis=-1)
    assert acc[:, :n].max() <= 9.81 * (1 + 1e-12) and acc[:, n:].max() <= 2.5 * (1 + 1e-12)
    assert r.metrics.pairs[0].uav_time_over_accel == 0.0


# -- disturbances -----------------------------------------------------------------------------
def _disturbed(soft, seed):
    data = soft.model_dump()
    data["control"] = {"rate": 50.0, "dropout": 0.1, "delay": 0.02}
    data["disturbances"] = {
        "seed": seed,
        "sensor_noise": {"uav": {"position": 0.05, "velocity": 0.02}},
        "wind": {"mean": [1.0, 0.0, 0.0], "drag": 0.2, "gust_std": 0.5, "gust_time": 2.0},
        "mismatch": {"uav_mass_ratio": 1.1, "platform_damping": 0.1},
    }
    return uavland.Scenario.model_validate(data)


def test_disturbances_are_reproducible_per_seed(soft):
    a = uavland.simulate(_disturbed(soft, 7), t_end=30.0)
    b = uavland.simulate(_disturbed(soft, 7), t_end=30.0)
    c = uavland.simulate(_disturbed(soft, 7), t_end=30.0, seed=8)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.accel, b.accel)
    assert not np.array_equal(a.y, c.y)
    assert c.scenario.disturbances.seed == 8
    undisturbed = uavland.simulate(soft, t_end=30.0, rate=50)
    assert np.max(np.abs(a.y[-1] - undisturbed.y[-1])) > 1e-3


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"control": {"rate": -5}}, "control.rate"),
        ({"control": {"rate": 50, "dropout": 1.0}}, "control.dropout"),
        ({"control": {"rate": 50, "delay": -0.01}}, "control.delay"),
        ({"control": {"rate": 50, "saturate": True}}, "control.saturate"),
        ({"control": {"dropout": 0.1}}, "control.dropout"),
        ({"control": {"rate": 50}, "disturbances": {"sensor_noise": {"uav": {"position": -1}}}},
         "disturbances.sensor_noise.uav.position"),
        ({"disturbances": {"wind": {"drag": 0.3}}}, "disturbances"),
    ],
)  # fmt: skip
def test_bad_control_values_are_one_line_exit_2(paper, change, field, tmp_path, capsys):
    data = paper.model_dump(mode="json")
    data.update(change)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    assert cli.main(["scenario", "validate", str(path)]) == cli.EXIT_INPUT
    err = capsys.readouterr()
    text = (err.err + err.out).strip()
    assert field in text


def test_bad_simulate_keywords_name_the_field(soft):
    with pytest.raises(ValueError, match="^control.rate"):
        uavland.simulate(soft, rate=-1)
    with pytest.raises(ValueError, match="^control.dropout"):
        uavland.simulate(soft, rate=50, dropout=1.5)
    with pytest.raises(ValueError, match="^control.delay"):
        uavland.simulate(soft, rate=50, delay=-0.001)


def test_max_points_keeps_every_mth_sample_of_the_same_run(soft):
    full = uavland.simulate(soft, t_end=10.0, rate=100)
    thin = uavland.simulate(soft, t_end=10.0, rate=100, max_points=101)
    assert thin.t.size <= 102 and thin.t[-1] == full.t[-1] == 10.0
    rows = np.searchsorted(full.t, thin.t)
    np.testing.assert_array_equal(full.t[rows], thin.t)
    np.testing.assert_array_equal(full.y[rows], thin.y)
    np.testing.assert_array_equal(full.accel[rows[:-1]], thin.accel[:-1])
    # which rows: the first head samples one by one, then every stride-th to the end
    head, stride = recorded_rows(1000, 101)
    assert head == 50 and stride > 1
    kept = np.concatenate([np.arange(head), np.arange(head, 1000, stride)])
    np.testing.assert_array_equal(rows[:-1], kept)


def test_lyapunov_rate_of_a_sampled_run_is_the_true_right_derivative(soft, tmp_path):
    """dL/dt at t_k+ (held command, drag, mass mismatch) against a one-sided difference of L
    along the exact propagation; and a saved run gives back the same state at any time."""
    data = soft.model_dump()
    data["control"] = {"rate": 20.0}
    data["disturbances"] = {
        "wind": {"mean": [2.0, -1.0, 0.0], "drag": 0.3},
        "mismatch": {"uav_mass_ratio": 1.3, "platform_damping": 0.2},
    }
    s = uavland.Scenario.model_validate(data)
    r = uavland.simulate(s, t_end=5.0)
    n = s.n
    inv_ratio = np.concatenate([np.full(n, 1 / 1.3), np.ones(n)])[:, None]
    kd = np.concatenate([np.full(n, 0.3), np.full(n, 0.2)])
    wind = np.zeros((2 * n, 3))
    wind[:n] = 0.3 * np.array([2.0, -1.0, 0.0])
    ctrl = uavland.Controller(s)
    for k in (1, 7, 50):  # (at k = 0 every body is at rest: dL/dt = 0 trivially)
        x = r.y[k]
        forcing = r.accel[k] * inv_ratio + wind
        dt = 1e-5
        L = [ctrl.lyapunov(*unpack(x))]
        for step in (dt, 2 * dt):
            ahead = np.empty_like(x)
            propagate(x, n, forcing, kd, step, ahead)
            L.append(ctrl.lyapunov(*unpack(ahead)))
        fd = (-3 * L[0] + 4 * L[1] - L[2]) / (2 * dt)  # one-sided, second order
        rounding = 1e-12 * L[0] / dt  # of the difference quotient
        assert r.lyapunov_rate[k] == pytest.approx(fd, rel=1e-5, abs=rounding)
    assert not np.allclose(r.lyapunov_rate, r.dissipation)  # the ZOH breaks the identity
    back = uavland.Result.load(r.save(tmp_path / "r.npz"))
    for t in (0.01, 1.234, 4.9):
        np.testing.assert_array_equal(back.state_at(t), r.state_at(t))


# -- what is recorded does not change the metrics ---------------------------------------------
def _limited(soft):
    """Table I (soft platform damping) with vehicle limits it exceeds, to t = 200 s at 50 Hz:
    landings, touchdowns, time over limits and a rising L in 10,000 samples."""
    data = soft.model_dump()
    data["vehicles"] = {"uav": "px4-1kg", "platform": "jackal"}
    data["control"] = {"rate": 50.0, "saturate": True}
    return uavland.Scenario.model_validate(data)


def test_thinned_run_has_the_metrics_of_the_fully_recorded_one(soft, tmp_path):
    s = _limited(soft)
    full = uavland.simulate(s, t_end=200.0, max_points=10**6)
    thin = uavland.simulate(s, t_end=200.0, max_points=300)
    assert full.t.size == 10_001 and thin.t.size <= 300
    assert full.status is thin.status is uavland.Status.ENVELOPE_EXCEEDED
    assert full.message == thin.message and "vehicle limits exceeded" in full.message
    assert thin.metrics.to_dict() == full.metrics.to_dict()
    m = full.metrics
    assert m.all_landed and all(p.touchdown_time for p in m.pairs)
    assert m.pairs[0].platform_time_over_speed > 0
    back = uavland.Result.load(thin.save(tmp_path / "thin.npz"))
    assert back.metrics.to_dict() == thin.metrics.to_dict()
    # the tracked metrics against the same ones computed from every recorded row (no drag:
    # the rows' Hermite interpolant is the exact solution, to rounding)
    rows = dataclasses.replace(full, sample_summary=None, _metrics=None).metrics
    tracked, recomputed = m.to_dict(), rows.to_dict()
    assert tracked["lyapunov_max_rise"] == pytest.approx(recomputed["lyapunov_max_rise"], rel=1e-12)
    for key in ("all_landed", "envelope_ok", "envelope_violations"):
        assert tracked[key] == recomputed[key]
    assert tracked["min_clearance"] == pytest.approx(recomputed["min_clearance"], rel=1e-12)
    for mine, theirs in zip(tracked["pairs"], recomputed["pairs"], strict=True):
        unset = {k for k, v in mine.items() if v is None}  # touchdown mode's, in a hover run
        assert unset == {k for k, v in theirs.items() if v is None}
        mine = {k: v for k, v in mine.items() if k not in unset}
        theirs = {k: v for k, v in theirs.items() if k not in unset}
        assert mine == pytest.approx(theirs, rel=1e-9, abs=1e-9)


# -- the tracked landing and touchdown at the first samples ----------------------------------
def _resting(height, velocity):
    """One pair at 50 Hz: the platform (radius 4) resting on its target at (50, 50, 10), the
    UAV (radius 1) ``height`` m above its landing point moving at ``velocity``; no drag, so
    over a sample interval the relative motion is the quadratic of the held commands."""
    return uavland.Scenario(
        name="resting",
        workspace=(100, 100, 60),
        pairs=[
            {
                "uav": {"position": (50, 50, 15 + height), "velocity": velocity, "radius": 1},
                "platform": {"position": (50, 50, 10), "radius": 4},
                "target": {"position": (50, 50, 10)},
            }
        ],
        gains={"delta_platform": [10.0, 10.0, 10.0]},
        control={"rate": 50},
    )


def _relative_motion(r):
    """(p(t), v(t)) of UAV 0 relative to platform 0 over the first sample interval: the
    initial state under the commands applied from t = 0 (r.accel[0])."""
    s = unpack(r.y[0])
    p0, w0 = s.uav_pos[0] - s.platform_pos[0], s.uav_vel[0] - s.platform_vel[0]
    a = r.accel[0, 0] - r.accel[0, 1]
    return lambda t: p0 + w0 * t + 0.5 * a * t * t, lambda t: w0 + a * t


def test_tracked_touchdown_at_the_start_and_landing_in_the_first_interval():
    """At its landing point moving at 0.06 m/s (over speed_tol 0.05): touched down at t = 0 at
    that speed; landed once the relative speed falls to speed_tol, inside [0, h]."""
    r = uavland.simulate(_resting(0.0, (0.06, 0.0, 0.0)), t_end=0.1)
    crit = r.landing
    p = r.metrics.pairs[0]
    assert p.touchdown_time == r.t[0] == 0.0
    assert p.touchdown_speed == pytest.approx(0.06, rel=1e-12) and p.hard_landing is False
    _, vel = _relative_motion(r)
    t_land = brentq(lambda t: np.linalg.norm(vel(t)) - crit.speed_tol, 0.0, 1 / 50, xtol=1e-14)
    assert p.landed and p.landing_time == pytest.approx(t_land, rel=0, abs=1e-8)
    assert 0 < p.landing_time < 1 / 50


def test_tracked_touchdown_inside_the_first_interval_is_refined_there():
    """0.11 m above (gap 0.11 > position_tol 0.1), descending at 1 m/s: the gap meets the
    tolerance inside the first interval, located on the exact relative motion."""
    r = uavland.simulate(_resting(0.11, (0.0, 0.0, -1.0)), t_end=0.1)
    pos, vel = _relative_motion(r)
    reach, tol = 5.0, r.landing.position_tol
    t_touch = brentq(lambda t: np.linalg.norm(pos(t)) - reach - tol, 0.0, 1 / 50, xtol=1e-14)
    assert 0 < t_touch < 1 / 50
    p = r.metrics.pairs[0]
    assert p.touchdown_time == pytest.approx(t_touch, rel=0, abs=1e-8)
    assert p.touchdown_speed == pytest.approx(np.linalg.norm(vel(t_touch)), rel=1e-6)


def test_without_saturate_the_commands_pass_over_the_vehicle_limits(soft):
    """saturate: false (the default) sends the law's command unclipped, whatever the
    vehicles' max_accel; the envelope reports the excess."""
    data = soft.model_dump()
    data["vehicles"] = {"uav": "px4-1kg", "platform": "jackal"}
    s = uavland.Scenario.model_validate(data)
    r = uavland.simulate(s, t_end=0.1, rate=50)
    cmd = uavland.Controller(s).command(*unpack(s.initial_state()))
    np.testing.assert_array_equal(r.accel[0], np.concatenate([cmd.uav_acc, cmd.platform_acc]))
    n, limits = s.n, s.vehicles
    acc = np.linalg.norm(r.accel[0], axis=-1)
    assert acc[:n].min() > limits.uav.max_accel and acc[n:].min() > limits.platform.max_accel
    assert r.status is uavland.Status.ENVELOPE_EXCEEDED
    # the time over each limit, every sample recorded here: speeds linear between samples,
    # commands held over each interval (feasibility.time_over on the rows)
    speed = {"uav": np.linalg.norm(r.uav_vel, axis=-1)}
    speed["platform"] = np.linalg.norm(r.platform_vel, axis=-1)
    accel = {"uav": np.linalg.norm(r.accel[:, :n], axis=-1)}
    accel["platform"] = np.linalg.norm(r.accel[:, n:], axis=-1)
    for body in ("uav", "platform"):
        limit = getattr(limits, body)
        over_speed = time_over(r.t, speed[body], limit.max_speed)
        over_accel = time_over(r.t, accel[body], limit.max_accel, hold=True)
        assert over_speed.min() > 0 and over_accel.min() > 0
        for i, p in enumerate(r.metrics.pairs):
            assert getattr(p, f"{body}_time_over_speed") == pytest.approx(over_speed[i], rel=1e-9)
            assert getattr(p, f"{body}_time_over_accel") == pytest.approx(over_accel[i], rel=1e-9)


# -- a delay that is not a whole number of samples --------------------------------------------
def test_fractional_delay_uses_the_state_measured_delay_earlier(soft):
    h, delay = 1 / 50, 0.03  # 1.5 samples
    r = uavland.simulate(soft, t_end=2.0, rate=50, delay=delay)
    assert r.scenario.control.delay_samples == 1
    assert r.scenario.control.delay_fraction == pytest.approx(0.5)
    assert np.all(r.accel[:2] == 0)  # t_k - delay < 0: nothing measured yet
    ctrl = uavland.Controller(soft)
    for k in (2, 3, 17, 60):
        # the state at t_k - delay from the rows (their interpolant is exact without drag)
        cmd = ctrl.command(*unpack(r.state_at(k * h - delay)))
        expected = np.concatenate([cmd.uav_acc, cmd.platform_acc])
        scale = np.max(np.abs(expected))
        np.testing.assert_allclose(r.accel[k], expected, rtol=0, atol=1e-9 * scale)
    # a delay a hair under one sample tends to the one-sample delay (the state a hair after
    # t_{k-1}; a hair over it would lose the first measurement, at t = 0, instead)
    one = uavland.simulate(soft, t_end=2.0, rate=50, delay=h)
    hair = uavland.simulate(soft, t_end=2.0, rate=50, delay=h * (1 - 1e-6))
    assert hair.scenario.control.delay_fraction > 0 == one.scenario.control.delay_fraction
    drift = np.max(np.abs(hair.y[-1] - one.y[-1]))
    assert 0 < drift < 1e-5 * np.max(np.abs(one.y[-1] - one.y[0]))  # measured 1.9e-6


# -- an interaction radius ----------------------------------------------------------------------
def test_sampled_run_with_an_interaction_radius_is_the_cut_law(monkeypatch):
    """The loop rebuilds the cut's pair lists as bodies move: every recorded command is the
    cut law at that state, evaluated afresh (its own Verlet lists)."""
    from uavland.compiled import Kernels

    data = grid_scenario(9, with_obstacles=True).model_dump()
    data["gains"]["delta_platform"] = [10.0, 10.0, 10.0]
    s = uavland.Scenario.model_validate(data)
    builds = []
    original = Kernels.pair_lists

    def counted(model, x):
        builds.append(float(x[0]))
        return original(model, x)

    monkeypatch.setattr(Kernels, "pair_lists", counted)
    R = 60.0
    r = uavland.simulate(s, t_end=10.0, rate=100, interaction_radius=R, max_points=10**6)
    assert r.interaction_radius == R and r.t.size == 1001
    assert len(builds) >= 3  # the first lists, at least one rebuild, the final state's
    cut = Kernels(s.params, "exact", R)
    every = Kernels(s.params, "exact")
    n = s.n
    differs = 0.0
    for k in range(0, 1000, 37):
        xdot = unpack(cut.rhs(r.y[k]))
        expected = np.concatenate([xdot.uav_vel, xdot.platform_vel])
        scale = np.max(np.abs(expected))
        np.testing.assert_allclose(r.accel[k], expected, rtol=0, atol=1e-12 * scale)
        plain = unpack(every.rhs(r.y[k]))
        differs = max(differs, np.max(np.abs(plain.uav_vel - expected[:n])) / scale)
    assert differs > 1e-6  # the radius cuts pairs here: not the all-pairs law
