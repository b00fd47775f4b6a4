"""Compiled (numba, ``cache=True``) kernels of the model: RHS, L and its breakdown, Jacobian.

These compute exactly what :mod:`uavland.model.potentials`, :mod:`uavland.model.control` and
:mod:`uavland.model.jacobian` compute (tests compare the two to rounding); the numpy modules
stay the readable reference, these are what the solvers call.

Every term of eq. (14) is c * G * phi(H): G an owner auxiliary function (Gp_i or Gv_i), H an
avoidance function (W, F or M) and phi(H) = 1 / H. With an *interaction radius* (see
:class:`Kernels`) the pair terms use phi(M) = s(M) / M instead, where s is a C^5 (degree 11)
smoothstep falling from 1 to 0 as the centre distance of the two bodies goes from
``r_in = cut_start * R`` to ``R``, so L stays C^5 and the exact law is still its gradient.
That cut is a departure from the paper (docs/performance.md).

For one term the force (gradient) and its derivative, with slots X, Y over the bodies that G
and H depend on, are::

    f_X  += c phi dGp_X  + [X in hrow] m c G phi' dH_X
    J_XY += c phi d2G_XY + c phi' dGp_X dH_Y'
            + [X in hrow] m (c phi' dH_X dG_Y' + c G phi'' dH_X dH_Y' + c G phi' d2H_XY)

The exact law has dGp = dG, hrow = every slot, m = 1 (the Hessian of L). The printed law
(``PaperLaw``) has dGp = the printed platform weight (zp - zv instead of the landing offset),
hrow = the owner body only, m = 2 for pair terms (see :class:`uavland.model.control.PaperLaw`).

State layout (:mod:`uavland.model.state`): x[12 i + 0:3] uav_pos_i, 3:6 uav_vel_i,
6:9 platform_pos_i, 9:12 platform_vel_i. Body numbering as in potentials: UAV i -> i,
platform i -> n + i.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from uavland.model.potentials import FAMILIES
from uavland.scenario import Params

__all__ = [
    "Kernels",
    "LAW_CODES",
    "BREAKDOWN_KEYS",
    "neighbour_pairs",
    "block_inverse",
    "block_apply",
    "block_schur_factor",
    "block_schur_apply",
]

LAW_CODES = {"exact": 0, "paper": 1}

# The parts of L, in the order of potentials.lyapunov_breakdown.
BREAKDOWN_KEYS = ("uav_attraction", "platform_attraction", *FAMILIES)

# error_model="numpy": 1 / 0 gives inf (as numpy) instead of raising, e.g. at a contact.
# The collision root function is min(gap, EVENT_GAP_CAP) (metres): see Kernels.event_gap.
EVENT_GAP_CAP = 1.0
EVENT_SKIN = 10.0  # metres of Verlet skin for the event's pair list

_jit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")


# -- the pair cut ------------------------------------------------------------------------------
# inlined at numba level (bitwise the same; ~6% off the 10,000-pair RHS, whose pair loop calls it
# ~170,000 times)
@nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy", inline="always")
def _pair_phi(M, reach2, rc2_in, rc2):
    """phi(M), phi'(M), phi''(M) of a pair term; rc2 <= 0 means no cut (phi = 1 / M)."""
    if rc2 <= 0.0:
        inv = 1.0 / M
        return inv, -inv * inv, 2.0 * inv * inv * inv
    m1 = 0.5 * (rc2 - reach2)
    if M >= m1:  # beyond R (most listed pairs): no division
        return 0.0, 0.0, 0.0
    inv = 1.0 / M
    m0 = 0.5 * (rc2_in - reach2)
    if M <= m0:
        return inv, -inv * inv, 2.0 * inv * inv * inv
    w = m1 - m0
    t = (M - m0) / w
    u = 1.0 - t
    poly = 462.0 + t * (-1980.0 + t * (3465.0 + t * (-3080.0 + t * (1386.0 - 252.0 * t))))
    # powers by squaring, written out: bitwise what numba's t**6 etc. give, without the calls
    t2 = t * t
    v = t * u
    v2 = v * v
    v4 = v2 * v2
    s = 1.0 - (t2 * t2) * t2 * poly
    ds = -2772.0 * (v4 * v) / w
    dds = -13860.0 * v4 * (1.0 - 2.0 * t) / (w * w)
    phi = s * inv
    dphi = ds * inv - s * inv * inv
    ddphi = dds * inv - 2.0 * ds * inv * inv + 2.0 * s * inv * inv * inv
    return phi, dphi, ddphi


