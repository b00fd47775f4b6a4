"""The sampled loop's between-sample contact kernels (``solvers/sampled_loop.py``) called
directly on small constructed states, against closed forms computed here with numpy: the gap
polynomial's coefficients, the wall gap, and the first crossing of a wall or a pair."""

from __future__ import annotations

import numpy as np
import pytest

from uavland.compiled.forces import force_with_work
from uavland.solvers import sampled_loop as sk

EPS = np.finfo(float).eps
N = 1  # one pair: UAV body 0 (state x[0:6]), platform body 1 (state x[6:12])
ETA = np.array([10.0, 8.0, 6.0])  # the workspace [0, eta]


def _state(p_uav, v_uav, p_plat, v_plat):
    x = np.zeros(12 * N)
    x[0:3], x[3:6], x[6:9], x[9:12] = p_uav, v_uav, p_plat, v_plat
    return x


def _position(x, forcing, kd, b, t):
    """Body b's position after t of held forcing: p0 + v0 (1 - e^-kt) / k + f (t/k - (1 -
    e^-kt) / k^2), the double integrator p0 + v0 t + f t^2 / 2 when k = 0."""
    base = 0 if b == 0 else 6
    p0, v0, f, k = x[base : base + 3], x[base + 3 : base + 6], forcing[b], kd[b]
    if k == 0.0:
        return p0 + v0 * t + 0.5 * f * t * t
    g = -np.expm1(-k * t) / k
    return p0 + v0 * g + f * (t - g) / k


def _reference_gap(x, forcing, kd, t, b, other, wall, centre, reach):
    """The gap of ``_gap_at``'s contract: a wall's (a + 3 side) distance minus the radius, else
    the squared centre distance minus reach^2."""
    p = _position(x, forcing, kd, b, t)
    if wall >= 0:
        a, side = wall % 3, wall // 3
        return p[a] - reach if side == 0 else ETA[a] - p[a] - reach
    q = _position(x, forcing, kd, other, t) if other >= 0 else centre
    return float(np.sum((p - q) ** 2) - reach * reach)


def _random_case(rng):
    x = _state(rng.uniform(2, 5, 3), rng.normal(0, 2, 3), rng.uniform(2, 5, 3), rng.normal(0, 2, 3))
    forcing = rng.normal(0, 3, (2 * N, 3))
    return x, forcing


CANDIDATES = [(0, -1, w) for w in range(6)] + [(1, -1, 4), (0, -1, -1), (0, 1, -1), (1, 0, -1)]


@pytest.mark.parametrize(("b", "other", "wall"), CANDIDATES)
def test_poly_coefficients_are_the_gap_polynomial_without_drag(b, other, wall):
    # the docstring: the ascending coefficients of the gap along the interval (kd = 0, exact)
    rng = np.random.default_rng(11 + 7 * b + 3 * other + wall)
    kd = np.zeros(2 * N)
    centre = np.array([3.0, 2.5, 1.0])
    reach = 0.7
    for _ in range(5):
        x, forcing = _random_case(rng)
        c = sk._poly_coefficients(x, N, forcing, b, other, wall, centre, reach, ETA)
        assert c.shape == (5,)
        for t in (0.0, 0.013, 0.1, 0.37, 1.0):
            want = _reference_gap(x, forcing, kd, t, b, other, wall, centre, reach)
            got = np.polynomial.polynomial.polyval(t, c)
            # every term is at most (|p| + |v| t + |f| t^2)^2 + reach^2 in size
            scale = (np.abs(x).sum() + np.abs(forcing).sum() + np.abs(centre).sum() + 10) ** 2
            assert abs(got - want) <= 64 * EPS * scale, (t, got, want)
            if wall >= 0:
                assert c[3] == 0.0 and c[4] == 0.0  # a wall's gap is a parabola


