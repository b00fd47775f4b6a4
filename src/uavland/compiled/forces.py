"""The law's f and the closed-loop RHS on one thread; L and its breakdown come with f.

L's parts are the 9 of ``BREAKDOWN_KEYS``: the two attractions, the six families of eq. (14)
(index 2 + 3 body + {0 walls, 1 obstacles, 2 pairs}) and, at index 8, the avoid_other_platforms
terms Gp_i kappa_ij / Mpv_ij (zero with the option off, the paper).
"""

from __future__ import annotations

import numpy as np

from uavland.compiled.allpairs import (
    _VECTOR,
    NO_ROWS,
    ROW_SUM_MIN_N,
    _add_pair_rows,
    _pair_forces_all,
    _pair_forces_rows,
)
from uavland.compiled.bundles import (
    PLATFORM,
    PLATFORM_GAIN,
    PSI_T,
    UAV,
    UAV_GAIN,
    ZETA_T,
    cross_slots,
)
from uavland.compiled.cut import _pair_phi
from uavland.compiled.huber import _shape_owner
from uavland.compiled.jit import inline, jit, njit


# -- force (the law's f) -------------------------------------------------------------------------
@jit
def _pair_forces(x, n, law, body, radius, pl, cut, G, A, f, parts):
    """Pair terms of one kind (body 0: UAVs with zeta, 1: platforms with psi), in place.

    pl = (UAV pairs (K, 2) i < j, their gains (K, 2) = (zeta_ij, zeta_ji), platform pairs
    (K', 2), their gains (psi_ij, psi_ji), ...): see :meth:`Kernels.pairs`.

    Adds to A (the owner's avoidance sum, weight of its G gradient), to the forces f
    (2 n, 3) and to parts[4 + 3 body] (the family's share of L).
    """
    off = 6 * body
    row = n * body
    mult = 1.0 if law == 0 else 2.0
    no_cut = cut[1] <= 0.0
    total = 0.0
    pairs = pl[UAV] if body == 0 else pl[PLATFORM]
    gain = pl[UAV_GAIN] if body == 0 else pl[PLATFORM_GAIN]
    K = pairs.shape[0]
    for k in range(K):
        i = pairs[k, 0]
        j = pairs[k, 1]
        bi = 12 * i + off
        bj = 12 * j + off
        d0 = x[bi] - x[bj]
        d1 = x[bi + 1] - x[bj + 1]
        d2 = x[bi + 2] - x[bj + 2]
        reach = radius[i] + radius[j]
        reach2 = reach * reach
        M = 0.5 * (d0 * d0 + d1 * d1 + d2 * d2 - reach2)
        if no_cut:
            phi = 1.0 / M
            dphi = -phi * phi
        else:
            phi, dphi, _ = _pair_phi(M, reach2, cut[0], cut[1])
            if phi == 0.0 and dphi == 0.0:
                continue
        cij = gain[k, 0]
        cji = gain[k, 1]
        A[i] += cij * phi
        A[j] += cji * phi
        total += (cij * G[i] + cji * G[j]) * phi
        bij = cij * G[i] * dphi  # the H-gradient weight of term ij (times m for the paper law)
        bji = cji * G[j] * dphi
        if law == 0:
            wi = bij + bji
            wj = wi
        else:
            wi = mult * bij
            wj = mult * bji
        f[row + i, 0] += wi * d0
        f[row + i, 1] += wi * d1
        f[row + i, 2] += wi * d2
        f[row + j, 0] -= wj * d0
        f[row + j, 1] -= wj * d1
        f[row + j, 2] -= wj * d2
    parts[4 + 3 * body] += total


@inline
def _cross_term(x, law, i, j, c, reach, G_i, cut):
    """The avoid_other_platforms term c Gp_i phi(Mpv_ij) of UAV i against platform j != i
    (not the paper): (c phi, w, d0, d1, d2) with Delta = p_i - v_j = (d0, d1, d2) and w the
    weight of the H gradient, f_UAV i += w Delta (times m = 2 for the printed law, which
    pushes the owner only) and, for the exact law, f_platform j -= w Delta. phi = 0 and w = 0
    beyond the cut."""
    bi = 12 * i
    bj = 12 * j + 6
    d0 = x[bi] - x[bj]
    d1 = x[bi + 1] - x[bj + 1]
    d2 = x[bi + 2] - x[bj + 2]
    reach2 = reach * reach
    M = 0.5 * (d0 * d0 + d1 * d1 + d2 * d2 - reach2)
    phi, dphi, _ = _pair_phi(M, reach2, cut[0], cut[1])
    w = c * G_i * dphi
    if law != 0:
        w *= 2.0
    return c * phi, w, d0, d1, d2


