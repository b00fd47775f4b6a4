"""Gradient, Hessian and Jacobian of the model against finite differences.

Central differences with step h have error ~ h^2 |f'''| / 6 + eps |f| / h. The bound used here is
estimated, not guessed: the difference between the central differences at h and h/2 measures the
truncation error (it is 3/4 of the error at h), and eps |f| / h bounds the rounding; an analytic
derivative that is wrong by more than a few times that bound fails.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import grid_scenario, perturbed_state

from uavland.model import control, potentials
from uavland.model.jacobian import closed_loop_jacobian
from uavland.model.state import unpack

EPS = np.finfo(float).eps
SAFETY = 10.0


def position_slots(x):
    """(slot, i, axis) for every position coordinate, in body order (UAVs, then platforms)."""
    n = unpack(x).uav_pos.shape[0]
    return [(slot, i, a) for slot in (0, 2) for i in range(n) for a in range(3)]


def central(f, x, index, h):
    xp, xm = x.copy(), x.copy()
    xp[index] += h
    xm[index] -= h
    return (f(xp) - f(xm)) / (2 * h)


def fd_derivative(f, x, index, scale):
    """Central difference at h and h/2, and an error bound for the finer one."""
    h = 1e-4 * scale
    d1 = central(f, x, index, h)
    d2 = central(f, x, index, h / 2)
    fx = np.abs(f(x))
    bound = SAFETY * (np.abs(d1 - d2) + EPS * (fx + 1.0) / (h / 2))
    return d2, bound


def flat_index(x, slot, i, axis):
    n = unpack(x).uav_pos.shape[0]
    return np.ravel_multi_index((i, slot, axis), (n, 4, 3))


CASES = [(1, False), (1, True), (2, False), (2, True), (5, False), (5, True)]


@pytest.mark.parametrize(("n", "obstacles"), CASES)
def test_gradient_matches_finite_differences(n, obstacles):
    scenario = grid_scenario(n, obstacles)
    params = scenario.params
    x = perturbed_state(scenario)
    grad = potentials.gradient(x, params)
    for body, (slot, i, axis) in enumerate(position_slots(x)):
        k = flat_index(x, slot, i, axis)
        fd, bound = fd_derivative(lambda z: potentials.potential(z, params), x, k, 1.0)
        assert abs(grad[body // 3, axis] - fd) <= bound, (slot, i, axis)


def test_gradient_matches_finite_differences_table1(paper):
    params = paper.params
    x = perturbed_state(paper)
    grad = potentials.gradient(x, params)
    for body, (slot, i, axis) in enumerate(position_slots(x)):
        k = flat_index(x, slot, i, axis)
        fd, bound = fd_derivative(lambda z: potentials.potential(z, params), x, k, 1.0)
        assert abs(grad[body // 3, axis] - fd) <= bound


@pytest.mark.parametrize("law_name", ["exact", "paper"])
@pytest.mark.parametrize(("n", "obstacles"), [(1, True), (2, True), (5, True), (5, False)])
def test_force_jacobian_matches_finite_differences(law_name, n, obstacles):
    scenario = grid_scenario(n, obstacles)
    params = scenario.params
    law = control.get_law(law_name)
    x = perturbed_state(scenario)
    jac = law.force_jacobian(x, params)  # (2n, 2n, 3, 3)
    for col, (slot, i, axis) in enumerate(position_slots(x)):
        k = flat_index(x, slot, i, axis)
        fd, bound = fd_derivative(lambda z: law.force(z, params), x, k, 1.0)
        analytic = jac[:, col // 3, :, axis]
        assert np.all(np.abs(analytic - fd) <= bound), (law_name, slot, i, axis)


def test_exact_hessian_is_symmetric(paper):
    x = perturbed_state(paper)
    hess = potentials.hessian(x, paper.params)
    scale = np.max(np.abs(hess))
    np.testing.assert_allclose(hess, hess.transpose(1, 0, 3, 2), rtol=0, atol=64 * EPS * scale)


@pytest.mark.parametrize("law_name", ["exact", "paper"])
def test_closed_loop_jacobian_matches_finite_differences(law_name):
    scenario = grid_scenario(2, True)
    params = scenario.params
    law = control.get_law(law_name)
    x = perturbed_state(scenario)
    jac = closed_loop_jacobian(x, params, law)
    for k in range(x.size):
        fd, bound = fd_derivative(lambda z: control.closed_loop_rhs(z, params, law), x, k, 1.0)
        assert np.all(np.abs(jac[:, k] - fd) <= bound), k


def test_breakdown_adds_up_to_lyapunov(paper):
    x = perturbed_state(paper)
    parts = potentials.lyapunov_breakdown(x, paper.params)
    total = potentials.lyapunov(x, paper.params)
    assert set(parts) == {"uav_attraction", "platform_attraction", *potentials.FAMILIES}
    assert abs(sum(parts.values()) - total) <= 16 * EPS * total


def test_lyapunov_of_table1_initial_state_by_hand(paper):
    """L(x0) of Table I from the formulas of eq. (4)-(14) written out separately."""
    p = np.array([[30, 20, 100], [10, 100, 100]], float)
    v = np.array([[30, 20, 10], [20, 100, 10]], float)
    tau = np.array([[200, 130, 10], [200, 40, 10]], float)
    obst = np.array([[150, 100, 21], [80, 80, 21]], float)
    eta = np.array([210, 150, 120], float)
    rp, rv, ro = 1.0, 4.0, 20.0
    total = 0.0
    for i in range(2):
        e = p[i] - v[i] - np.array([0, 0, rv + rp])
        Gp = 0.5 * e @ e
        Gv = 0.5 * (v[i] - tau[i]) @ (v[i] - tau[i])
        Wp = np.concatenate([p[i] - rp, eta - p[i] - rp])
        Wv = np.concatenate([v[i] - rv, eta - v[i] - rv])
        Fp = 0.5 * (np.sum((p[i] - obst) ** 2, axis=1) - (rp + ro) ** 2)
        Fv = 0.5 * (np.sum((v[i] - obst) ** 2, axis=1) - (rv + ro) ** 2)
        j = 1 - i
        Mp = 0.5 * (np.sum((p[i] - p[j]) ** 2) - (2 * rp) ** 2)
        Mv = 0.5 * (np.sum((v[i] - v[j]) ** 2) - (2 * rv) ** 2)
        total += Gp + Gv  # velocities are zero
        total += Gp * (np.sum(10 / Wp) + 5 / Mp + np.sum(100 / Fp))
        total += Gv * (5 / Mv + np.sum(100 / Fv) + np.sum(10 / Wv))
    got = potentials.lyapunov(paper.initial_state(), paper.params)
    assert abs(got - total) <= 64 * EPS * total


def test_paper_law_differs_from_gradient_exactly_as_documented():
    """docs/model.md: printed law = gradient + pair-term reweighting + platform-z offset term."""
    scenario = grid_scenario(3, True)
    params = scenario.params
    x = perturbed_state(scenario)
    s = unpack(x)
    n = params.n
    p, v = np.array(s.uav_pos), np.array(s.platform_pos)
    aux = potentials.auxiliary(p, v, params)
    grad = potentials.gradient(x, params)
    printed = control.PaperLaw().force(x, params)

    expected = np.zeros_like(grad)
    # (1) pair terms: the printed law pushes i with 2 Gp_i zeta / M^2, the gradient with
    #     (Gp_i zeta_ij + Gp_j zeta_ji) / M^2.
    for offset, pos, G, gain, radius in (
        (0, p, aux.Gp, params.zeta, params.uav_radius),
        (n, v, aux.Gv, params.psi, params.platform_radius),
    ):
        for i in range(n):
            for j in range(n):
                if i == j:
                    continue
                d = pos[i] - pos[j]
                M = 0.5 * (d @ d - (radius[i] + radius[j]) ** 2)
                exact_w = (G[i] * gain[i, j] + G[j] * gain[j, i]) / M**2
                printed_w = 2 * G[i] * gain[i, j] / M**2
                expected[offset + i] += (printed_w - exact_w) * d
    # (2) platform z: the printed f_i6 lacks Ap_i (rv_i + rp_i).
    fams = potentials.term_families(p, v, params)
    Ap = np.zeros(n)
    for fam in fams[:3]:
        np.add.at(Ap, fam.pair, fam.coef / fam.H)
    expected[n:, 2] += Ap * (params.platform_radius + params.uav_radius)

    scale = np.max(np.abs(grad))
    np.testing.assert_allclose(grad - printed, expected, rtol=0, atol=1e3 * EPS * scale)
    assert np.max(np.abs(expected)) > 1e6 * EPS * scale  # the difference is real, not rounding


def test_state_layout_round_trip():
    from uavland.model.state import pack

    rng = np.random.default_rng(3)
    parts = [rng.normal(size=(4, 3)) for _ in range(4)]
    x = pack(*parts)
    assert x.shape == (48,)
    for got, want in zip(unpack(x), parts, strict=True):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(x[:12], np.concatenate([p[0] for p in parts]))