@pytest.mark.parametrize("kd_value", [0.0, 0.004, 0.8])
@pytest.mark.parametrize("wall", range(6))
def test_gap_at_a_wall_is_the_distance_to_it_minus_the_radius(wall, kd_value):
    rng = np.random.default_rng(5 + wall)
    kd = np.full(2 * N, kd_value)
    r = 0.3
    for _ in range(5):
        x, forcing = _random_case(rng)
        for b in range(2 * N):
            for t in (0.0, 0.05, 0.5):
                got = sk._gap_at(x, N, forcing, kd, t, b, -1, wall, np.zeros(3), r, ETA)
                want = _reference_gap(x, forcing, kd, t, b, -1, wall, None, r)
                assert abs(got - want) <= 64 * EPS * (np.abs(x).sum() + np.abs(forcing).sum() + 10)


def _wall_crossings(p0, v0, f, r, side, eta_a):
    """The roots in increasing order of the wall gap's parabola (kd = 0)."""
    g0 = p0 - r if side == 0 else eta_a - p0 - r
    s = 1.0 if side == 0 else -1.0
    roots = np.roots([s * 0.5 * f, s * v0, g0])
    return np.sort(roots[np.isreal(roots)].real)


def _assert_just_before(t, t_star, tau, slope_scale):
    # bisection to rounding: t is the last time before the root that the gap's rounding
    # (about eps * scale) can tell from it
    tol = 64 * EPS * slope_scale + 4 * np.spacing(tau)
    assert 0.0 <= t <= tau
    assert abs(t - t_star) <= tol, (t, t_star, tol)


@pytest.mark.parametrize("side", [0, 1])
@pytest.mark.parametrize("a", range(3))
def test_first_crossing_of_a_wall_approached_head_on(a, side):
    # a body heading into the wall (and still accelerating towards it): one root in (0, tau)
    r, tau = 0.25, 0.2
    toward = -1.0 if side == 0 else 1.0
    p = np.array([3.0, 3.0, 3.0])
    p[a] = r + 0.3 if side == 0 else ETA[a] - r - 0.3
    v = np.zeros(3)
    v[a] = 2.0 * toward
    x = _state(p, v, [5.0, 5.0, 3.0], np.zeros(3))
    forcing = np.zeros((2 * N, 3))
    forcing[0, a] = 1.5 * toward
    for kd_value in (0.0, 0.6):
        kd = np.array([kd_value, 0.0])
        t = sk._first_crossing(x, N, forcing, kd, tau, 0, -1, a + 3 * side, np.zeros(3), r, ETA)
        if kd_value == 0.0:
            t_star = _wall_crossings(p[a], v[a], forcing[0, a], r, side, ETA[a])
            t_star = t_star[t_star > 0][0]
        else:  # the closed form's root, to rounding, by bisection on the numpy reference
            lo, hi = 0.0, tau
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                gap = _reference_gap(x, forcing, kd, mid, 0, -1, a + 3 * side, None, r)
                lo, hi = (lo, mid) if gap <= 0 else (mid, hi)
            t_star = lo
        assert 0.0 < t_star < tau
        _assert_just_before(t, t_star, tau, (ETA.sum() + 10) / abs(v[a]))


@pytest.mark.parametrize("side", [0, 1])
def test_first_crossing_of_a_wall_grazed_inside_the_interval(side):
    # heading into the wall but braking hard: the gap dips below 0 and is positive again at
    # tau, so only the parabola's minimum (a root of its derivative) brackets the contact
    a, r, tau = 2, 0.25, 0.2
    toward = -1.0 if side == 0 else 1.0
    v0, f = 2.0 * toward, -40.0 * toward
    # the minimum, at t = 0.05, is 0.01 past the wall
    depth = v0 * v0 / (2 * abs(f))
    p = np.array([3.0, 3.0, 0.0])
    p[a] = r + depth - 0.01 if side == 0 else ETA[a] - r - depth + 0.01
    x = _state(p, [0.0, 0.0, v0], [5.0, 5.0, 3.0], np.zeros(3))
    forcing = np.zeros((2 * N, 3))
    forcing[0, a] = f
    kd = np.zeros(2 * N)
    wall = a + 3 * side
    assert _reference_gap(x, forcing, kd, tau, 0, -1, wall, None, r) > 0
    t = sk._first_crossing(x, N, forcing, kd, tau, 0, -1, wall, np.zeros(3), r, ETA)
    t_star = _wall_crossings(p[a], v0, f, r, side, ETA[a])[0]
    assert 0.0 < t_star < 0.05
    _assert_just_before(t, t_star, tau, (ETA.sum() + 10) / 0.5)