@jit
def _cross_forces(x, n, law, rp, rv, cross, gain, cut, Gp, Ap, f, parts):
    """The avoid_other_platforms terms Gp_i kappa_ij phi(Mpv_ij) of the pairs cross (K, 2)
    with gains (K,) (a pair list's CROSS slots), in place: their share of Ap (the weight of
    Gp_i's gradient), of f (UAV i, and for the exact law platform j) and parts[8]."""
    total = 0.0
    for k in range(cross.shape[0]):
        i = cross[k, 0]
        j = cross[k, 1]
        cphi, w, d0, d1, d2 = _cross_term(x, law, i, j, gain[k], rp[i] + rv[j], Gp[i], cut)
        Ap[i] += cphi
        total += cphi * Gp[i]
        f[i, 0] += w * d0
        f[i, 1] += w * d1
        f[i, 2] += w * d2
        if law == 0:
            f[n + j, 0] -= w * d0
            f[n + j, 1] -= w * d1
            f[n + j, 2] -= w * d2
    parts[8] += total


@jit
def _force(x, n, law, rp, rv, tgt, eta, oc, ro, beta, gamma, alpha, vs, zeta, psi, pairs, cut):
    """f (2 n, 3) of the law (0 exact, 1 paper) at state x (12 n,); also L's parts (9,).

    ``pairs`` (K, 2) are the unordered pairs that interact (all of them without a cut);
    ``cut`` = (R_in^2, R^2), both <= 0 for no cut.
    """
    return force_parts(
        x, n, law, rp, rv, tgt, eta, oc, ro, beta, gamma, alpha, vs, zeta, psi, pairs, cut, True,
        NO_ROWS,
    )  # fmt: skip


@inline
def _owner_terms(x, i, rp, rv, tgt, e, d, Gp, Gv):
    """Pair i's landing offset e[i], target offset d[i], Gp[i], Gv[i] (written in place);
    returns the two attraction parts of L: (Gp_i + |v_uav|^2 / 2, Gv_i + |v_platform|^2 / 2)."""
    b = 12 * i
    g1 = 0.0
    g2 = 0.0
    k1 = 0.0
    k2 = 0.0
    for a in range(3):
        e[i, a] = x[b + a] - x[b + 6 + a]
    e[i, 2] -= rv[i] + rp[i]
    for a in range(3):
        d[i, a] = x[b + 6 + a] - tgt[i, a]
        g1 += e[i, a] * e[i, a]
        g2 += d[i, a] * d[i, a]
        k1 += x[b + 3 + a] * x[b + 3 + a]
        k2 += x[b + 9 + a] * x[b + 9 + a]
    Gp[i] = 0.5 * g1
    Gv[i] = 0.5 * g2
    if (
        tgt.shape[1] > 3
    ):  # attraction shaping (uavland.scenario.attraction): tgt[i, 3:7] = w, R, w, R
        _shape_owner(tgt, i, e, d, Gp, Gv)
        return Gp[i] + 0.5 * k1, Gv[i] + 0.5 * k2
    return 0.5 * (g1 + k1), 0.5 * (g2 + k2)