# -- neighbour list (cell list) ------------------------------------------------------------------
@_jit
def _cell_pairs(pos, radius_cut):
    """Unordered pairs (i < j) of rows of pos (m, 3) closer than radius_cut, via a cell list."""
    m = pos.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = pos[:, a].min()
        hi[a] = pos[:, a].max()
    dims = np.empty(3, dtype=np.int64)
    for a in range(3):
        dims[a] = max(1, int((hi[a] - lo[a]) / radius_cut) + 1)
    ncell = dims[0] * dims[1] * dims[2]
    cell = np.empty(m, dtype=np.int64)
    cx = np.empty((m, 3), dtype=np.int64)
    for i in range(m):
        for a in range(3):
            cx[i, a] = min(dims[a] - 1, int((pos[i, a] - lo[a]) / radius_cut))
        cell[i] = (cx[i, 0] * dims[1] + cx[i, 1]) * dims[2] + cx[i, 2]
    order = np.argsort(cell)
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(m):
        start[cell[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    r2 = radius_cut * radius_cut
    cap = 16 * m + 16
    out = np.empty((cap, 2), dtype=np.int64)
    k = 0
    for i in range(m):
        for dx in range(-1, 2):
            gx = cx[i, 0] + dx
            if gx < 0 or gx >= dims[0]:
                continue
            for dy in range(-1, 2):
                gy = cx[i, 1] + dy
                if gy < 0 or gy >= dims[1]:
                    continue
                for dz in range(-1, 2):
                    gz = cx[i, 2] + dz
                    if gz < 0 or gz >= dims[2]:
                        continue
                    c = (gx * dims[1] + gy) * dims[2] + gz
                    for s in range(start[c], start[c + 1]):
                        j = order[s]
                        if j <= i:
                            continue
                        d2 = 0.0
                        for a in range(3):
                            t = pos[i, a] - pos[j, a]
                            d2 += t * t
                        if d2 < r2:
                            if k == cap:
                                grown = np.empty((2 * cap, 2), dtype=np.int64)
                                grown[:k] = out[:k]
                                out = grown
                                cap *= 2
                            out[k, 0] = i
                            out[k, 1] = j
                            k += 1
    return out[:k].copy()


@_jit
def _all_pairs(m):
    out = np.empty((m * (m - 1) // 2, 2), dtype=np.int64)
    k = 0
    for i in range(m):
        for j in range(i + 1, m):
            out[k, 0] = i
            out[k, 1] = j
            k += 1
    return out


@_jit
def _max_move2(x, ref):
    """Largest squared displacement of any UAV or platform centre between states x and ref."""
    worst = 0.0
    for i in range(x.shape[0] // 12):
        for off in (0, 6):
            d2 = 0.0
            for a in range(3):
                t = x[12 * i + off + a] - ref[12 * i + off + a]
                d2 += t * t
            worst = max(worst, d2)
    return worst


@_jit
def _union_pairs(a, b, n):
    """Sorted unique rows of the two (K, 2) pair lists a, b (i < j < n)."""
    keys = np.empty(a.shape[0] + b.shape[0], dtype=np.int64)
    for k in range(a.shape[0]):
        keys[k] = a[k, 0] * n + a[k, 1]
    for k in range(b.shape[0]):
        keys[a.shape[0] + k] = b[k, 0] * n + b[k, 1]
    keys = np.unique(keys)
    out = np.empty((keys.shape[0], 2), dtype=np.int64)
    for k in range(keys.shape[0]):
        out[k, 0] = keys[k] // n
        out[k, 1] = keys[k] % n
    return out


@_jit
def _gather_gains(zeta, psi, idx):
    """(zeta_ij, zeta_ji) and (psi_ij, psi_ji) (K, 2) each of the pairs idx (K, 2)."""
    K = idx.shape[0]
    gu = np.empty((K, 2))
    gv = np.empty((K, 2))
    for k in range(K):
        i = idx[k, 0]
        j = idx[k, 1]
        gu[k, 0] = zeta[i, j]
        gu[k, 1] = zeta[j, i]
        gv[k, 0] = psi[i, j]
        gv[k, 1] = psi[j, i]
    return gu, gv


def neighbour_pairs(pos: np.ndarray, radius: float | None) -> np.ndarray:
    """Unordered index pairs (K, 2), i < j, of rows of pos (m, 3) closer than ``radius``.

    ``radius`` None: all m (m - 1) / 2 pairs.
    """
    pos = np.ascontiguousarray(pos, dtype=float)
    if radius is None:
        return _all_pairs(pos.shape[0])
    return _cell_pairs(pos, float(radius))


# -- force (the law's f) -------------------------------------------------------------------------
@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc", "contract"})
def _pair_forces_all(x, n, law, body, radius, gain, gainT, G, A, f, parts):
    """As :func:`_pair_forces` for every pair i < j without a cut, in a loop the compiler can
    vectorise: positions and gains are read contiguously (gainT[i, j] = gain[j, i])."""
    off = 6 * body
    row = n * body
    mult = 1.0 if law == 0 else 2.0
    px = np.empty(n)
    py = np.empty(n)
    pz = np.empty(n)
    for i in range(n):
        px[i] = x[12 * i + off]
        py[i] = x[12 * i + off + 1]
        pz[i] = x[12 * i + off + 2]
    fx = np.zeros(n)
    fy = np.zeros(n)
    fz = np.zeros(n)
    total = 0.0
    for i in range(n):
        xi, yi, zi, ri, Gi = px[i], py[i], pz[i], radius[i], G[i]
        ai = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        for j in range(i + 1, n):
            d0 = xi - px[j]
            d1 = yi - py[j]
            d2 = zi - pz[j]
            reach = ri + radius[j]
            M = 0.5 * (d0 * d0 + d1 * d1 + d2 * d2 - reach * reach)
            phi = 1.0 / M
            dphi = -phi * phi
            cij = gain[i, j]
            cji = gainT[i, j]
            ai += cij * phi
            A[j] += cji * phi
            total += (cij * Gi + cji * G[j]) * phi
            bij = cij * Gi * dphi
            bji = cji * G[j] * dphi
            if law == 0:
                wi = bij + bji
                wj = wi
            else:
                wi = mult * bij
                wj = mult * bji
            sx += wi * d0
            sy += wi * d1
            sz += wi * d2
            fx[j] -= wj * d0
            fy[j] -= wj * d1
            fz[j] -= wj * d2
        A[i] += ai
        fx[i] += sx
        fy[i] += sy
        fz[i] += sz
    for i in range(n):
        f[row + i, 0] += fx[i]
        f[row + i, 1] += fy[i]
        f[row + i, 2] += fz[i]
    parts[4 + 3 * body] += total


@_jit
def _pair_forces(x, n, law, body, radius, pl, cut, G, A, f, parts):
    """Pair terms of one kind (body 0: UAVs with zeta, 1: platforms with psi), in place.

    pl = (pairs (K, 2) i < j, UAV gains (K, 2) = (zeta_ij, zeta_ji), platform gains (K, 2)).

    Adds to A (the owner's avoidance sum, weight of its G gradient), to the forces f
    (2 n, 3) and to parts[4 + 3 body] (the family's share of L).
    """
    off = 6 * body
    row = n * body
    mult = 1.0 if law == 0 else 2.0
    no_cut = cut[1] <= 0.0
    total = 0.0
    pairs = pl[0]
    gain = pl[1] if body == 0 else pl[2]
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


@_jit
def _force(x, n, law, rp, rv, tgt, eta, oc, ro, beta, gamma, alpha, vs, zeta, psi, pairs, cut):
    """f (2 n, 3) of the law (0 exact, 1 paper) at state x (12 n,); also L's parts (8,).

    ``pairs`` (K, 2) are the unordered pairs that interact (all of them without a cut);
    ``cut`` = (R_in^2, R^2), both <= 0 for no cut.
    """
    return _force_parts(
        x, n, law, rp, rv, tgt, eta, oc, ro, beta, gamma, alpha, vs, zeta, psi, pairs, cut, True
    )


@_jit
def _force_parts(
    x, n, law, rp, rv, tgt, eta, oc, ro, beta, gamma, alpha, vs, zeta, psi, pairs, cut, with_parts
):
    """:func:`_force`; with_parts False skips the wall and obstacle shares of L's parts (a
    division per term the RHS does not need; f is bitwise the same either way)."""
    f = np.zeros((2 * n, 3))
    parts = np.zeros(8)
    q = oc.shape[0]
    Ap = np.zeros(n)
    Av = np.zeros(n)
    Gp = np.empty(n)
    Gv = np.empty(n)
    e = np.empty((n, 3))
    d = np.empty((n, 3))
    for i in range(n):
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
        parts[0] += 0.5 * (g1 + k1)
        parts[1] += 0.5 * (g2 + k2)
    for i in range(n):
        b = 12 * i
        for body in range(2):
            off = 0 if body == 0 else 6
            r = rp[i] if body == 0 else rv[i]
            G = Gp[i] if body == 0 else Gv[i]
            row = i if body == 0 else n + i
            A = 0.0
            # this body's force in registers (f[row] is zero until here; same sums, same order)
            p0 = x[b + off]
            p1 = x[b + off + 1]
            p2 = x[b + off + 2]
            f0 = 0.0
            f1 = 0.0
            f2 = 0.0
            # walls (eq. 8, 9): W = x_a - r or eta_a - x_a - r, dW = +-unit
            for s in range(6):
                a = s % 3
                c = beta[i, s] if body == 0 else gamma[i, s]
                pa = p0 if a == 0 else (p1 if a == 1 else p2)
                if s < 3:
                    H = pa - r
                    sg = 1.0
                else:
                    H = eta[a] - pa - r
                    sg = -1.0
                A += c / H
                t = c * G / (H * H) * sg
                if a == 0:
                    f0 -= t
                elif a == 1:
                    f1 -= t
                else:
                    f2 -= t
                if with_parts:
                    parts[2 + 3 * body] += c * G / H
            # obstacles (eq. 10, 11)
            for o in range(q):
                c = alpha[i, o] if body == 0 else vs[i, o]
                t0 = p0 - oc[o, 0]
                t1 = p1 - oc[o, 1]
                t2 = p2 - oc[o, 2]
                h2 = 0.0
                h2 += t0 * t0
                h2 += t1 * t1
                h2 += t2 * t2
                reach = r + ro[o]
                H = 0.5 * (h2 - reach * reach)
                A += c / H
                w = c * G / (H * H)
                f0 -= w * t0
                f1 -= w * t1
                f2 -= w * t2
                if with_parts:
                    parts[3 + 3 * body] += c * G / H
            f[row, 0] = f0
            f[row, 1] = f1
            f[row, 2] = f2
            if body == 0:
                Ap[i] += A
            else:
                Av[i] += A
    # pairs (eq. 12, 13): term ij is zeta_ij Gp_i phi(Mp_ij), owned by i
    if cut[1] <= 0.0:  # no cut: every pair interacts (the paper); pairs[3:5] = gain^T
        _pair_forces_all(x, n, law, 0, rp, zeta, pairs[3], Gp, Ap, f, parts)
        _pair_forces_all(x, n, law, 1, rv, psi, pairs[4], Gv, Av, f, parts)
    else:
        _pair_forces(x, n, law, 0, rp, pairs, cut, Gp, Ap, f, parts)
        _pair_forces(x, n, law, 1, rv, pairs, cut, Gv, Av, f, parts)
    for i in range(n):
        b = 12 * i
        for a in range(3):
            f[i, a] += e[i, a] * (1.0 + Ap[i])
            f[n + i, a] += d[i, a] * (1.0 + Av[i]) - e[i, a]
            if law == 0:
                f[n + i, a] -= e[i, a] * Ap[i]
            else:
                f[n + i, a] -= (x[b + a] - x[b + 6 + a]) * Ap[i]
    return f, parts


@_jit
def _rhs_into(x, out, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pairs, cut):
    f, _ = _force_parts(
        x, n, law, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pairs, cut, False
    )
    for i in range(n):
        b = 12 * i
        for a in range(3):
            out[b + a] = x[b + 3 + a]
            out[b + 6 + a] = x[b + 9 + a]
            out[b + 3 + a] = -(delta[i, a] * x[b + 3 + a] + f[i, a])
            out[b + 9 + a] = -(delta[n + i, a] * x[b + 9 + a] + f[n + i, a])


# -- Jacobian of f -------------------------------------------------------------------------------
@_jit
def _term_jac(
    out_diag, out_off, slot_body, ns, dG, dGp, dH, d2G, d2H, hrow, c, G, phi, dphi, ddphi, m, n
):
    """Add one term's df/dq blocks. slot_body[X]: body of slot X (ns slots).

    out_diag (n, 2, 2, 3, 3): blocks within pair i (local 0 = UAV, 1 = platform);
    out_off (2 n, 2 n, 3, 3) or a (1, 1, 3, 3) dummy: every block (dense mode when n > 0 rows).
    """
    dense = out_off.shape[0] > 1
    for X in range(ns):
        bx = slot_body[X]
        for Y in range(ns):
            by = slot_body[Y]
            same_pair = (bx % n) == (by % n)
            if not dense and not same_pair:
                continue
            for a in range(3):
                for bb in range(3):
                    v = c * dphi * dGp[X, a] * dH[Y, bb]
                    if a == bb:
                        v += c * phi * d2G[X, Y]
                    if hrow[X]:
                        w = c * dphi * dH[X, a] * dG[Y, bb] + c * G * ddphi * dH[X, a] * dH[Y, bb]
                        if a == bb:
                            w += c * G * dphi * d2H[X, Y]
                        v += m * w
                    if dense:
                        out_off[bx, by, a, bb] += v
                    else:
                        out_diag[bx % n, bx // n, by // n, a, bb] += v


@_jit
def _force_jac(
    x, n, law, rp, rv, tgt, eta, oc, ro, beta, gamma, alpha, vs, zeta, psi, pairs, cut, dense
):
    """df/dq. dense: (2 n, 2 n, 3, 3) full; else per-pair diagonal blocks (n, 2, 2, 3, 3).

    In the per-pair mode only the couplings among the UAV and the platform of one pair are
    kept (the block-diagonal preconditioner of the Krylov back-end).
    """
    q = oc.shape[0]
    diag = np.zeros((n, 2, 2, 3, 3))
    full = np.zeros((2 * n, 2 * n, 3, 3)) if dense else np.zeros((1, 1, 3, 3))
    Gp = np.empty(n)
    Gv = np.empty(n)
    e = np.empty((n, 3))
    ep = np.empty((n, 3))
    d = np.empty((n, 3))
    for i in range(n):
        b = 12 * i
        for a in range(3):
            ep[i, a] = x[b + a] - x[b + 6 + a]
            e[i, a] = ep[i, a]
            d[i, a] = x[b + 6 + a] - tgt[i, a]
        e[i, 2] -= rv[i] + rp[i]
        Gp[i] = 0.5 * (e[i, 0] ** 2 + e[i, 1] ** 2 + e[i, 2] ** 2)
        Gv[i] = 0.5 * (d[i, 0] ** 2 + d[i, 1] ** 2 + d[i, 2] ** 2)
    # attraction Hessian (sum Gp + Gv)
    for i in range(n):
        for a in range(3):
            if dense:
                full[i, i, a, a] += 1.0
                full[i, n + i, a, a] -= 1.0
                full[n + i, i, a, a] -= 1.0
                full[n + i, n + i, a, a] += 2.0
            else:
                diag[i, 0, 0, a, a] += 1.0
                diag[i, 0, 1, a, a] -= 1.0
                diag[i, 1, 0, a, a] -= 1.0
                diag[i, 1, 1, a, a] += 2.0
    slot_body = np.empty(3, dtype=np.int64)
    dG = np.zeros((3, 3))
    dGp = np.zeros((3, 3))
    dH = np.zeros((3, 3))
    d2G = np.zeros((3, 3))
    d2H = np.zeros((3, 3))
    hrow = np.zeros(3, dtype=np.bool_)
    paper = law == 1
    for i in range(n):
        b = 12 * i
        for body in range(2):
            off = 0 if body == 0 else 6
            r = rp[i] if body == 0 else rv[i]
            dG[:] = 0.0
            dGp[:] = 0.0
            d2G[:] = 0.0
            d2H[:] = 0.0
            dH[:] = 0.0
            hrow[:] = False
            if body == 0:
                ns = 2
                slot_body[0] = i
                slot_body[1] = n + i
                G = Gp[i]
                for a in range(3):
                    dG[0, a] = e[i, a]
                    dG[1, a] = -e[i, a]
                    dGp[0, a] = e[i, a]
                    dGp[1, a] = -ep[i, a] if paper else -e[i, a]
                d2G[0, 0] = 1.0
                d2G[0, 1] = -1.0
                d2G[1, 0] = -1.0
                d2G[1, 1] = 1.0
            else:
                ns = 1
                slot_body[0] = n + i
                G = Gv[i]
                for a in range(3):
                    dG[0, a] = d[i, a]
                    dGp[0, a] = d[i, a]
                d2G[0, 0] = 1.0
            hrow[0] = True  # slot 0 is the H owner; H depends on no other slot here
            for s in range(6):
                a = s % 3
                c = beta[i, s] if body == 0 else gamma[i, s]
                for t in range(3):
                    dH[0, t] = 0.0
                if s < 3:
                    H = x[b + off + a] - r
                    dH[0, a] = 1.0
                else:
                    H = eta[a] - x[b + off + a] - r
                    dH[0, a] = -1.0
                inv = 1.0 / H
                _term_jac(
                    diag, full, slot_body, ns, dG, dGp, dH, d2G, d2H, hrow,
                    c, G, inv, -inv * inv, 2.0 * inv**3, 1.0, n,
                )  # fmt: skip
            d2H[0, 0] = 1.0
            for o in range(q):
                c = alpha[i, o] if body == 0 else vs[i, o]
                h2 = 0.0
                for t in range(3):
                    dH[0, t] = x[b + off + t] - oc[o, t]
                    h2 += dH[0, t] ** 2
                reach = r + ro[o]
                H = 0.5 * (h2 - reach * reach)
                inv = 1.0 / H
                _term_jac(
                    diag, full, slot_body, ns, dG, dGp, dH, d2G, d2H, hrow,
                    c, G, inv, -inv * inv, 2.0 * inv**3, 1.0, n,
                )  # fmt: skip
    # pair terms: slots [owner's G bodies..., other body]
    m = 1.0 if law == 0 else 2.0
    if not dense:
        _pair_blocks(x, n, law, rp, rv, pairs, cut, Gp, Gv, e, ep, d, diag)
        return diag, full
    idx, gu, gv = pairs[0], pairs[1], pairs[2]
    for k in range(idx.shape[0]):
        for flip in range(2):
            i = idx[k, flip]
            j = idx[k, 1 - flip]
            for body in range(2):
                off = 0 if body == 0 else 6
                dG[:] = 0.0
                dGp[:] = 0.0
                d2G[:] = 0.0
                d2H[:] = 0.0
                dH[:] = 0.0
                hrow[:] = False
                h2 = 0.0
                delta0 = x[12 * i + off] - x[12 * j + off]
                delta1 = x[12 * i + off + 1] - x[12 * j + off + 1]
                delta2 = x[12 * i + off + 2] - x[12 * j + off + 2]
                h2 = delta0 * delta0 + delta1 * delta1 + delta2 * delta2
                if body == 0:
                    reach = rp[i] + rp[j]
                    c = gu[k, flip]
                    G = Gp[i]
                    ns = 3
                    slot_body[0] = i
                    slot_body[1] = n + i
                    slot_body[2] = j
                    for a in range(3):
                        dG[0, a] = e[i, a]
                        dG[1, a] = -e[i, a]
                        dGp[0, a] = e[i, a]
                        dGp[1, a] = -ep[i, a] if paper else -e[i, a]
                    d2G[0, 0] = 1.0
                    d2G[0, 1] = -1.0
                    d2G[1, 0] = -1.0
                    d2G[1, 1] = 1.0
                    hslot_j = 2
                else:
                    reach = rv[i] + rv[j]
                    c = gv[k, flip]
                    G = Gv[i]
                    ns = 2
                    slot_body[0] = n + i
                    slot_body[1] = n + j
                    for a in range(3):
                        dG[0, a] = d[i, a]
                        dGp[0, a] = d[i, a]
                    d2G[0, 0] = 1.0
                    hslot_j = 1
                dH[0, 0] = delta0
                dH[0, 1] = delta1
                dH[0, 2] = delta2
                for a in range(3):
                    dH[hslot_j, a] = -dH[0, a]
                d2H[0, 0] = 1.0
                d2H[0, hslot_j] = -1.0
                d2H[hslot_j, 0] = -1.0
                d2H[hslot_j, hslot_j] = 1.0
                hrow[0] = True
                if not paper:
                    for X in range(ns):
                        hrow[X] = True
                reach2 = reach * reach
                M = 0.5 * (h2 - reach2)
                phi, dphi, ddphi = _pair_phi(M, reach2, cut[0], cut[1])
                if phi == 0.0 and dphi == 0.0 and ddphi == 0.0:
                    continue
                _term_jac(
                    diag, full, slot_body, ns, dG, dGp, dH, d2G, d2H, hrow,
                    c, G, phi, dphi, ddphi, m, n,
                )  # fmt: skip
    return diag, full


@_jit
def _pair_blocks(x, n, law, rp, rv, pairs, cut, Gp, Gv, e, ep, d, diag):
    """The pair terms' share of the per-pair diagonal blocks diag (n, 2, 2, 3, 3), in place.

    The slot formula of the module docstring written out for the blocks that stay inside one
    pair: for the term (owner i, other j), UAV slots P_i, V_i, P_j, Delta = p_i - p_j:
    (P_i, P_i) += c phi I + c phi' e Delta' + m (c phi' Delta e' + c G phi'' Delta Delta'
    + c G phi' I); (P_i, V_i) += -c phi I - m c phi' Delta e'; (V_i, P_i) += -c phi I
    + c phi' g Delta' (g = -e, printed -(p - v)); (V_i, V_i) += c phi I; exact law only:
    (P_j, P_j) += c G phi'' Delta Delta' + c G phi' I. Platforms: the same with d_i, no V slot.
    """
    idx, gu, gv = pairs[0], pairs[1], pairs[2]
    m = 1.0 if law == 0 else 2.0
    paper = law == 1
    dl = np.empty(3)
    for k in range(idx.shape[0]):
        for body in range(2):
            off = 6 * body
            i0 = idx[k, 0]
            j0 = idx[k, 1]
            h2 = 0.0
            for a in range(3):
                dl[a] = x[12 * i0 + off + a] - x[12 * j0 + off + a]
                h2 += dl[a] * dl[a]
            rad = rp if body == 0 else rv
            reach2 = (rad[i0] + rad[j0]) ** 2
            M = 0.5 * (h2 - reach2)
            phi, dphi, ddphi = _pair_phi(M, reach2, cut[0], cut[1])
            if phi == 0.0 and dphi == 0.0 and ddphi == 0.0:
                continue
            for flip in range(2):
                i = idx[k, flip]
                j = idx[k, 1 - flip]
                sg = 1.0 if flip == 0 else -1.0  # Delta of this term = sg * dl
                if body == 0:
                    c = gu[k, flip]
                    G = Gp[i]
                else:
                    c = gv[k, flip]
                    G = Gv[i]
                cp = c * phi
                c1 = c * dphi
                cg1 = c * G * dphi
                cg2 = c * G * ddphi
                for a in range(3):
                    da = sg * dl[a]
                    for b in range(3):
                        db = sg * dl[b]
                        own = dl[a] * dl[b] * cg2  # Delta Delta' (sign-free)
                        if body == 0:
                            blk = c1 * e[i, a] * db + m * (c1 * da * e[i, b] + own)
                            gpa = -ep[i, a] if paper else -e[i, a]
                            diag[i, 0, 0, a, b] += blk
                            diag[i, 0, 1, a, b] -= m * c1 * da * e[i, b]
                            diag[i, 1, 0, a, b] += c1 * gpa * db
                        else:
                            blk = c1 * d[i, a] * db + m * (c1 * da * d[i, b] + own)
                            diag[i, 1, 1, a, b] += blk
                        if not paper:
                            diag[j, body, body, a, b] += own
                    if body == 0:
                        diag[i, 0, 0, a, a] += cp + m * cg1
                        diag[i, 0, 1, a, a] -= cp
                        diag[i, 1, 0, a, a] -= cp
                        diag[i, 1, 1, a, a] += cp
                    else:
                        diag[i, 1, 1, a, a] += cp + m * cg1
                    if not paper:
                        diag[j, body, body, a, a] += cg1


@_jit
def _dense_jac_into(x, J, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr, cut):
    """Closed-loop Jacobian (12 n, 12 n) written into J (zeroed here)."""
    _, df = _force_jac(x, n, law, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr, cut, True)
    J[:, :] = 0.0
    for bi in range(2 * n):
        pi = bi % n
        ri = 12 * pi + (0 if bi < n else 6)
        for a in range(3):
            J[ri + a, ri + 3 + a] = 1.0
            J[ri + 3 + a, ri + 3 + a] = -delta[bi, a]
        for bj in range(2 * n):
            pj = bj % n
            cj = 12 * pj + (0 if bj < n else 6)
            for a in range(3):
                for b in range(3):
                    J[ri + 3 + a, cj + b] = -df[bi, bj, a, b]


@_jit
def _block_jac(x, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr, cut):
    """Per-pair diagonal blocks (n, 12, 12) of the closed-loop Jacobian."""
    blocks, _ = _force_jac(
        x, n, law, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr, cut, False
    )
    out = np.zeros((n, 12, 12))
    for i in range(n):
        for lb in range(2):
            r0 = 6 * lb
            for a in range(3):
                out[i, r0 + a, r0 + 3 + a] = 1.0
                out[i, r0 + 3 + a, r0 + 3 + a] = -delta[i + lb * n, a]
            for lc in range(2):
                c0 = 6 * lc
                for a in range(3):
                    for b in range(3):
                        out[i, r0 + 3 + a, c0 + b] = -blocks[i, lb, lc, a, b]
    return out


@_jit
def block_inverse(blocks, gamma):
    """(I - gamma J_ii)^-1 for each 12 x 12 block J_ii of blocks (n, 12, 12)."""
    n = blocks.shape[0]
    inv = np.empty_like(blocks)
    eye = np.eye(12)
    for i in range(n):
        inv[i] = np.linalg.inv(eye - gamma * blocks[i])
    return inv


@_jit
def block_apply(inv, r, z):
    """z (12 n,) = blockdiag(inv) @ r (12 n,); inv (n, 12, 12)."""
    n = inv.shape[0]
    for i in range(n):
        for a in range(12):
            s = 0.0
            for b in range(12):
                s += inv[i, a, b] * r[12 * i + b]
            z[12 * i + a] = s


# The per-pair block preconditioner through its Schur complement. In slot order
# P = (uav_pos, platform_pos), V = (uav_vel, platform_vel) a closed-loop block is
# J_ii = [[0, I], [J_vp, J_vv]], so I - gamma J_ii = [[I, -gamma I], [-gamma J_vp, I - gamma J_vv]]
# and (I - gamma J_ii) z = r is, exactly, z_V = S^-1 (r_V + gamma J_vp r_P), z_P = r_P + gamma z_V
# with the 6 x 6 Schur complement S = I - gamma J_vv - gamma^2 J_vp. Storing S^-1 and gamma J_vp
# (72 numbers a pair instead of the 144 of the 12 x 12 inverse) halves the memory each GMRES
# preconditioner solve reads, and inverting 6 x 6 instead of 12 x 12 is ~8x less work.
_SLOT_P = np.array([0, 1, 2, 6, 7, 8])
_SLOT_V = np.array([3, 4, 5, 9, 10, 11])


@_jit
def _inv6(S, out):
    """out = S^-1 for one 6 x 6 matrix (Gauss-Jordan with partial pivoting); S is overwritten."""
    for r in range(6):
        for c in range(6):
            out[r, c] = 1.0 if r == c else 0.0
    for c in range(6):
        p = c
        big = abs(S[c, c])
        for r in range(c + 1, 6):
            if abs(S[r, c]) > big:
                big = abs(S[r, c])
                p = r
        if p != c:
            for k in range(6):
                S[c, k], S[p, k] = S[p, k], S[c, k]
                out[c, k], out[p, k] = out[p, k], out[c, k]
        piv = 1.0 / S[c, c]
        for k in range(6):
            S[c, k] *= piv
            out[c, k] *= piv
        for r in range(6):
            if r != c:
                m = S[r, c]
                if m != 0.0:
                    for k in range(6):
                        S[r, k] -= m * S[c, k]
                        out[r, k] -= m * out[c, k]


@_jit
def block_schur_factor(blocks, gamma):
    """(S^-1 (n, 6, 6), gamma J_vp (n, 6, 6)) of the blocks (n, 12, 12) (see above)."""
    n = blocks.shape[0]
    sinv = np.empty((n, 6, 6))
    cvp = np.empty((n, 6, 6))
    S = np.empty((6, 6))
    g2 = gamma * gamma
    for i in range(n):
        for r in range(6):
            vr = _SLOT_V[r]
            for c in range(6):
                jvp = blocks[i, vr, _SLOT_P[c]]
                cvp[i, r, c] = gamma * jvp
                S[r, c] = (1.0 if r == c else 0.0) - gamma * blocks[i, vr, _SLOT_V[c]] - g2 * jvp
        _inv6(S, sinv[i])
    return sinv, cvp


@_jit
def block_schur_apply(sinv, cvp, gamma, r, z):
    """z (12 n,) = blockdiag(I - gamma J_ii)^-1 r (12 n,) from :func:`block_schur_factor`."""
    n = sinv.shape[0]
    t = np.empty(6)
    for i in range(n):
        b = 12 * i
        for a in range(6):
            s = r[b + _SLOT_V[a]]
            for c in range(6):
                s += cvp[i, a, c] * r[b + _SLOT_P[c]]
            t[a] = s
        for a in range(6):
            s = 0.0
            for c in range(6):
                s += sinv[i, a, c] * t[c]
            z[b + _SLOT_V[a]] = s
            z[b + _SLOT_P[a]] = r[b + _SLOT_P[a]] + gamma * s


# -- clearances ----------------------------------------------------------------------------------
@_jit
def _gaps_arg(x, n, rp, rv, eta, oc, ro, pairs):
    """Smallest gap of each kind (6,) in the order of metrics.CLEARANCE_KINDS (inf if none),
    and where it is (6, 2): (body pair i, wall index 0..5 / obstacle / other pair j)."""
    out = np.full(6, np.inf)
    where = np.full((6, 2), -1, dtype=np.int64)
    q = oc.shape[0]
    for i in range(n):
        for body in range(2):
            off = 0 if body == 0 else 6
            r = rp[i] if body == 0 else rv[i]
            for a in range(3):
                p = x[12 * i + off + a]
                for side in range(2):
                    g = p - r if side == 0 else eta[a] - p - r
                    if g < out[3 * body]:
                        out[3 * body] = g
                        where[3 * body, 0] = i
                        where[3 * body, 1] = a + 3 * side
            for o in range(q):
                h2 = 0.0
                for a in range(3):
                    t = x[12 * i + off + a] - oc[o, a]
                    h2 += t * t
                g = np.sqrt(h2) - r - ro[o]
                if g < out[3 * body + 1]:
                    out[3 * body + 1] = g
                    where[3 * body + 1, 0] = i
                    where[3 * body + 1, 1] = o
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        for body in range(2):
            off = 0 if body == 0 else 6
            reach = rp[i] + rp[j] if body == 0 else rv[i] + rv[j]
            h2 = 0.0
            for a in range(3):
                t = x[12 * i + off + a] - x[12 * j + off + a]
                h2 += t * t
            g = np.sqrt(h2) - reach
            if g < out[3 * body + 2]:
                out[3 * body + 2] = g
                where[3 * body + 2, 0] = i
                where[3 * body + 2, 1] = j
    return out, where


@_jit
def _gaps(x, n, rp, rv, eta, oc, ro, pairs):
    return _gaps_arg(x, n, rp, rv, eta, oc, ro, pairs)[0]


@_jit
def _min_gap(x, n, rp, rv, eta, oc, ro, pairs):
    return _gaps_arg(x, n, rp, rv, eta, oc, ro, pairs)[0].min()


@_jit
def _diagnostics(Y, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr, cut):
    """Per sample: L parts (T, 8), dL/dt (T,), -sum(delta v^2) (T,), smallest gaps (T, 6)."""
    T = Y.shape[0]
    parts = np.empty((T, 8))
    rate = np.empty(T)
    diss = np.empty(T)
    gaps = np.empty((T, 6))
    for k in range(T):
        x = Y[k]
        grad, pk = _force(x, n, 0, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr, cut)
        if law == 0:
            f = grad
        else:
            f, _ = _force(x, n, law, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr, cut)
        parts[k] = pk
        r = 0.0
        s = 0.0
        for bi in range(2 * n):
            base = 12 * (bi % n) + (3 if bi < n else 9)
            for a in range(3):
                v = x[base + a]
                acc = -(delta[bi, a] * v + f[bi, a])
                r += grad[bi, a] * v + v * acc
                s -= delta[bi, a] * v * v
        rate[k] = r
        diss[k] = s
        gaps[k] = _gaps(x, n, rp, rv, eta, oc, ro, pr[0])
    return parts, rate, diss, gaps


@dataclass
class Kernels:
    """The compiled model of one scenario and law, as callables over state vectors.

    params: the scenario's :class:`~uavland.scenario.Params`; law: "exact" or "paper";
    interaction_radius: None (all pairs interact, the paper) or R in metres: two bodies
    whose centres are farther apart than R feel no mutual repulsion, with the term faded out
    smoothly from ``cut_start * R`` to R (see the module docstring).
    """

    params: Params
    law: str = "exact"
    interaction_radius: float | None = None
    cut_start: float = 0.5

    def __post_init__(self):
        if self.law not in LAW_CODES:
            raise ValueError(f"law: no compiled kernel for {self.law!r}; one of {list(LAW_CODES)}")
        p = self.params
        self.n = p.n
        self.code = LAW_CODES[self.law]
        c = np.ascontiguousarray
        self.delta = c(np.concatenate([p.delta_uav, p.delta_platform], axis=0), dtype=float)
        self._args = (
            c(p.uav_radius, dtype=float),
            c(p.platform_radius, dtype=float),
            c(p.target, dtype=float),
            c(p.workspace, dtype=float),
            c(p.obstacle_center, dtype=float).reshape(-1, 3),
            c(p.obstacle_radius, dtype=float),
            c(p.beta, dtype=float),
            c(p.gamma, dtype=float),
            c(p.alpha, dtype=float).reshape(p.n, -1),
            c(p.varsigma, dtype=float).reshape(p.n, -1),
            c(p.zeta, dtype=float),
            c(p.psi, dtype=float),
        )
        self._small_pairs = None
        self._max_reach = 2.0 * max(p.uav_radius.max(), p.platform_radius.max())
        R = self.interaction_radius
        if R is None:
            self.cut = np.array([-1.0, -1.0])
            self._all = self._with_gains(_all_pairs(self.n))
        else:
            R = float(R)
            if not (np.isfinite(R) and R > 0):
                raise ValueError(f"interaction_radius: must be a positive number, got {R}")
            rmax = 2.0 * max(p.uav_radius.max(), p.platform_radius.max())
            if self.cut_start * R <= rmax:
                raise ValueError(
                    f"interaction_radius: must exceed {rmax / self.cut_start:g} m "
                    f"(the cut must start beyond contact distance {rmax:g} m)"
                )
            self.cut = np.array([(self.cut_start * R) ** 2, R**2])
            self._all = None
        self._skin = 0.25 * (R or 0.0)
        self._list = None
        self._verlet_lists: dict = {}
        self.list_builds = 0

    def _with_gains(self, idx: np.ndarray):
        """(idx (K, 2), UAV gains (K, 2), platform gains (K, 2)): contiguous per-pair gains."""
        zeta, psi = self._args[10], self._args[11]
        gu, gv = _gather_gains(zeta, psi, idx)
        if self.interaction_radius is None:
            zt = np.ascontiguousarray(zeta.T, dtype=float)
            pt = np.ascontiguousarray(psi.T, dtype=float)
        else:
            zt = pt = np.zeros((1, 1))
        return idx, gu.reshape(-1, 2), gv.reshape(-1, 2), zt, pt

    # the pairs that interact at state x: all of them, or the neighbours within R
    def pairs(self, x: np.ndarray):
        """(pairs (K, 2) i < j, their UAV and platform gains (K, 2) each) that may interact.

        With a cut, a Verlet list: every pair whose UAVs or platforms were closer than
        R + skin when the list was built, rebuilt once any body has moved skin / 2 since; the
        terms of listed pairs beyond R are exactly zero, so the result is exact.
        """
        if self._all is not None:
            return self._all
        idx, fresh = self._verlet(x, "cut", self.interaction_radius, self._skin)
        if fresh or self._list is None:
            self._list = self._with_gains(idx)
        return self._list

    def _verlet(self, x: np.ndarray, key: str, radius: float, skin: float):
        """(pairs (K, 2) whose UAVs or platforms may be closer than radius at x, rebuilt?).

        The list holds the pairs closer than radius + skin where it was built and is kept
        until some body has moved skin / 2 from there: until then no pair outside it can
        have come within radius.
        """
        x = np.asarray(x, dtype=float)
        held = self._verlet_lists.get(key)
        if held is not None and _max_move2(x, held[1]) < (0.5 * skin) ** 2:
            return held[0], False
        blocks = x.reshape(self.n, 4, 3)
        reach = radius + skin
        uav = neighbour_pairs(blocks[:, 0], reach)
        plat = neighbour_pairs(blocks[:, 2], reach)
        idx = _union_pairs(uav, plat, self.n)
        self._verlet_lists[key] = (idx, x.copy())
        self.list_builds += 1
        return idx, True

    def force(self, x: np.ndarray) -> np.ndarray:
        """The law's f, shape (2 n, 3)."""
        x = np.ascontiguousarray(x, dtype=float)
        return _force(x, self.n, self.code, *self._args, self.pairs(x), self.cut)[0]

    def rhs(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """dx/dt (12 n,) at state x (12 n,)."""
        x = np.asarray(x, dtype=float)
        if out is None:
            out = np.empty_like(x)
        _rhs_into(x, out, self.n, self.code, self.delta, *self._args, self.pairs(x), self.cut)
        return out

    def bound(self):
        """(rhs(x, out), jacobian(x, J), event_gap(x)) with every constant argument bound.

        The same as :meth:`rhs`, :meth:`jacobian`, :meth:`event_gap`, minus the per-call Python
        work (argument checks, the pair list) where the pair list is constant (no cut, and
        n <= 64 for the event): solvers call these thousands of times.
        """
        if self._all is None or self.n > 64:
            return self.rhs, self.jacobian, self.event_gap
        head = (self.n, self.code, self.delta)
        rest = (*self._args, self._all, self.cut)
        gap_args = (self.n, *self._gap_args(), _all_pairs(self.n))
        rhs_into, jac_into, min_gap, cap = _rhs_into, _dense_jac_into, _min_gap, EVENT_GAP_CAP

        def rhs(x, out):
            rhs_into(x, out, *head, *rest)
            return out

        def jacobian(x, out):
            jac_into(x, out, *head, *rest)
            return out

        def event_gap(x):
            return min(min_gap(x, *gap_args), cap)

        return rhs, jacobian, event_gap

    def breakdown(self, x: np.ndarray) -> dict[str, float]:
        """L split into the parts of ``BREAKDOWN_KEYS`` (as potentials.lyapunov_breakdown)."""
        x = np.ascontiguousarray(x, dtype=float)
        parts = _force(x, self.n, 0, *self._args, self.pairs(x), self.cut)[1]
        return dict(zip(BREAKDOWN_KEYS, parts.tolist(), strict=True))

    def lyapunov(self, x: np.ndarray) -> float:
        """L(x) of eq. (14) (with the pair cut if an interaction radius is set)."""
        x = np.ascontiguousarray(x, dtype=float)
        return float(_force(x, self.n, 0, *self._args, self.pairs(x), self.cut)[1].sum())

    def force_jacobian(self, x: np.ndarray) -> np.ndarray:
        """d f / d positions, shape (2 n, 2 n, 3, 3) (dense; small n only)."""
        x = np.ascontiguousarray(x, dtype=float)
        return _force_jac(x, self.n, self.code, *self._args, self.pairs(x), self.cut, True)[1]

    def jacobian(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Dense closed-loop Jacobian (12 n, 12 n)."""
        x = np.asarray(x, dtype=float)
        if out is None:
            out = np.empty((12 * self.n, 12 * self.n))
        pr = self.pairs(x)
        _dense_jac_into(x, out, self.n, self.code, self.delta, *self._args, pr, self.cut)
        return out

    def block_jacobian(self, x: np.ndarray) -> np.ndarray:
        """Per-pair diagonal 12 x 12 blocks (n, 12, 12) of the closed-loop Jacobian."""
        x = np.asarray(x, dtype=float)
        return _block_jac(x, self.n, self.code, self.delta, *self._args, self.pairs(x), self.cut)

    def min_gap(self, x: np.ndarray) -> float:
        """The smallest surface gap (m) of state x (walls, obstacles, other bodies)."""
        x = np.asarray(x, dtype=float)
        return float(_min_gap(x, self.n, *self._gap_args(), self.pairs(x)[0]))

    def event_gap(self, x: np.ndarray) -> float:
        """min(smallest surface gap, EVENT_GAP_CAP): the solvers' collision root function.

        Equal to :meth:`min_gap` wherever that is below the cap, so it has the same zero
        crossings, but it needs only the pairs of bodies closer than contact + cap: a Verlet
        list (cell list, EVENT_SKIN) for n > 64; capping keeps it continuous as pairs enter
        and leave the list.
        """
        x = np.asarray(x, dtype=float)
        if self.n <= 64:  # all pairs are cheaper than building a cell list
            if self._small_pairs is None:
                self._small_pairs = _all_pairs(self.n)
            idx = self._small_pairs
        else:
            idx = self._verlet(x, "event", self._max_reach + EVENT_GAP_CAP, EVENT_SKIN)[0]
        return min(_min_gap(x, self.n, *self._gap_args(), idx), EVENT_GAP_CAP)

    def gaps(self, x: np.ndarray) -> np.ndarray:
        """Smallest gap of each clearance kind, (6,), order of metrics.CLEARANCE_KINDS."""
        x = np.asarray(x, dtype=float)
        return _gaps(x, self.n, *self._gap_args(), self.pairs(x)[0])

    def gaps_where(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`gaps` and where each smallest gap is, (6, 2) (see ``_gaps_arg``)."""
        x = np.asarray(x, dtype=float)
        return _gaps_arg(x, self.n, *self._gap_args(), self.pairs(x)[0])

    def _gap_args(self):
        rp, rv, _, eta, oc, ro = self._args[:6]
        return rp, rv, eta, oc, ro

    def diagnostics(self, Y: np.ndarray):
        """(parts (T, 8), rate (T,), dissipation (T,), gaps (T, 6)) for states Y (T, 12 n)."""
        Y = np.ascontiguousarray(Y, dtype=float)
        if self._all is not None:
            return _diagnostics(Y, self.n, self.code, self.delta, *self._args, self._all, self.cut)
        out = [[], [], [], []]
        for x in Y:
            r = _diagnostics(
                x[None, :], self.n, self.code, self.delta, *self._args, self.pairs(x), self.cut
            )
            for lst, v in zip(out, r, strict=True):
                lst.append(v)
        return tuple(np.concatenate(v) for v in out)