def _closest_pair_case():
    """Two bodies passing each other inside an interval (and apart again at its end), their
    relative motion driven by both forcings; the first root of |d(t)|^2 - reach^2 by numpy."""
    x = _state([3.0, 3.0, 3.0], [4.0, 0.0, 0.0], [3.5, 3.0, 3.0], [-3.0, 0.5, 0.0])
    forcing = np.array([[1.0, 0.0, 0.0], [-2.0, 6.0, 0.0]])
    reach = 0.1
    d0 = x[0:3] - x[6:9]
    dv = x[3:6] - x[9:12]
    db = 0.5 * (forcing[0] - forcing[1])
    # |d0 + dv t + db t^2|^2 - reach^2, highest power first for np.roots
    quartic = [
        db @ db,
        2 * dv @ db,
        dv @ dv + 2 * d0 @ db,
        2 * d0 @ dv,
        d0 @ d0 - reach * reach,
    ]
    roots = np.roots(quartic)
    real = np.sort(roots[np.abs(roots.imag) < 1e-9].real)
    return x, forcing, reach, real[real > 0][0]


def test_first_crossing_of_two_bodies_that_touch_and_part_inside_the_interval():
    x, forcing, reach, t_star = _closest_pair_case()
    tau = 0.2
    kd = np.zeros(2 * N)
    assert 0.0 < t_star < tau
    assert _reference_gap(x, forcing, kd, tau, 0, 1, -1, None, reach) > 0  # apart again at tau
    for b, other in ((0, 1), (1, 0)):
        t = sk._first_crossing(x, N, forcing, kd, tau, b, other, -1, np.zeros(3), reach, ETA)
        _assert_just_before(t, t_star, tau, 100.0)


def test_first_crossing_is_minus_one_when_the_gap_stays_positive():
    x, forcing, reach, _ = _closest_pair_case()
    kd = np.zeros(2 * N)
    # the same two bodies over an interval that ends before they meet
    t = sk._first_crossing(x, N, forcing, kd, 0.02, 0, 1, -1, np.zeros(3), reach, ETA)
    assert t == -1.0


@pytest.mark.parametrize("junk", [np.nan, 1.0e3])
def test_first_crossing_reads_no_slot_it_did_not_write(junk):
    # a freed buffer of the bracket points' size may be handed back by np.empty: fill one with
    # junk first, so that reading a bracket slot never written would show in the result
    x, forcing, reach, t_star = _closest_pair_case()
    tau = 0.2
    kd = np.zeros(2 * N)
    for _ in range(3):
        stale = np.full(sk._BRACKETS + 5, junk)
        del stale
        t = sk._first_crossing(x, N, forcing, kd, tau, 0, 1, -1, np.zeros(3), reach, ETA)
        _assert_just_before(t, t_star, tau, 100.0)