@inline
def _body_field(x, base, r, eta, oc, ro, wall_gain, obstacle_gain, G, with_parts):
    """Walls (eq. 8, 9) and obstacles (eq. 10, 11) acting on one body: position
    x[base:base + 3], radius r, its gains wall_gain (6,) and obstacle_gain (q,), its owner's G.
    Returns (A, f0, f1, f2, wall share of L, obstacle share of L).

    A is the body's avoidance sum (the weight of its G gradient), f its force from the H
    gradients; the shares of L are computed only when with_parts (a division per term)."""
    q = oc.shape[0]
    A = 0.0
    wall_share = 0.0
    obstacle_share = 0.0
    p0 = x[base]
    p1 = x[base + 1]
    p2 = x[base + 2]
    f0 = 0.0
    f1 = 0.0
    f2 = 0.0
    # walls: W = x_a - r or eta_a - x_a - r, dW = +-unit
    for s in range(6):
        a = s % 3
        c = wall_gain[s]
        pa = p0 if a == 0 else (p1 if a == 1 else p2)
        if s < 3:
            H = pa - r
            sg = 1.0
        else:
            H = eta[a] - pa - r
            sg = -1.0
        inv = 1.0 / H  # one division a term
        A += c * inv
        t = c * G * inv * inv * sg
        if a == 0:
            f0 -= t
        elif a == 1:
            f1 -= t
        else:
            f2 -= t
        if with_parts:
            wall_share += c * G / H
    # obstacles
    for o in range(q):
        c = obstacle_gain[o]
        t0 = p0 - oc[o, 0]
        t1 = p1 - oc[o, 1]
        t2 = p2 - oc[o, 2]
        h2 = 0.0
        h2 += t0 * t0
        h2 += t1 * t1
        h2 += t2 * t2
        reach = r + ro[o]
        H = 0.5 * (h2 - reach * reach)
        inv = 1.0 / H
        A += c * inv
        w = c * G * inv * inv
        f0 -= w * t0
        f1 -= w * t1
        f2 -= w * t2
        if with_parts:
            obstacle_share += c * G / H
    return A, f0, f1, f2, wall_share, obstacle_share


@njit(**_VECTOR)
def _body_fields_fast(x, n, r0, r1, rp, rv, eta, ocx, ocy, ocz, ro, be, ga, al, vs, G, out):
    """(A, f0, f1, f2) of :func:`_body_field` (no shares of L) for the body rows r0 <= row < r1
    (row < n: UAV row, else platform row - n) into out (2 n, 4), with the obstacle sum in a
    loop the compiler vectorises (obstacle centres as three arrays ocx, ocy, ocz (q,)) and
    the walls without branches. Equal to it to rounding (another order of additions); each
    row's numbers do not depend on r0, r1. The threaded RHS's, one call per block of rows
    (not inlined: it keeps its own fastmath flags; numba would give it the caller's)."""
    for row in range(r0, r1):
        i = row % n
        if row < n:
            base, r, wg, og = 12 * i, rp[i], be[i], al[i]
        else:
            base, r, wg, og = 12 * i + 6, rv[i], ga[i], vs[i]
        Gi = G[row]
        p0 = x[base]
        p1 = x[base + 1]
        p2 = x[base + 2]
        A = 0.0
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        for o in range(ocx.shape[0]):
            c = og[o]
            t0 = p0 - ocx[o]
            t1 = p1 - ocy[o]
            t2 = p2 - ocz[o]
            reach = r + ro[o]
            inv = 1.0 / (0.5 * (t0 * t0 + t1 * t1 + t2 * t2 - reach * reach))
            A += c * inv
            w = c * Gi * inv * inv
            f0 -= w * t0
            f1 -= w * t1
            f2 -= w * t2
        # walls: H = x_a - r (gain wg[a]) and eta_a - x_a - r (gain wg[a + 3])
        l0 = 1.0 / (p0 - r)
        l1 = 1.0 / (p1 - r)
        l2 = 1.0 / (p2 - r)
        h0 = 1.0 / (eta[0] - p0 - r)
        h1 = 1.0 / (eta[1] - p1 - r)
        h2 = 1.0 / (eta[2] - p2 - r)
        A += wg[0] * l0 + wg[1] * l1 + wg[2] * l2 + wg[3] * h0 + wg[4] * h1 + wg[5] * h2
        out[row, 0] = A
        out[row, 1] = f0 - Gi * (wg[0] * l0 * l0 - wg[3] * h0 * h0)
        out[row, 2] = f1 - Gi * (wg[1] * l1 * l1 - wg[4] * h1 * h1)
        out[row, 3] = f2 - Gi * (wg[2] * l2 * l2 - wg[5] * h2 * h2)


