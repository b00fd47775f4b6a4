"""Every metric checked from both sides on synthetic trajectories with closed-form answers.

The trajectories are written down here (no solver): UAV i sits at its landing point plus an
offset d(t) along x, so landing error, relative speed and the landing time are known exactly.
Each metric gets a case where it must be true, one where it must be false, and a value it must
equal. ``synthetic_result`` is the one place that builds a Result by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavland
from uavland.analysis.metrics import compute_metrics, landing_error
from uavland.model.state import pack
from uavland.scenario.landing import LandingCriteria
from uavland.simulation.result import Result
from uavland.simulation.status import Status
from uavland.solvers.base import SolverStats

RADII = (1.0, 4.0)  # UAV, platform: the landing point is 5 m above the platform centre
PLATFORM = np.array([[50.0, 50.0, 10.0], [120.0, 50.0, 10.0]])
TARGET = np.array([[52.9, 50.0, 10.0], [120.0, 53.1, 10.0]])  # 2.9 m and 3.1 m away (r = 3)


def scenario(n: int = 1) -> uavland.Scenario:
    return uavland.Scenario(
        name="synthetic",
        workspace=(200, 100, 60),
        pairs=[
            {
                "uav": {"position": tuple(PLATFORM[i] + (0, 0, 20)), "radius": RADII[0]},
                "platform": {"position": tuple(PLATFORM[i]), "radius": RADII[1]},
                "target": {"position": tuple(TARGET[i]), "radius": 3.0},
            }
            for i in range(n)
        ],
    )


def offset_state(t: float, offsets, platform_z=None, platform_vel=(0.0, 0.0, 0.0)) -> np.ndarray:
    """State at t: UAV i at landing point + offsets[i](t) (a (pos, vel) pair of 3-vectors);
    platforms moving at platform_vel (m/s) from PLATFORM, the UAVs carried along."""
    n = len(offsets)
    u = np.asarray(platform_vel, dtype=float)
    plat = PLATFORM[:n] + u * t
    if platform_z is not None:
        plat[:, 2] += platform_z(t)
    point = plat + np.array([0.0, 0.0, sum(RADII)])
    pos = np.array([point[i] + offsets[i](t)[0] for i in range(n)])
    vel = np.array([u + offsets[i](t)[1] for i in range(n)])
    return pack(pos, vel, plat, np.tile(u, (n, 1)))


def synthetic_result(t, state, n=1, lyapunov=None, clearance=None, landing=None) -> Result:
    """A Result holding state(t_k) at the sample times t, with state as its dense output."""
    t = np.asarray(t, dtype=float)
    y = np.stack([state(tk) for tk in t])
    L = np.linspace(10.0, 1.0, t.size) if lyapunov is None else np.asarray(lyapunov, float)
    nan = np.full(t.size, np.nan)
    return Result(
        scenario=scenario(n),
        law="exact",
        rtol=1e-8,
        atol=1e-10,
        t_end=float(t[-1]),
        t=t,
        y=y,
        lyapunov=L,
        lyapunov_rate=np.zeros(t.size),
        dissipation=np.zeros(t.size),
        breakdown={},
        clearance=clearance or {"uav_wall": np.ones(t.size), "uav_uav": nan},
        status=Status.MAX_TIME,
        message="synthetic",
        stats=SolverStats("radau", t.size - 1, 11, 12, 13),
        landing=landing or LandingCriteria(),
        dense=state,
    )


def along_x(d, dd):
    """Offset d(t) along x with its derivative dd(t)."""
    return lambda t: (np.array([d(t), 0.0, 0.0]), np.array([dd(t), 0.0, 0.0]))


TAU = 4.0
DECAY = along_x(lambda t: math.exp(-t / TAU), lambda t: -math.exp(-t / TAU) / TAU)
# Landed from t = 0, leaves (d > 0.1) around t = 30, lands again; speed stays < 0.021 m/s.
BUMP_C, BUMP_W = 30.0, 10.0
BUMP = along_x(
    lambda t: 0.05 + 0.25 * math.exp(-(((t - BUMP_C) / BUMP_W) ** 2)),
    lambda t: -0.5 * (t - BUMP_C) / BUMP_W**2 * math.exp(-(((t - BUMP_C) / BUMP_W) ** 2)),
)


def test_landing_time_is_where_the_error_meets_the_tolerance():
    r = synthetic_result(np.linspace(0, 20, 41), lambda t: offset_state(t, [DECAY]))
    m = compute_metrics(r)
    # d(t) = exp(-t / 4) <= 0.1 from t = 4 ln 10 (the speed d / 4 is below 0.05 from d <= 0.2)
    assert m.pairs[0].landed and m.all_landed
    assert m.pairs[0].landing_time == pytest.approx(TAU * math.log(10.0), rel=0, abs=1e-8)
    assert m.pairs[0].final_landing_error == pytest.approx(math.exp(-20 / TAU), rel=1e-12)
    assert m.pairs[0].final_relative_speed == pytest.approx(math.exp(-20 / TAU) / TAU, rel=1e-12)


def test_landing_in_the_last_sample_interval():
    # samples every 0.5 s to 9.5 s: the landing at 4 ln 10 = 9.21 s lies in the last interval
    r = synthetic_result(np.linspace(0, 9.5, 20), lambda t: offset_state(t, [DECAY]))
    assert r.metrics.pairs[0].landing_time == pytest.approx(TAU * math.log(10.0), abs=1e-8)


def test_landing_uses_the_speed_relative_to_the_platform():
    # the platform drives at 1 m/s along y (20x speed_tol); the UAV rides along: same landing
    state = lambda t: offset_state(t, [DECAY], platform_vel=(0.0, 1.0, 0.0))  # noqa: E731
    r = synthetic_result(np.linspace(0, 20, 41), state)
    p = r.metrics.pairs[0]
    assert p.landing_time == pytest.approx(TAU * math.log(10.0), rel=0, abs=1e-8)
    assert p.final_relative_speed == pytest.approx(math.exp(-20 / TAU) / TAU, rel=1e-12)
    assert p.final_target_distance == pytest.approx(math.hypot(2.9, 20.0), rel=1e-12)


def test_landing_time_follows_the_speed_tolerance_when_it_binds():
    # speed_tol 0.01: |d'| = d / 4 <= 0.01 from d <= 0.04, i.e. t = 4 ln 25 (after 4 ln 10)
    crit = LandingCriteria(position_tol=0.1, speed_tol=0.01)
    r = synthetic_result(np.linspace(0, 20, 41), lambda t: offset_state(t, [DECAY]), landing=crit)
    assert r.metrics.pairs[0].landing_time == pytest.approx(TAU * math.log(25.0), abs=1e-8)


def test_landed_left_and_landed_again_takes_the_last_landing():
    r = synthetic_result(np.linspace(0, 60, 61), lambda t: offset_state(t, [BUMP]))
    p = r.metrics.pairs[0]
    # 0.05 + 0.25 exp(-s^2) = 0.1 at s = sqrt(ln 5): leaves at 30 - 12.69, back at 30 + 12.69
    assert p.landed
    assert p.landing_time == pytest.approx(BUMP_C + BUMP_W * math.sqrt(math.log(5.0)), abs=1e-8)


def test_landed_then_left_is_not_landed():
    r = synthetic_result(np.linspace(0, 35, 36), lambda t: offset_state(t, [BUMP]))
    p = r.metrics.pairs[0]
    assert not p.landed and p.landing_time is None
    assert not r.metrics.all_landed
    assert p.final_landing_error > 0.1


def test_landed_throughout_lands_at_the_first_sample():
    r = synthetic_result(np.linspace(2.0, 10, 9), lambda t: offset_state(t, [BUMP]))
    assert r.metrics.pairs[0].landing_time == 2.0


@pytest.mark.parametrize(("omega", "landed"), [(0.5, True), (2.0, False)])
def test_relative_speed_decides_at_a_fixed_distance(omega, landed):
    """The UAV circles its landing point at 0.05 m: speed 0.05 omega against speed_tol 0.05."""

    def circle(t):
        c, s = math.cos(omega * t), math.sin(omega * t)
        return np.array([0.05 * c, 0.05 * s, 0.0]), np.array(
            [-0.05 * omega * s, 0.05 * omega * c, 0]
        )

    r = synthetic_result(np.linspace(0, 10, 21), lambda t: offset_state(t, [circle]))
    p = r.metrics.pairs[0]
    assert p.landed is landed
    assert p.final_landing_error == pytest.approx(0.05, rel=1e-12)
    assert p.final_relative_speed == pytest.approx(0.05 * omega, rel=1e-12)


def test_all_landed_needs_every_pair_and_inside_target_is_two_sided():
    r = synthetic_result(np.linspace(0, 60, 61), lambda t: offset_state(t, [DECAY, BUMP]), n=2)
    m = r.metrics
    assert [p.landed for p in m.pairs] == [True, True] and m.all_landed
    # target distances 2.9 and 3.1 against r_tau = 3
    assert [p.inside_target for p in m.pairs] == [True, False]
    np.testing.assert_allclose([p.final_target_distance for p in m.pairs], [2.9, 3.1], rtol=1e-12)
    r2 = synthetic_result(np.linspace(0, 35, 36), lambda t: offset_state(t, [DECAY, BUMP]), n=2)
    assert [p.landed for p in r2.metrics.pairs] == [True, False] and not r2.metrics.all_landed


def test_max_height_change_is_the_largest_absolute_change():
    # platform z: +0.5 at t = 1, -0.9 at t = 3 (a signed max would say 0.5)
    bumps = {0.0: 0.0, 1.0: 0.5, 2.0: 0.2, 3.0: -0.9, 4.0: 0.1}
    r = synthetic_result(
        list(bumps), lambda t: offset_state(t, [DECAY], platform_z=lambda s: bumps[float(s)])
    )
    assert r.metrics.pairs[0].max_height_change == pytest.approx(0.9, rel=1e-12)
    flat = synthetic_result(list(bumps), lambda t: offset_state(t, [DECAY]))
    assert flat.metrics.pairs[0].max_height_change == 0.0


def test_lyapunov_figures_and_counts():
    L = [10.0, 8.0, 9.0, 7.0, 7.5]  # rises by 1 (8 -> 9) and by 0.5 (7 -> 7.5)
    r = synthetic_result(np.arange(5.0), lambda t: offset_state(t, [DECAY]), lyapunov=L)
    m = r.metrics
    assert (m.lyapunov_initial, m.lyapunov_final, m.lyapunov_max_rise) == (10.0, 7.5, 1.0)
    assert (m.steps, m.nfev, m.njev, m.nlu) == (4, 11, 12, 13)
    falling = synthetic_result(np.arange(5.0), lambda t: offset_state(t, [DECAY]))
    assert falling.metrics.lyapunov_max_rise == 0.0


def test_min_clearance_is_the_smallest_gap_and_none_when_unmeasured():
    t = np.arange(4.0)
    gaps = {"uav_wall": np.array([5.0, 3.0, np.nan, 4.0]), "uav_uav": np.full(4, np.nan)}
    r = synthetic_result(t, lambda s: offset_state(s, [DECAY]), clearance=gaps)
    assert r.metrics.min_clearance == {"uav_wall": 3.0, "uav_uav": None}


def test_landing_error_closed_form():
    params = scenario(2).params
    uav = PLATFORM[:2] + np.array([[0.3, 0.4, 5.0], [0.0, 0.0, 5.0 + 1.2]])
    np.testing.assert_allclose(landing_error(uav, PLATFORM[:2], params), [0.5, 1.2], rtol=1e-12)


@pytest.mark.parametrize("field", ["position_tol", "speed_tol"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_landing_criteria_reject_non_positive(field, value):
    with pytest.raises(ValueError, match=f"landing.{field}"):
        LandingCriteria(**{field: value})
    LandingCriteria(**{field: 1e-6})  # a small positive tolerance is fine


def test_touchdown_from_beside_the_platform_is_refined_between_samples():
    """The UAV swings from level with the platform's centre (10 m out) over onto its top cap:
    the centre distance R(t) = 5.05 + 4.95 (1 - t)^4 at the polar angle (pi / 2) (1 - t). The
    surface gap R - 5 meets position_tol (0.1) at t* = 1 - (0.05 / 4.95)^(1/4), on the cap
    (angle below 60 deg), between the samples at 0 and 1 (the first sample on the cap)."""
    reach, lift = sum(RADII), np.array([0.0, 0.0, sum(RADII)])

    def swing(t):
        s = min(t, 1.0)  # at rest on the cap after t = 1
        r, dr = 5.05 + 4.95 * (1 - s) ** 4, -4 * 4.95 * (1 - s) ** 3 * (t <= 1.0)
        th, dth = 0.5 * math.pi * (1 - s), -0.5 * math.pi * (t <= 1.0)
        way = np.array([math.sin(th), 0.0, math.cos(th)])
        turn = np.array([math.cos(th), 0.0, -math.sin(th)])  # d way / d th
        return r * way - lift, dr * way + r * dth * turn

    t_star = 1.0 - (0.05 / 4.95) ** 0.25
    r = synthetic_result([0.0, 1.0, 2.0], lambda t: offset_state(t, [swing]))
    p = compute_metrics(r).pairs[0]
    assert p.touchdown_time == pytest.approx(t_star, rel=0, abs=1e-8)
    rel, vel = swing(t_star)
    assert np.linalg.norm(rel + lift) - reach == pytest.approx(0.1, abs=1e-8)
    assert p.touchdown_speed == pytest.approx(np.linalg.norm(vel), rel=1e-6)
    assert p.hard_landing  # about 8 m/s across the cap, over hard_landing_speed (1 m/s)


def test_a_relative_speed_equal_to_speed_tol_is_landed():
    """The tolerances are inclusive (|v_rel| <= speed_tol): the UAV slides through its landing
    point at exactly speed_tol (0.05 m/s), within 0.075 m of it at every sample."""
    slide = along_x(lambda t: 0.05 * (t - 5.0), lambda t: 0.05)
    r = synthetic_result(np.linspace(3.5, 6.5, 7), lambda t: offset_state(t, [slide]))
    p = compute_metrics(r).pairs[0]
    assert p.final_relative_speed == LandingCriteria().speed_tol
    assert p.landed and p.landing_time == 3.5  # landed at every sample


def _swing(radial, angle):
    """An offset from the landing point that puts the UAV's centre at distance radial(s) from
    the platform's centre at polar angle angle(s) (s = min(t, 1), at rest after t = 1); each
    given as (value, derivative) of s."""
    lift = np.array([0.0, 0.0, sum(RADII)])

    def offset(t):
        s, moving = min(t, 1.0), float(t <= 1.0)
        (r, dr), (th, dth) = radial(s), angle(s)
        way = np.array([math.sin(th), 0.0, math.cos(th)])
        turn = np.array([math.cos(th), 0.0, -math.sin(th)])
        return r * way - lift, moving * (dr * way + r * dth * turn)

    return offset


# the cap: the UAV's centre LANDING_CAP (0.5) reach above the platform's; at the surface gap
# 0.05 m (within position_tol 0.1) that is the polar angle arccos(C0)
C0 = 0.5 * sum(RADII) / (sum(RADII) + 0.05)
ON_CAP = 1.0 - (2.0 / math.pi) * math.acos(C0)


@pytest.mark.parametrize(
    ("radial", "angle", "t_star"),
    [
        # a surface gap of 0.05 m throughout: only the cap decides, at (pi / 2)(1 - s) =
        # arccos(C0)
        (
            lambda s: (sum(RADII) + 0.05, 0.0),
            lambda s: (0.5 * math.pi * (1 - s), -0.5 * math.pi),
            ON_CAP,
        ),
        # the gap meets the tolerance at s = (1 - (0.05 / 4.95)^(1/4)) / 2 = 0.34, before the
        # cap (the gap is 0.05 m from s = 1/2 on), reached where (pi / 2)(1 - s^4) = arccos(C0)
        (
            lambda s: (
                sum(RADII) + 0.05 + 4.95 * max(0.0, 1 - 2 * s) ** 4,
                -8 * 4.95 * max(0.0, 1 - 2 * s) ** 3,
            ),
            lambda s: (0.5 * math.pi * (1 - s**4), -2.0 * math.pi * s**3),
            ON_CAP**0.25,
        ),
    ],
)
def test_touchdown_between_samples_waits_for_the_top_cap(radial, angle, t_star):
    # "near" is the gap within position_tol *and* the centre over the top cap: the time
    # refined between samples is where both first hold, not where the gap alone does
    offset = _swing(radial, angle)
    r = synthetic_result([0.0, 1.0, 2.0], lambda t: offset_state(t, [offset]))
    p = compute_metrics(r).pairs[0]
    assert p.touchdown_time == pytest.approx(t_star, rel=0, abs=1e-8)
    rel = offset(p.touchdown_time)[0] + np.array([0.0, 0.0, sum(RADII)])
    assert rel[2] == pytest.approx(0.5 * sum(RADII), abs=1e-8)  # on the cap's edge
    assert np.linalg.norm(rel) - sum(RADII) <= 0.1 + 1e-12


def test_tracked_touchdown_between_samples_waits_for_the_top_cap():
    # the sampled run's refinement (over the tracker's exact interval) follows the same rule:
    # a summary whose first near sample is 1 and whose interval [0, 1] is the first swing above
    from types import SimpleNamespace

    from uavland.analysis.metrics import _tracked_touchdown

    offset = _swing(
        lambda s: (sum(RADII) + 0.05, 0.0), lambda s: (0.5 * math.pi * (1 - s), -0.5 * math.pi)
    )
    r = synthetic_result([0.0, 1.0, 2.0], lambda t: offset_state(t, [offset]))

    def pair_state(kind, i, t):
        x = offset_state(t, [offset])
        return SimpleNamespace(
            uav_pos=x[0:3], uav_vel=x[3:6], platform_pos=x[6:9], platform_vel=x[9:12]
        )

    summary = SimpleNamespace(
        events=np.array([[-1], [1]]),
        segments=np.array([[[0.0]], [[0.0]]]),
        segment_end=lambda kind, i: 1.0,
        pair_state=pair_state,
    )
    t, speed = _tracked_touchdown(r, summary, 0)
    assert t == pytest.approx(ON_CAP, rel=0, abs=1e-8)
    assert speed == pytest.approx(np.linalg.norm(offset(t)[1]), rel=1e-9)