@pytest.mark.parametrize("i", range(3))
def test_a_landed_uav_moves_with_its_platform_for_the_rest_of_the_interval(i):
    # _land's contract: the UAV held where it touched, at its platform's velocity, then moving
    # with it (its forcing and damping the platform's); the other pairs untouched
    from uavland.solvers import touchdown as tdk

    n = 3
    rng = np.random.default_rng(40 + i)
    x = rng.uniform(-5, 5, 12 * n)
    phase = np.zeros(n, dtype=np.int64)
    held_offset = np.zeros((n, 3))
    applied = rng.normal(0, 2, (2 * n, 3))
    forcing = rng.normal(0, 2, (2 * n, 3))
    kd_eff = rng.uniform(0.1, 1.0, 2 * n)
    before = (x.copy(), applied.copy(), forcing.copy(), kd_eff.copy())
    sk._land(x, n, i, phase, held_offset, applied, forcing, kd_eff)
    bu, bp = 12 * i, 12 * i + 6
    assert phase[i] == tdk.LANDED and np.all(np.delete(phase, i) == tdk.APPROACH)
    np.testing.assert_array_equal(x[bu : bu + 3], before[0][bu : bu + 3])
    np.testing.assert_array_equal(held_offset[i], x[bu : bu + 3] - x[bp : bp + 3])
    np.testing.assert_array_equal(applied[i], 0.0)
    others = [b for b in range(2 * n) if b != i]
    np.testing.assert_array_equal(applied[others], before[1][others])
    np.testing.assert_array_equal(forcing[others], before[2][others])
    np.testing.assert_array_equal(kd_eff[others], before[3][others])
    for t in (0.01, 0.3):
        out = np.empty_like(x)
        sk.propagate(x, n, forcing, kd_eff, t, out)
        # the same forcing, damping and velocity: the offset to the deck is held exactly
        np.testing.assert_allclose(
            out[bu : bu + 3] - out[bp : bp + 3], held_offset[i], rtol=0, atol=64 * EPS * 10
        )
        np.testing.assert_allclose(out[bu + 3 : bu + 6], out[bp + 3 : bp + 6], rtol=0, atol=0)


def _two_pairs(uav0, v_uav0, plat0, v_plat0):
    """Two pairs: UAV 0 and platform 0 as given, pair 1 parked far from them and the walls
    (platform 1 drifting in y at 3 m/s: a velocity no contact test below should read)."""
    x = np.zeros(24)
    x[0:3], x[3:6], x[6:9], x[9:12] = uav0, v_uav0, plat0, v_plat0
    x[12:15] = (8.0, 2.0, 4.0)
    x[18:21], x[21:24] = (8.0, 5.0, 2.5), (0.0, 3.0, 0.0)
    return x


RP = np.array([0.3, 0.3])  # UAV radii
RV = np.array([0.5, 0.5])  # platform radii


def _earliest(x, kd_value, tau, oc=None, ro=None):
    oc = np.zeros((0, 3)) if oc is None else oc
    ro = np.zeros(0) if ro is None else ro
    kd = np.full(4, kd_value)
    forcing = np.zeros((4, 3))
    return sk._earliest_contact(x, 2, forcing, kd, tau, RP, RV, ETA, oc, ro, np.empty(4))


def _head_on_time(gap, speed, kd_value):
    """When a body closing at ``speed`` (no forcing, damping kd) has covered ``gap``."""
    if kd_value == 0.0:
        return gap / speed
    return -np.log1p(-kd_value * gap / speed) / kd_value


@pytest.mark.parametrize("kd_value", [0.0, 0.5])
def test_earliest_contact_of_a_uav_that_hits_its_own_platform_from_the_side(kd_value):
    # level with the deck (dz = 0 < LANDING_CAP reach): a contact, not a landing
    tau = 0.2
    x = _two_pairs((3.0, 2.0, 1.0), (2.0, 0.0, 0.0), (4.0, 2.0, 1.0), (0.0, 0.0, 0.0))
    t = _earliest(x, kd_value, tau)
    _assert_just_before(t, _head_on_time(1.0 - 0.8, 2.0, kd_value), tau, 100.0)