@inline
def _owner_force(x, i, n, law, e, d, Ap, Av, f):
    """Adds the G-gradient terms of pair i (weights 1 + A) to f[i] and f[n + i]."""
    b = 12 * i
    for a in range(3):
        f[i, a] += e[i, a] * (1.0 + Ap[i])
        f[n + i, a] += d[i, a] * (1.0 + Av[i]) - e[i, a]
        if law == 0:
            f[n + i, a] -= e[i, a] * Ap[i]
        else:
            f[n + i, a] -= (x[b + a] - x[b + 6 + a]) * Ap[i]


@inline
def force_with_work(n):
    """The work arrays of :func:`force_parts_into`, which overwrites all nine: (f (2 n, 3),
    L's parts (9,), Ap, Av, Gp, Gv (n,), e, d (n, 3), the all-pairs terms' scratch (6, n)).
    A caller that evaluates the force at many states (the diagnostics, CVODE's RHS callback,
    the sampled loop) makes them once: small allocations cost more than the force itself at
    Table I's size (docs/performance.md)."""
    return (
        np.empty((2 * n, 3)), np.empty(9), np.empty(n), np.empty(n), np.empty(n), np.empty(n),
        np.empty((n, 3)), np.empty((n, 3)), np.empty((6, n)),
    )  # fmt: skip


@jit
def force_parts(
    x, n, law, rp, rv, tgt, eta, oc, ro, beta, gamma, alpha, vs, zeta, psi, pairs, cut, with_parts,
    rows,
):  # fmt: skip
    """:func:`_force`; with_parts False skips the wall and obstacle shares of L's parts (a
    division per term the RHS does not need; f is bitwise the same either way). rows (2, n, 4):
    the all-pairs row sums of both kinds when already computed (``threaded._pair_rows_par``,
    the same numbers as ``allpairs._pair_row``'s), else :data:`NO_ROWS` (shape (2, 0, 4))."""
    work = force_with_work(n)
    force_parts_into(
        x, n, law, rp, rv, tgt, eta, oc, ro, beta, gamma, alpha, vs, zeta, psi, pairs, cut,
        with_parts, rows, work,
    )  # fmt: skip
    return work[0], work[1]


@inline
def force_parts_into(
    x, n, law, rp, rv, tgt, eta, oc, ro, beta, gamma, alpha, vs, zeta, psi, pairs, cut, with_parts,
    rows, work,
):  # fmt: skip
    """:func:`force_parts` into the arrays ``work`` of :func:`force_with_work` (f and L's parts
    are work[0] and work[1]; all nine are overwritten). Inlined at numba level: a call with
    these twenty arrays made Table I's RHS 25 % slower (1.3 -> 1.64 us)."""
    f, parts, Ap, Av, Gp, Gv, e, d, scratch = work
    f[:, :] = 0.0
    parts[:] = 0.0
    Ap[:] = 0.0
    Av[:] = 0.0
    for i in range(n):
        uav_part, platform_part = _owner_terms(x, i, rp, rv, tgt, e, d, Gp, Gv)
        parts[0] += uav_part
        parts[1] += platform_part
    for i in range(n):
        for body in range(2):
            if body == 0:
                field = _body_field(
                    x, 12 * i, rp[i], eta, oc, ro, beta[i], alpha[i], Gp[i], with_parts
                )
            else:
                field = _body_field(
                    x, 12 * i + 6, rv[i], eta, oc, ro, gamma[i], vs[i], Gv[i], with_parts
                )
            A, f0, f1, f2, ws, os = field
            row = i + n * body
            f[row, 0] = f0
            f[row, 1] = f1
            f[row, 2] = f2
            if body == 0:
                Ap[i] += A
            else:
                Av[i] += A
            parts[2 + 3 * body] += ws
            parts[3 + 3 * body] += os
    # pairs (eq. 12, 13): term ij is zeta_ij Gp_i phi(Mp_ij), owned by i
    if cut[1] <= 0.0:  # no cut: every pair interacts (the paper); ZETA_T, PSI_T: gain^T
        if n >= ROW_SUM_MIN_N and rows.shape[1] == n:
            _add_pair_rows(rows[0], n, 0, Gp, Ap, f, parts)
            _add_pair_rows(rows[1], n, 1, Gv, Av, f, parts)
        elif n >= ROW_SUM_MIN_N:
            _pair_forces_rows(x, n, law, 0, rp, zeta, pairs[ZETA_T], Gp, Ap, f, parts)
            _pair_forces_rows(x, n, law, 1, rv, psi, pairs[PSI_T], Gv, Av, f, parts)
        else:
            _pair_forces_all(x, n, law, 0, rp, zeta, pairs[ZETA_T], Gp, Ap, f, parts, scratch)
            _pair_forces_all(x, n, law, 1, rv, psi, pairs[PSI_T], Gv, Av, f, parts, scratch)
    else:
        _pair_forces(x, n, law, 0, rp, pairs, cut, Gp, Ap, f, parts)
        _pair_forces(x, n, law, 1, rv, pairs, cut, Gv, Av, f, parts)
    # avoid_other_platforms (not the paper): UAV i against platform j != i; with the option off
    # the list has no such slots and this is compiled away (bundles.cross_slots)
    cross, kappa = cross_slots(pairs)
    if cross.shape[0] > 0:
        _cross_forces(x, n, law, rp, rv, cross, kappa, cut, Gp, Ap, f, parts)
    for i in range(n):
        _owner_force(x, i, n, law, e, d, Ap, Av, f)


