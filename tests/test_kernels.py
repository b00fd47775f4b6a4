"""Compiled kernels (uavland.compiled) against the numpy reference, to rounding."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import grid_scenario, perturbed_state
from invariants import assert_lyapunov_never_rises

import uavland
from uavland.compiled import EVENT_GAP_CAP, Kernels, _pair_phi, neighbour_pairs
from uavland.model import control, jacobian, potentials

EPS = np.finfo(float).eps
# Sums of O(n (n + q + 6)) terms of both signs: allow a few hundred ulps of the largest term.
ROUNDING = 512 * EPS

CASES = [(1, False), (1, True), (2, False), (2, True), (5, False), (5, True)]


@pytest.fixture(
    scope="module", params=CASES, ids=[f"n{n}-{'obst' if o else 'free'}" for n, o in CASES]
)
def case(request):
    n, with_obstacles = request.param
    sc = grid_scenario(n, with_obstacles, seed=n)
    return sc, perturbed_state(sc, seed=n + 10)


def close(a, b, scale):
    err = np.max(np.abs(np.asarray(a) - np.asarray(b)))
    assert err <= ROUNDING * scale, (err, scale)


@pytest.mark.parametrize("law", ["exact", "paper"])
def test_force_rhs_and_jacobian_match_numpy(case, law):
    sc, x = case
    p = sc.params
    k = Kernels(p, law)
    ref_law = control.get_law(law)
    f0 = ref_law.force(x, p)
    close(k.force(x), f0, np.max(np.abs(f0)))
    r0 = control.closed_loop_rhs(x, p, ref_law)
    close(k.rhs(x), r0, np.max(np.abs(f0)) + np.max(np.abs(r0)))
    J0 = jacobian.closed_loop_jacobian(x, p, ref_law)
    J1 = k.jacobian(x)
    close(J1, J0, np.max(np.abs(J0)))
    # the preconditioner's blocks are exactly the per-pair diagonal blocks of J
    blocks = k.block_jacobian(x)
    for i in range(p.n):
        close(blocks[i], J1[12 * i : 12 * i + 12, 12 * i : 12 * i + 12], np.max(np.abs(J0)))


def test_lyapunov_breakdown_and_gaps_match_numpy(case):
    sc, x = case
    p = sc.params
    k = Kernels(p, "exact")
    ref = potentials.lyapunov_breakdown(x, p)
    got = k.breakdown(x)
    assert set(got) == set(ref)
    scale = sum(abs(v) for v in ref.values())
    for key in ref:
        assert abs(got[key] - ref[key]) <= ROUNDING * scale, key
    assert abs(k.lyapunov(x) - potentials.lyapunov(x, p)) <= ROUNDING * scale
    gaps = potentials.clearances(x, p)
    want = [np.min(g) if g.size else np.inf for g in gaps]
    np.testing.assert_allclose(k.gaps(x), want, rtol=ROUNDING)
    assert k.min_gap(x) == pytest.approx(min(want), rel=ROUNDING)
    assert k.event_gap(x) == pytest.approx(min(min(want), EVENT_GAP_CAP), rel=ROUNDING)


def test_compiled_diagnostics_match_numpy_loop(paper):
    r = uavland.simulate(paper, t_end=30.0, max_points=40)
    for law in ("exact", "paper"):
        ctl = control.get_law(law)
        fast = uavland.analysis.metrics.evaluate_trajectory(r.y, paper.params, ctl)
        slow = uavland.analysis.metrics.evaluate_trajectory(r.y, paper.params, ctl, compiled=False)
        scale = np.max(np.abs(slow.lyapunov))
        close(fast.lyapunov, slow.lyapunov, scale)
        close(fast.lyapunov_rate, slow.lyapunov_rate, scale * 1e2)
        close(fast.dissipation, slow.dissipation, np.max(np.abs(slow.dissipation)))
        for key in slow.breakdown:
            close(fast.breakdown[key], slow.breakdown[key], scale)
        for key in slow.clearance:
            np.testing.assert_allclose(fast.clearance[key], slow.clearance[key], rtol=ROUNDING)


def test_neighbour_pairs_equal_brute_force():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 100, size=(300, 3))
    got = {tuple(p) for p in neighbour_pairs(pos, 9.0)}
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    i, j = np.nonzero(np.triu(d < 9.0, k=1))
    assert got == set(zip(i.tolist(), j.tolist(), strict=True))
    assert len(got) > 50  # the check is not vacuous


@pytest.mark.parametrize("spread", [100.0, 20.0])  # 20: crowded rows refill the scan buffers
def test_verlet_lists_equal_brute_force(spread):
    """The three Verlet lists of one rebuild: the same-kind lists are neighbour_pairs' own (in
    its order), the cross list is every (UAV i, platform j != i) pair within the radius, also
    for UAVs above the platforms' box or beside it (outside their cell grid)."""
    from uavland.compiled.pairs import cross_pairs, verlet_lists

    rng = np.random.default_rng(4)
    n, radius = 400, 9.0
    uav = rng.uniform(0, spread, size=(n, 3))
    platform = rng.uniform(0, spread, size=(n, 3))
    platform[:, 2] *= 0.5
    top = platform[:, 2].max()
    uav[: n // 4, 2] = top + rng.uniform(0.0, 8.0, n // 4)  # above the platforms' box
    uav[n // 4 : n // 2, 0] -= spread  # beside it
    uu, vv, cross = verlet_lists(uav, platform, radius)
    np.testing.assert_array_equal(uu, neighbour_pairs(uav, radius))
    np.testing.assert_array_equal(vv, neighbour_pairs(platform, radius))
    np.testing.assert_array_equal(cross, cross_pairs(uav, platform, radius))
    d = np.linalg.norm(uav[:, None] - platform[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    i, j = np.nonzero(d < radius)
    want = set(zip(i.tolist(), j.tolist(), strict=True))
    assert {tuple(p) for p in cross.tolist()} == want
    assert len(cross) == len(want)  # each pair once
    outside = (uav[cross[:, 0], 2] > top) | (uav[cross[:, 0], 0] < 0.0)
    assert len(want) > 50 and np.any(outside)  # not vacuous; UAVs outside the box too


# --- the interaction-radius cut ------------------------------------------------------------------


def test_cut_phi_is_smooth_at_both_band_edges():
    """phi, phi', phi'' are continuous at r_in and R (L is C^2; the smoothstep is C^5)."""
    reach2 = 4.0
    rc2_in, rc2 = 10.0**2, 20.0**2
    for edge in (0.5 * (rc2_in - reach2), 0.5 * (rc2 - reach2)):
        below = np.array(_pair_phi(edge * (1 - 1e-9), reach2, rc2_in, rc2))
        above = np.array(_pair_phi(edge * (1 + 1e-9), reach2, rc2_in, rc2))
        np.testing.assert_allclose(below, above, rtol=1e-6, atol=1e-12)
    inside = np.array(_pair_phi(20.0, reach2, rc2_in, rc2))
    np.testing.assert_allclose(inside, [1 / 20.0, -1 / 400.0, 2 / 8000.0], rtol=1e-15)


@pytest.fixture(scope="module")
def cut_case():
    sc = grid_scenario(6, True, seed=4)
    x = perturbed_state(sc, seed=5)
    # R = 45 m: on the 40 m grid some pairs sit inside the band, some beyond, some within r_in
    return sc, x, Kernels(sc.params, "exact", interaction_radius=45.0)


def test_cut_force_is_the_gradient_of_the_cut_lyapunov(cut_case):
    sc, x, k = cut_case
    f = k.force(x)
    pos_index = np.concatenate(
        [
            np.arange(sc.n)[:, None] * 12 + np.arange(3),
            np.arange(sc.n)[:, None] * 12 + 6 + np.arange(3),
        ]
    )
    num = np.empty_like(f)
    for body in range(2 * sc.n):
        for a in range(3):
            h = 1e-5
            xp, xm = x.copy(), x.copy()
            xp[pos_index[body, a]] += h
            xm[pos_index[body, a]] -= h
            num[body, a] = (k.lyapunov(xp) - k.lyapunov(xm)) / (2 * h)
    # central differences: error ~ h^2 L''' + eps L / h
    np.testing.assert_allclose(f, num, rtol=0, atol=1e-6 * np.max(np.abs(f)))
    assert not np.allclose(f, Kernels(sc.params, "exact").force(x))  # the cut changes something


@pytest.mark.parametrize("law", ["exact", "paper"])
def test_cut_jacobian_matches_finite_differences(cut_case, law):
    sc, x, _ = cut_case
    k = Kernels(sc.params, law, interaction_radius=45.0)
    J = k.jacobian(x)
    num = np.empty_like(J)
    for c in range(x.size):
        h = 1e-6 * max(1.0, abs(x[c]))
        xp, xm = x.copy(), x.copy()
        xp[c] += h
        xm[c] -= h
        num[:, c] = (k.rhs(xp) - k.rhs(xm)) / (2 * h)
    np.testing.assert_allclose(J, num, rtol=0, atol=1e-6 * np.max(np.abs(J)))


def test_cut_beyond_every_distance_is_the_paper_model(case):
    sc, x = case
    if sc.n < 2:
        pytest.skip("needs two pairs: the cut only acts on pair terms")
    far = Kernels(sc.params, "exact", interaction_radius=1e4)  # cut starts at 5 km
    exact = Kernels(sc.params, "exact")
    close(far.force(x), exact.force(x), np.max(np.abs(exact.force(x))))
    close(far.jacobian(x), exact.jacobian(x), np.max(np.abs(exact.jacobian(x))))


def test_cut_radius_must_exceed_contact():
    with pytest.raises(ValueError, match="interaction_radius"):
        Kernels(uavland.scenarios.paper().params, "exact", interaction_radius=10.0)


@pytest.mark.parametrize("gamma", [1e-4, 1e-2, 1.0, 30.0])
def test_schur_preconditioner_is_the_block_inverse(cut_case, gamma):
    """The 6 x 6 Schur-complement solve equals the 12 x 12 block inverse (GMRES's
    preconditioner) to rounding, and solves (I - gamma J_ii) z = r."""
    from uavland.compiled import (
        block_apply,
        block_inverse,
        block_schur_apply,
        block_schur_factor,
    )

    _, x, model = cut_case
    blocks = model.block_jacobian(x)
    r = np.random.default_rng(5).normal(size=x.size)
    z_inv, z_schur = np.empty_like(r), np.empty_like(r)
    block_apply(block_inverse(blocks, gamma), r, z_inv)
    block_schur_apply(*block_schur_factor(blocks, gamma), gamma, r, z_schur)
    assert np.abs(z_schur - z_inv).max() <= 1e-10 * np.abs(z_inv).max()
    lhs = np.einsum("nab,nb->na", np.eye(12) - gamma * blocks, z_schur.reshape(-1, 12))
    assert np.abs(lhs - r.reshape(-1, 12)).max() <= 1e-9 * (1.0 + np.abs(r).max())


# --- the threaded kernels (large n with an interaction radius) -----------------------------------


@pytest.fixture(scope="module")
def threaded_case():
    """40 pairs on the 40 m grid with R = 60 m, forced onto the threaded kernels (the default
    only switches at PARALLEL_MIN_N pairs), and the same model serial."""
    sc = grid_scenario(40, False, seed=7)
    x = perturbed_state(sc, seed=8)
    serial = Kernels(sc.params, "exact", interaction_radius=60.0, threaded=False)
    threaded = Kernels(sc.params, "exact", interaction_radius=60.0, threaded=True)
    return sc, x, serial, threaded


def test_threaded_kernels_match_the_serial_ones(threaded_case):
    sc, x, serial, threaded = threaded_case
    assert threaded.threaded and not serial.threaded
    f_scale = np.max(np.abs(serial.force(x)))
    close(threaded.rhs(x), serial.rhs(x), f_scale)
    blocks = serial.block_jacobian(x)
    close(threaded.block_jacobian(x), blocks, np.max(np.abs(blocks)))
    # a minimum and a maximum are exact whatever the order
    assert threaded.event_gap(x) == serial.event_gap(x)
    gamma = 0.05
    r = np.random.default_rng(9).normal(size=x.size)
    z_serial, z_threaded = np.empty_like(r), np.empty_like(r)
    serial.block_preconditioner(blocks, gamma)(r, z_serial)
    threaded.block_preconditioner(blocks, gamma)(r, z_threaded)
    np.testing.assert_array_equal(z_threaded, z_serial)


def test_threaded_rhs_is_the_same_on_any_thread_count(threaded_case):
    import numba

    _, x, _, threaded = threaded_case
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = threaded.rhs(x).copy()
        jac_one = threaded.block_jacobian(x)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        many = threaded.rhs(x).copy()
        jac_many = threaded.block_jacobian(x)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(one, many)
    np.testing.assert_array_equal(jac_one, jac_many)


def test_threaded_pairs_are_the_near_pairs_in_a_local_numbering(threaded_case):
    """Kernels.local_pairs: the cut's pairs of each kind closer than R (1 + NEAR_SKIN) at the
    state that filtered them, renumbered by a permutation, with their kind masks and gains."""
    from uavland.compiled.kernels import NEAR_SKIN

    _, x, _, threaded = threaded_case
    n, p = threaded.n, threaded.params
    lp = threaded.local_pairs(x)
    order = lp.order
    assert sorted(order.tolist()) == list(range(n))
    idx, mask, gains = lp.near[:3]
    i, j = order[idx[:, 0]], order[idx[:, 1]]  # back in the scenario's numbering
    reach = threaded.interaction_radius * (1 + NEAR_SKIN)
    b = x.reshape(n, 4, 3)
    uav, _, platform = threaded.pairs(x)[:3]
    near_uav = {(a, c) for a, c in uav.tolist() if np.linalg.norm(b[a, 0] - b[c, 0]) < reach}
    near_platform = {
        (a, c) for a, c in platform.tolist() if np.linalg.norm(b[a, 2] - b[c, 2]) < reach
    }
    listed = list(zip(i.tolist(), j.tolist(), strict=True))
    assert len(set(listed)) == len(listed) and set(listed) == near_uav | near_platform
    for pair, m in zip(listed, mask.tolist(), strict=True):
        assert m == (pair in near_uav) + 2 * (pair in near_platform)
    assert len(near_uav) < len(uav)  # the filter left pairs out
    u, v = (mask & 1) > 0, (mask & 2) > 0  # each kind's gains where it is listed
    np.testing.assert_array_equal(gains[u, 0], p.zeta[i[u], j[u]])
    np.testing.assert_array_equal(gains[u, 1], p.zeta[j[u], i[u]])
    np.testing.assert_array_equal(gains[v, 2], p.psi[i[v], j[v]])
    np.testing.assert_array_equal(gains[v, 3], p.psi[j[v], i[v]])
    assert 0 < np.count_nonzero(mask == 3) < len(mask)  # both kinds and single kinds occur
    np.testing.assert_array_equal(lp.arrays[0], p.uav_radius[order])  # per-pair rows follow
    np.testing.assert_array_equal(lp.delta[n:], p.delta_platform[order])
    # the threaded filter keeps the merged list's rows in its order (a numpy compaction)
    all_idx, all_mask, all_gains = lp._merged
    gi, gj = order[all_idx[:, 0]], order[all_idx[:, 1]]
    bits = (all_mask & 1) * (np.linalg.norm(b[gi, 0] - b[gj, 0], axis=1) < reach)
    bits = bits + (all_mask & 2) * (np.linalg.norm(b[gi, 2] - b[gj, 2], axis=1) < reach)
    np.testing.assert_array_equal(idx, all_idx[bits > 0])
    np.testing.assert_array_equal(mask, bits[bits > 0])
    np.testing.assert_array_equal(gains, all_gains[bits > 0])


@pytest.mark.parametrize("fraction", [0.9, 1.1])
def test_threaded_rhs_stays_exact_as_bodies_move(threaded_case, fraction):
    """Platform 0 moves ``fraction`` of the near skin towards platform 1 after the threaded
    pairs were filtered: below the skin they are kept (not filtered again), above it filtered
    again, and either way the RHS is the serial one on the whole cut list."""
    from uavland.compiled.kernels import NEAR_SKIN

    _, x, serial, threaded = threaded_case
    threaded.rhs(x)
    held = threaded.local_pairs(x).near
    y = x.copy().reshape(-1, 4, 3)
    step = y[1, 2] - y[0, 2]
    y[0, 2] += fraction * NEAR_SKIN * threaded.interaction_radius * step / np.linalg.norm(step)
    y = y.ravel()
    out = threaded.rhs(y)
    assert (threaded.local_pairs(y).near is held) == (fraction < 1)
    close(out, serial.rhs(y), np.max(np.abs(serial.force(y))))


def test_threaded_needs_a_cut():
    sc = grid_scenario(3, False)
    with pytest.raises(ValueError, match="threaded"):
        Kernels(sc.params, "exact", threaded=True)


def test_threaded_run_matches_the_serial_run():
    """A whole CVODE run on the threaded kernels follows the serial one to the tolerance."""
    from uavland.solvers.cvode import integrate_cvode

    sc = grid_scenario(20, True, seed=11)
    x0 = sc.initial_state()
    runs = {}
    for threaded in (False, True):
        model = Kernels(sc.params, "exact", interaction_radius=50.0, threaded=threaded)
        runs[threaded] = integrate_cvode(
            x0, model, 30.0, linear="krylov", rtol=1e-8, atol=1e-10, max_points=20
        )
    a, b = runs[False], runs[True]
    assert a.success and b.success
    scale = 1e-8 * np.abs(a.y[-1]) + 1e-10
    assert np.all(np.abs(a.y[-1] - b.y[-1]) <= 100 * scale)
    L = np.array([Kernels(sc.params, interaction_radius=50.0).lyapunov(y) for y in b.y])
    assert_lyapunov_never_rises(L)


def test_threads_switch_on_with_a_cut_from_parallel_min_n():
    from uavland.compiled import PARALLEL_MIN_N

    big = uavland.scenarios.random(PARALLEL_MIN_N, 0, seed=1).params
    small = uavland.scenarios.random(PARALLEL_MIN_N - 1, 0, seed=1).params
    assert Kernels(big, interaction_radius=60.0).threaded
    assert not Kernels(big).threaded  # all pairs: the serial all-pairs loop
    assert not Kernels(small, interaction_radius=60.0).threaded


# --- large n without a cut: row sums, serial cell-list scans -------------------------------------


@pytest.mark.parametrize("law", ["exact", "paper"])
def test_row_sums_match_the_pair_loop_and_numpy(law):
    """From ROW_SUM_MIN_N pairs the all-pairs terms are summed body by body (vectorised): the
    same f, L parts and avoidance sums as the pair loop used below it, to rounding, and the
    RHS of the numpy reference; random (non-symmetric) gains, both body kinds."""
    from uavland.compiled import forces

    n = forces.ROW_SUM_MIN_N + 7
    rng = np.random.default_rng(8)
    x = rng.uniform(0.0, 600.0, 12 * n)
    radius = rng.uniform(0.5, 2.0, n)
    gain = rng.uniform(0.5, 3.0, (n, n))
    G = rng.uniform(1.0, 50.0, n)
    out = {}
    for name, kernel in [("loop", forces._pair_forces_all), ("rows", forces._pair_forces_rows)]:
        A, f, parts = np.zeros(n), np.zeros((2 * n, 3)), np.zeros(9)
        code = 0 if law == "exact" else 1
        scratch = (np.empty((6, n)),) if name == "loop" else ()  # the loop's work array
        for body in range(2):
            kernel(
                x, n, code, body, radius, gain, np.ascontiguousarray(gain.T), G, A, f, parts,
                *scratch,
            )  # fmt: skip
        out[name] = (A, f, parts)
    for got, want in zip(out["rows"], out["loop"], strict=True):
        close(got, want, np.max(np.abs(want)))
    assert np.max(np.abs(out["rows"][1] - out["loop"][1])) > 0  # another order: not the same code

    sc = uavland.scenarios.random(forces.ROW_SUM_MIN_N + 1, 3, seed=3)
    xs = perturbed_state(sc, seed=4)
    k = Kernels(sc.params, law)
    ref_law = control.get_law(law)
    f0 = ref_law.force(xs, sc.params)
    close(k.force(xs), f0, np.max(np.abs(f0)))
    r0 = control.closed_loop_rhs(xs, sc.params, ref_law)
    close(k.rhs(xs), r0, np.max(np.abs(f0)) + np.max(np.abs(r0)))
    ref = potentials.lyapunov_breakdown(xs, sc.params)
    got = k.breakdown(xs)
    for key in ref:
        close(got[key], ref[key], max(abs(ref[key]), 1.0))


@pytest.mark.parametrize(
    "law, options",
    [
        ("exact", {}),
        ("paper", {}),
        ("relative", {}),
        ("exact", {"avoid_other_platforms": True}),
    ],
)
def test_threaded_row_sums_are_the_serial_bits(law, options):
    """Without a cut, from ROWS_THREADED_MIN_N pairs and with more than one numba thread,
    Kernels.rhs takes the row sums from threaded._pair_rows_par: each row is the serial
    kernel's own arithmetic, so the RHS is the serial one to the last bit, on 1 or 2 threads."""
    import numba

    from uavland.compiled.threaded import ROWS_THREADED_MIN_N

    sc = uavland.scenarios.random(ROWS_THREADED_MIN_N + 3, 3, seed=5, **options)
    x = perturbed_state(sc, seed=6)
    k = Kernels(sc.params, law)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        assert not k._threaded_rows()
        serial = k.rhs(x).copy()
        numba.set_num_threads(2)
        assert k._threaded_rows()
        threaded = k.rhs(x).copy()
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(threaded, serial)
    ref_law = control.get_law(law)
    r0 = control.closed_loop_rhs(x, sc.params, ref_law)
    close(threaded, r0, np.max(np.abs(r0)))


def test_norms_is_numpys_norm():
    """state.norms: the same numbers as np.linalg.norm(v, axis=-1), bit for bit."""
    from uavland.model.state import norms

    v = np.random.default_rng(3).standard_normal((500, 4, 3)) * 10.0 ** np.arange(-3, 9, 3)[:, None]
    np.testing.assert_array_equal(norms(v), np.linalg.norm(v, axis=-1))
    assert norms(np.array([3.0, 4.0, 12.0])) == 13.0


def test_serial_verlet_scans_give_the_threaded_lists():
    """verlet_lists(..., threaded=False) (the serial models' event lists): the same arrays."""
    from uavland.compiled.pairs import verlet_lists

    rng = np.random.default_rng(5)
    n = 500
    uav = rng.uniform(0, 40.0, size=(n, 3))  # crowded: the scan buffers refill
    platform = rng.uniform(0, 60.0, size=(n, 3))
    a = verlet_lists(uav, platform, 9.0, threaded=True)
    b = verlet_lists(uav, platform, 9.0, threaded=False)
    for u, v in zip(a, b, strict=True):
        np.testing.assert_array_equal(u, v)
    assert all(len(u) > 100 for u in a)


# 1: as built (UAVs high above the platforms: wider lists for their gaps); 4: wider lists for
# every kind; 400: every pair beyond the widest list, so all pairs
@pytest.mark.parametrize("spread", [1.0, 4.0, 400.0])
def test_listed_diagnostic_gaps_equal_all_pairs(spread):
    """Without a cut and n > 64 each sample's pair gaps come from cell lists that provably
    hold the smallest: the same numbers as the all-pairs diagnostics, bit for bit."""
    from uavland.compiled.gaps import _diagnostics

    sc = uavland.scenarios.random(70, 3, seed=2)
    k = Kernels(sc.params, "exact")
    x0 = sc.initial_state()
    rng = np.random.default_rng(6)
    Y = np.stack([x0 + rng.normal(0.0, 0.3, x0.size) for _ in range(3)])
    if spread > 1.0:  # stretch the horizontal positions about the origin (all pairs > 50 m)
        Y = Y.reshape(3, 70, 4, 3)
        Y[:, :, ::2, :2] *= spread
        Y = Y.reshape(3, -1)
    got = k.diagnostics(Y)
    want = _diagnostics(Y, k.n, k.code, k.delta, *k._args, k._all, k.cut, k._all_cross)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    assert np.all(np.isfinite(got[3][:, [2, 5, 6]]))


def test_fast_body_fields_match_the_body_field():
    """The threaded RHS's wall and obstacle sums (vectorised obstacle loop, branch-free walls):
    the same A and force as _body_field, to rounding, for UAV and platform rows near walls
    and obstacles, whatever block of rows a call covers."""
    from uavland.compiled.forces import _body_field, _body_fields_fast

    rng = np.random.default_rng(9)
    n, q = 40, 13
    eta = np.array([300.0, 200.0, 120.0])
    oc = rng.uniform(40.0, 160.0, (q, 3))
    ro = rng.uniform(5.0, 15.0, q)
    x = rng.uniform(-1.0, 1.0, 12 * n)
    for i in range(n):
        for off in (0, 6):
            while True:
                p = rng.uniform([2.0, 2.0, 2.0], eta - 2.0)
                if np.min(np.linalg.norm(oc - p, axis=1) - ro) > 2.0:
                    break
            x[12 * i + off : 12 * i + off + 3] = p
    rp, rv = np.full(n, 1.0), np.full(n, 1.5)
    be, ga = rng.uniform(0.5, 3.0, (n, 6)), rng.uniform(0.5, 3.0, (n, 6))
    al, vs = rng.uniform(0.5, 3.0, (n, q)), rng.uniform(0.5, 3.0, (n, q))
    G = rng.uniform(1.0, 1e4, 2 * n)
    centres = tuple(oc[:, k].copy() for k in range(3))
    got = np.full((2 * n, 4), np.nan)
    for r0, r1 in ((0, 7), (7, 2 * n)):
        _body_fields_fast(x, n, r0, r1, rp, rv, eta, *centres, ro, be, ga, al, vs, G, got)
    for row in range(2 * n):
        i, body = row % n, row // n
        args = (
            (rp[i], eta, oc, ro, be[i], al[i]) if body == 0 else (rv[i], eta, oc, ro, ga[i], vs[i])
        )
        want = np.array(_body_field(x, 12 * i + 6 * body, *args, G[row], False)[:4])
        assert np.max(np.abs(got[row] - want)) <= ROUNDING * np.max(np.abs(want)), row


@pytest.mark.parametrize("n", [7, 1001])
def test_two_largest_moves_is_the_sum_of_the_two_largest_displacements(n):
    """The serial check and its threaded twin (fixed blocks of bodies, then merged): the sum
    of the two largest centre displacements, the same number from both; also with the two
    largest in one block, and with a tie."""
    from uavland.compiled.pairs import _two_largest_moves, _two_largest_moves_par

    rng = np.random.default_rng(4)
    ref = rng.normal(size=12 * n)
    for case in ("random", "one block", "tie"):
        x = ref + rng.normal(size=12 * n)
        if case == "one block":
            x[0:3] += 50.0  # UAV 0 and platform 0: both in the first block
            x[6:9] -= 40.0
        elif case == "tie":
            x[12 * (n - 1) : 12 * (n - 1) + 3] = ref[12 * (n - 1) : 12 * (n - 1) + 3] + 30.0
            x[6:9] = ref[6:9] + 30.0
        blocks = (x - ref).reshape(n, 4, 3)
        moves = np.linalg.norm(np.concatenate([blocks[:, 0], blocks[:, 2]]), axis=1)
        top = np.sort(moves)[-2:]  # centres only
        assert _two_largest_moves(x, ref) == pytest.approx(top.sum(), rel=1e-14)
        assert _two_largest_moves_par(x, ref) == _two_largest_moves(x, ref)
    assert _two_largest_moves(ref, ref) == 0.0 == _two_largest_moves_par(ref, ref)


def test_filled_pair_gains_are_the_gathered_ones():
    from uavland.compiled.pairs import off_diagonal_value

    sc = uavland.scenarios.random(40, 5, seed=1, avoid_other_platforms=True)
    filled = Kernels(sc.params, interaction_radius=60.0)
    assert filled._gain_values == [5.0, 5.0, 5.0]  # Table I's zeta, psi; kappa's default
    gathered = Kernels(sc.params, interaction_radius=60.0)
    gathered._gain_values = [np.nan] * 3
    x = sc.initial_state()
    a, b = filled.pairs(x), gathered.pairs(x)
    assert len(a) == len(b) == 8  # with the CROSS slots
    for slot_a, slot_b in zip(a, b, strict=True):
        np.testing.assert_array_equal(slot_a, slot_b)
    np.testing.assert_array_equal(filled.rhs(x), gathered.rhs(x))
    # only the off-diagonal entries count; one different entry turns the fill off
    m = np.full((4, 4), 2.5)
    m[np.diag_indices(4)] = 0.0
    assert off_diagonal_value(m) == 2.5
    m[3, 1] = 2.0
    assert np.isnan(off_diagonal_value(m))
    assert np.isnan(off_diagonal_value(np.zeros((1, 1))))


@pytest.mark.parametrize("name", ["paper", "paper-realizable", "overfly"])
def test_every_model_array_is_read_only(name):
    """numba types read-only and writable arrays apart: one writable model array (a shaped
    scenario's target rows were) makes every kernel taking it compile a second time."""
    scenario = uavland.scenarios.get(name)
    model = Kernels(scenario.params, "exact")
    writable = [k for k, a in model._args._asdict().items() if a.flags.writeable]
    assert writable == []
    assert (scenario.params.attraction is not None) == (name == "paper-realizable")