@pytest.mark.parametrize("kd_value", [0.0, 0.5])
def test_earliest_contact_ignores_a_uav_coming_down_onto_its_own_platforms_cap(kd_value):
    # it touches the deck from above (dz = reach >= LANDING_CAP reach): a landing, no contact
    x = _two_pairs((4.0, 2.0, 1.9), (0.0, 0.0, -4.0), (4.0, 2.0, 1.0), (0.0, 0.0, 0.0))
    assert _earliest(x, kd_value, 0.2) == -1.0
    # the same UAV coming down onto the other pair's platform: a contact
    x = _two_pairs((8.0, 5.0, 3.4), (0.0, 3.0, -4.0), (4.0, 2.0, 1.0), (0.0, 0.0, 0.0))
    _assert_just_before(_earliest(x, kd_value, 0.2), _head_on_time(0.1, 4.0, kd_value), 0.2, 100.0)


@pytest.mark.parametrize("kd_value", [0.0, 0.5])
def test_earliest_contact_of_two_uavs_two_platforms_and_an_obstacle(kd_value):
    tau = 0.2
    still = (0.0, 0.0, 0.0)
    # UAV 0 into UAV 1 (centres 1.0 apart, radii 0.6): 0.4 m to close at 3 m/s
    x = _two_pairs((7.0, 2.0, 4.0), (3.0, 0.0, 0.0), (2.0, 6.0, 1.0), still)
    _assert_just_before(_earliest(x, kd_value, tau), _head_on_time(0.4, 3.0, kd_value), tau, 100.0)
    # platform 0 into platform 1, both moving along y (centres 1.2 apart, radii 1.0): 0.2 m
    # at 2 m/s closing (both damped alike: the relative motion is damped the same way)
    x = _two_pairs((2.0, 2.0, 4.0), still, (8.0, 3.8, 2.5), (0.0, 5.0, 0.0))
    _assert_just_before(_earliest(x, kd_value, tau), _head_on_time(0.2, 2.0, kd_value), tau, 100.0)
    # the same over an interval that ends before they meet
    assert _earliest(x, kd_value, 0.05) == -1.0
    # UAV 0 into an obstacle of radius 0.7 (1.4 ahead): 0.4 m at 2.5 m/s
    x = _two_pairs((2.0, 2.0, 3.0), (0.0, 2.5, 0.0), (2.0, 6.0, 1.0), still)
    oc, ro = np.array([[2.0, 3.4, 3.0]]), np.array([0.7])
    t = _earliest(x, kd_value, tau, oc, ro)
    _assert_just_before(t, _head_on_time(0.4, 2.5, kd_value), tau, 100.0)
    # a UAV into the floor (z = 0) and a platform into the far y wall (y = 8)
    x = _two_pairs((2.0, 2.0, 0.4), (0.0, 0.0, -1.0), (2.0, 6.0, 1.0), still)
    _assert_just_before(_earliest(x, kd_value, tau), _head_on_time(0.1, 1.0, kd_value), tau, 100.0)
    x = _two_pairs((2.0, 2.0, 3.0), still, (2.0, 7.3, 1.0), (0.0, 2.0, 0.0))
    _assert_just_before(_earliest(x, kd_value, tau), _head_on_time(0.2, 2.0, kd_value), tau, 100.0)


def test_held_command_time_over_the_limit_counts_only_strictly_above_it():
    # tracking.hold: the time the held command spends over the (already widened) limit, above
    # it strictly as analysis.feasibility.time_over counts; a command exactly at the limit
    # (|(3, 4, 0)| = 5 exactly) is not over it
    from uavland.solvers import tracking as tr

    limit = 5.0
    track = tr.new_tracker(
        1, np.array([limit, limit]), np.array([np.inf, np.inf]), 0.1, 0.1, np.zeros(1)
    )
    above = np.nextafter(4.0, np.inf)
    tr.hold(np.array([[3.0, 4.0, 0.0], [3.0, above, 0.0]]), 0.02, track)
    tr.hold(np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 4.0]]), 0.03, track)
    body = track[0]
    assert np.hypot(3.0, 4.0) == limit and np.hypot(3.0, above) > limit
    assert body[0, tr.OVER_ACCEL] == 0.0
    assert body[1, tr.OVER_ACCEL] == 0.02
    np.testing.assert_array_equal(body[:, tr.PEAK_ACCEL], [5.0, np.sqrt(9.0 + above * above)])