@inline
def rhs_row(x, out, i, n, delta, f):
    """dx/dt of pair i from its forces f[i], f[n + i]."""
    b = 12 * i
    for a in range(3):
        out[b + a] = x[b + 3 + a]
        out[b + 6 + a] = x[b + 9 + a]
        out[b + 3 + a] = -(delta[i, a] * x[b + 3 + a] + f[i, a])
        out[b + 9 + a] = -(delta[n + i, a] * x[b + 9 + a] + f[n + i, a])


# -- the relative law (code 2): the exact gradient g, assembled into its own closed loop ----------
@inline
def rhs_row_relative(x, out, i, n, delta, g):
    """dx/dt of pair i under the relative law from the exact gradient g[i] = dP/dp_i,
    g[n + i] = dP/dv_i: sigma_v = -(delta_v w + g_v + g_p), sigma_p = sigma_v - delta_p (u - w)
    - g_p (:class:`uavland.model.control.RelativeLaw`)."""
    b = 12 * i
    for a in range(3):
        u = x[b + 3 + a]
        w = x[b + 9 + a]
        sigma_v = -(delta[n + i, a] * w + g[n + i, a] + g[i, a])
        out[b + a] = u
        out[b + 6 + a] = w
        out[b + 3 + a] = sigma_v - delta[i, a] * (u - w) - g[i, a]
        out[b + 9 + a] = sigma_v


@jit
def relative_kinetic(x, n, parts):
    """L's parts (9,) -> L_rel's: uav_attraction's 1/2 |u|^2 becomes 1/2 |u - w|^2 (in place)."""
    s = 0.0
    for i in range(n):
        for a in range(3):
            u = x[12 * i + 3 + a]
            w = x[12 * i + 9 + a]
            s += 0.5 * w * (w - 2.0 * u)  # 1/2 |u - w|^2 - 1/2 |u|^2
    parts[0] += s


@jit
def rhs_into(x, out, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pairs, cut):
    _rhs_into_rows(
        x, out, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pairs, cut, NO_ROWS
    )


@jit
def _rhs_into_rows(
    x, out, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pairs, cut, rows
):
    """:func:`rhs_into` with the all-pairs row sums given (see :func:`force_parts`)."""
    work = force_with_work(n)
    rhs_into_work(
        x, out, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pairs, cut, rows,
        work,
    )  # fmt: skip


@inline
def rhs_into_work(
    x, out, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pairs, cut, rows, work
):
    """:func:`_rhs_into_rows` with the force's arrays given (:func:`force_with_work`; CVODE's
    compiled RHS callback keeps one set for the whole run)."""
    relative = law == 2
    law = 0 if relative else law  # the relative law is assembled from the exact gradient
    force_parts_into(
        x, n, law, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pairs, cut, False, rows, work
    )
    f = work[0]
    for i in range(n):
        if relative:
            rhs_row_relative(x, out, i, n, delta, f)
        else:
            rhs_row(x, out, i, n, delta, f)