def _tracker_inputs(n=3):
    rp = np.array([0.3, 0.4, 0.5])[:n]
    rv = np.array([0.6, 0.7, 0.8])[:n]
    oc = np.array([[3.0, 3.0, 3.0], [7.0, 5.0, 2.0]])
    ro = np.array([0.5, 1.0])
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    cross = [(i, j) for i in range(n) for j in range(n) if i != j]
    pairs = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    cross = np.array(cross, dtype=np.int64).reshape(-1, 2)
    return rp, rv, oc, ro, pairs, cross


def test_tracker_keeps_the_smallest_gap_of_each_kind_as_the_numpy_model():
    # tracking.observe's gaps: the running minimum over the observed states of each kind of
    # model.potentials' clearances (in CLEARANCE_KINDS' order), the pairs of the pair lists
    # only (every UAV pair; of the platforms, the pair (1, 2) only)
    from uavland.model import potentials as pt
    from uavland.solvers import tracking as tr

    n = 3
    rp, rv, oc, ro, pairs, cross = _tracker_inputs(n)
    inf = np.full(2 * n, np.inf)
    track = tr.new_tracker(n, inf, inf, 0.1, 0.1, np.zeros(n))
    pairs_v = np.array([(1, 2)], dtype=np.int64)
    rng = np.random.default_rng(3)
    want = np.full(8, np.inf)
    for k in range(4):
        x = np.zeros(12 * n)
        for i in range(n):
            x[12 * i : 12 * i + 3] = rng.uniform(0.5, 1.0, 3) * ETA
            x[12 * i + 6 : 12 * i + 9] = rng.uniform(0.0, 0.6, 3) * ETA
        tr.observe(x, k, 0.02 * k, 1.0, n, rp, rv, ETA, oc, ro, pairs, pairs_v, cross, track)
        p, v = x.reshape(n, 2, 6)[:, 0, :3], x.reshape(n, 2, 6)[:, 1, :3]
        cg, side = pt._cross_gaps(p, rp, v, rv)
        kinds = [
            pt._wall_gaps(p, rp, ETA),
            pt._obstacle_gaps(p, rp, oc, ro),
            pt._pair_gaps(p, rp),
            pt._wall_gaps(v, rv, ETA),
            pt._obstacle_gaps(v, rv, oc, ro),
            pt._pair_gaps(v, rv)[1, 2],
            cg,
            side,
        ]
        want = np.minimum(want, [np.min(g) for g in kinds])
        np.testing.assert_allclose(track[3], want, rtol=0, atol=64 * EPS * 20)
    assert len(pt.CLEARANCE_KINDS) == 8


def test_tracker_landing_events_follow_the_landing_test():
    # pair 0 sits on its deck, moving with it (landed, on the top cap); pair 1's UAV is on its
    # deck but 0.5 m/s faster than it (on the cap, not landed); pair 2 is far apart
    from uavland.solvers import tracking as tr

    n = 3
    rp, rv, oc, ro, pairs, cross = _tracker_inputs(n)
    inf = np.full(2 * n, np.inf)
    track = tr.new_tracker(n, inf, inf, 0.1, 0.1, np.zeros(n))
    x = np.zeros(12 * n)
    for i, (deck, vel) in enumerate((((2, 2, 1), (1, 0, 0)), ((5, 2, 1), (0, 1, 0)))):
        x[12 * i + 6 : 12 * i + 9] = deck
        x[12 * i + 9 : 12 * i + 12] = vel
        x[12 * i : 12 * i + 3] = np.add(deck, (0.0, 0.0, rp[i] + rv[i]))
        x[12 * i + 3 : 12 * i + 6] = vel
    x[12 * 1 + 3] += 0.5
    x[24:27], x[30:33] = (8.0, 6.0, 4.0), (8.0, 2.0, 1.0)
    tr.observe(x, 0, 0.0, 1.0, n, rp, rv, ETA, oc, ro, pairs, pairs, cross, track)
    events = track[7]
    np.testing.assert_array_equal(events[tr.LAST_NOT_LANDED], [-1, 0, 0])
    np.testing.assert_array_equal(events[tr.FIRST_TOUCHDOWN], [0, 0, -1])
    tr.observe(x, 1, 0.02, 1.0, n, rp, rv, ETA, oc, ro, pairs, pairs, cross, track)
    np.testing.assert_array_equal(events[tr.LAST_NOT_LANDED], [-1, 1, 1])
    np.testing.assert_array_equal(events[tr.FIRST_TOUCHDOWN], [0, 0, -1])


def test_tracker_time_over_the_speed_limit_is_feasibilitys():
    # the speed varying linearly between observations: analysis.feasibility.time_over
    from uavland.analysis.feasibility import time_over
    from uavland.scenario.vehicles import ROUNDING
    from uavland.solvers import tracking as tr

    n = 1
    rp, rv, oc, ro, pairs, cross = _tracker_inputs(n)
    limit = 2.0
    track = tr.new_tracker(n, np.full(2, np.inf), np.full(2, limit * (1 + ROUNDING)), 0.1, 0.1,
                           np.zeros(n))  # fmt: skip
    t = np.array([0.0, 0.1, 0.25, 0.3, 0.5, 0.6, 0.8])
    speeds = np.array([[1.0, 2.5], [2.4, 2.2], [2.6, 1.5], [3.5, 0.5], [1.9, 2.9], [2.1, 3.0],
                       [0.2, 2.0]])  # fmt: skip
    for k, (tk, (su, sp)) in enumerate(zip(t, speeds, strict=True)):
        x = np.zeros(12)
        x[0:3], x[6:9] = (2.0, 2.0, 4.0), (6.0, 6.0, 1.0)
        x[3], x[10] = su, sp  # UAV along x, platform along y
        tr.observe(x, k, tk, 1.0, n, rp, rv, ETA, oc, ro, pairs, pairs, cross, track)
    want = time_over(t, speeds, limit)
    np.testing.assert_allclose(track[0][:, tr.OVER_SPEED], want, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(track[0][:, tr.PEAK_SPEED], speeds.max(axis=0))


@pytest.mark.parametrize("law", ["exact", "paper", "relative"])
def test_law_is_the_continuous_closed_loops_velocity_rows(law):
    # _law's contract: the commanded acceleration is the velocity slots of the continuous
    # closed loop's right-hand side (Kernels.rhs, which CVODE integrates): Table I (two pairs,
    # two obstacles, UAV and platform radii apart) at perturbed states
    from uavland.compiled.kernels import Kernels
    from uavland.scenario import builtins as scenarios

    s = scenarios.paper()
    model = Kernels(s.params, law)
    code, args, _, cut = model.kernel_arguments()
    pairs = model.pair_lists(np.asarray(s.initial_state(), dtype=float))[0]
    delta = np.ascontiguousarray(model.delta)
    n = s.n
    rng = np.random.default_rng(8)
    for _ in range(3):
        x = np.array(s.initial_state(), dtype=float)
        x += rng.normal(0.0, 2.0, x.shape)
        out = np.empty((2 * n, 3))
        work = force_with_work(n)
        sk._law(x, n, code, args, pairs, cut, delta, np.empty_like(x), out, False, work)
        rhs = model.rhs(x)
        want = np.concatenate([rhs.reshape(n, 2, 6)[:, 0, 3:], rhs.reshape(n, 2, 6)[:, 1, 3:]])
        np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
