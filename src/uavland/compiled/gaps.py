"""Surface gaps (the event function and the clearances) and the per-sample diagnostics."""

from __future__ import annotations

import numba as nb
import numpy as np

from uavland.compiled.bundles import PLATFORM, UAV
from uavland.compiled.forces import NO_ROWS, force_parts_into, force_with_work, relative_kinetic
from uavland.compiled.jit import inline, jit, pjit
from uavland.compiled.pairs import _move2
from uavland.compiled.threaded import PAIR_CHUNKS

# model.potentials.LANDING_CAP, written out here so that the numba cache (keyed by the kernel
# files) sees a change to it; tests/test_bodies.py checks that the two agree.
LANDING_CAP = 0.5


# -- clearances ----------------------------------------------------------------------------------
@inline
def _wall_gap(x, base, r, eta):
    """(smallest wall gap, its wall 0..5) of the body at x[base:base + 3] with radius r."""
    wall = np.inf
    wall_at = -1
    for a in range(3):
        p = x[base + a]
        for side in range(2):
            g = p - r if side == 0 else eta[a] - p - r
            if g < wall:
                wall = g
                wall_at = a + 3 * side
    return wall, wall_at


@inline
def _obstacle_gap(x, base, r, oc, ro):
    """(smallest obstacle gap (inf if none), its obstacle) of the body at x[base:base + 3]."""
    obstacle = np.inf
    obstacle_at = -1
    for o in range(oc.shape[0]):
        h2 = 0.0
        for a in range(3):
            t = x[base + a] - oc[o, a]
            h2 += t * t
        g = np.sqrt(h2) - r - ro[o]
        if g < obstacle:
            obstacle = g
            obstacle_at = o
    return obstacle, obstacle_at


@inline
def body_gaps(x, base, r, eta, oc, ro):
    """(smallest wall gap, its wall 0..5, smallest obstacle gap (inf if none), its obstacle)
    of the body at x[base:base + 3] with radius r."""
    wall, wall_at = _wall_gap(x, base, r, eta)
    obstacle, obstacle_at = _obstacle_gap(x, base, r, oc, ro)
    return wall, wall_at, obstacle, obstacle_at


@inline
def pair_gap(x, i, j, off, reach):
    """Surface gap of the bodies at x[12 i + off] and x[12 j + off] (radii summing to reach)."""
    h2 = 0.0
    for a in range(3):
        t = x[12 * i + off + a] - x[12 * j + off + a]
        h2 += t * t
    return np.sqrt(h2) - reach


@inline
def cross_gap(x, i, j, reach):
    """Surface gap of UAV i and platform j (radii summing to reach)."""
    h2 = 0.0
    for a in range(3):
        t = x[12 * i + a] - x[12 * j + 6 + a]
        h2 += t * t
    return np.sqrt(h2) - reach


@inline
def own_side_gap(x, i, reach):
    """UAV i against its own platform: max(gap, dz - LANDING_CAP reach), <= 0 only at a contact
    off the platform's top cap (see model.potentials: a landing is not a contact)."""
    dz = x[12 * i + 2] - x[12 * i + 8]
    return max(cross_gap(x, i, i, reach), dz - LANDING_CAP * reach)


@jit
def _gaps_arg(x, n, rp, rv, eta, oc, ro, pairs_u, pairs_v, cross):
    """Smallest gap of each kind (8,) in the order of metrics.CLEARANCE_KINDS (inf if none),
    and where it is (8, 2): (body pair i, wall index 0..5 / obstacle / other pair j).

    cross: (K, 2) ordered (UAV i, platform j != i) pairs to check (kind ``uav_platform``)."""
    out = np.full(8, np.inf)
    where = np.full((8, 2), -1, dtype=np.int64)
    for i in range(n):
        for body in range(2):
            r = rp[i] if body == 0 else rv[i]
            wall, wall_at, obstacle, obstacle_at = body_gaps(x, 12 * i + 6 * body, r, eta, oc, ro)
            if wall < out[3 * body]:
                out[3 * body] = wall
                where[3 * body, 0] = i
                where[3 * body, 1] = wall_at
            if obstacle < out[3 * body + 1]:
                out[3 * body + 1] = obstacle
                where[3 * body + 1, 0] = i
                where[3 * body + 1, 1] = obstacle_at
        g = own_side_gap(x, i, rp[i] + rv[i])
        if g < out[7]:
            out[7] = g
            where[7, 0] = i
            where[7, 1] = i
    for body in range(2):
        pairs = pairs_u if body == 0 else pairs_v
        radius = rp if body == 0 else rv
        for k in range(pairs.shape[0]):
            i = pairs[k, 0]
            j = pairs[k, 1]
            g = pair_gap(x, i, j, 6 * body, radius[i] + radius[j])
            if g < out[3 * body + 2]:
                out[3 * body + 2] = g
                where[3 * body + 2, 0] = i
                where[3 * body + 2, 1] = j
    for k in range(cross.shape[0]):
        i = cross[k, 0]
        j = cross[k, 1]
        g = cross_gap(x, i, j, rp[i] + rv[j])
        if g < out[6]:
            out[6] = g
            where[6, 0] = i
            where[6, 1] = j
    return out, where


@pjit
def _min_gap_par(x, n, rp, rv, eta, oc, ro, pairs_u, pairs_v, cross, ref, ref_gap, above):
    """The smallest of :func:`_gaps` where it is at most ``above`` (then the same number: a
    minimum is exact), else a number above it; on numba's threads.

    A body's obstacle gaps are its costly part (20 obstacles for 20,000 bodies: ~80 % of
    the call at n = 10,000). Each of them is 1-Lipschitz in the body's position, so for the
    body row (UAV i -> i, platform i -> n + i) at its centre in the state-shaped ref (12 n,),
    with smallest obstacle gap ref_gap[row] there, ref_gap[row] less its displacement since
    (``pairs._move2``) bounds them from below: while that exceeds ``above`` they are not
    computed, and it stands in for them. Otherwise they are, and the body's centre in ref and
    ref_gap[row] are set to its position and smallest obstacle gap at x (so ref_gap = -inf
    computes every body on the first call). Walls, own-platform
    sides and the listed pairs are always computed."""
    chunks = 3 * PAIR_CHUNKS
    best = np.full(2 * n + chunks, np.inf)
    for row in nb.prange(2 * n):
        i = row % n
        body = row // n
        base = 12 * i + 6 * body
        r = rp[i] if body == 0 else rv[i]
        obstacle = ref_gap[row] - np.sqrt(_move2(x, ref, row, n))
        if not obstacle > above:
            obstacle = _obstacle_gap(x, base, r, oc, ro)[0]
            for a in range(3):
                ref[base + a] = x[base + a]
            ref_gap[row] = obstacle
        best[row] = min(_wall_gap(x, base, r, eta)[0], obstacle)
        if body == 0:
            best[row] = min(best[row], own_side_gap(x, i, rp[i] + rv[i]))
    for c in nb.prange(chunks):
        body = c % 3
        part = c // 3
        g = np.inf
        if body == 2:
            K = cross.shape[0]
            for k in range(part * K // PAIR_CHUNKS, (part + 1) * K // PAIR_CHUNKS):
                i = cross[k, 0]
                j = cross[k, 1]
                g = min(g, cross_gap(x, i, j, rp[i] + rv[j]))
        else:
            pairs = pairs_u if body == 0 else pairs_v
            radius = rp if body == 0 else rv
            K = pairs.shape[0]
            for k in range(part * K // PAIR_CHUNKS, (part + 1) * K // PAIR_CHUNKS):
                i = pairs[k, 0]
                j = pairs[k, 1]
                g = min(g, pair_gap(x, i, j, 6 * body, radius[i] + radius[j]))
        best[2 * n + c] = g
    return best.min()


@jit
def _gaps(x, n, rp, rv, eta, oc, ro, pairs_u, pairs_v, cross):
    return _gaps_arg(x, n, rp, rv, eta, oc, ro, pairs_u, pairs_v, cross)[0]


@jit
def min_gap(x, n, rp, rv, eta, oc, ro, pairs_u, pairs_v, cross):
    return _gaps_arg(x, n, rp, rv, eta, oc, ro, pairs_u, pairs_v, cross)[0].min()


@jit
def _relative_rate(x, n, delta, g):
    """(dL_rel/dt, -sum(delta_v w^2) - sum(delta_p (u - w)^2)) at x under the relative law,
    g (2 n, 3) the exact gradient of P: dL_rel/dx . xdot with dL_rel/du = u - w and
    dL_rel/dw = w - (u - w)."""
    r = 0.0
    s = 0.0
    for i in range(n):
        b = 12 * i
        for a in range(3):
            u = x[b + 3 + a]
            w = x[b + 9 + a]
            dp = delta[i, a]
            dv = delta[n + i, a]
            sigma_v = -(dv * w + g[n + i, a] + g[i, a])
            sigma_p = sigma_v - dp * (u - w) - g[i, a]
            rel = u - w
            r += g[i, a] * u + g[n + i, a] * w + rel * sigma_p + (w - rel) * sigma_v
            s -= dv * w * w + dp * rel * rel
    return r, s


@jit
def _diagnostics(Y, n, law, delta, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr, cut, cr):
    """Per sample: L parts (T, 9), dL/dt (T,), -sum(delta v^2) (T,), smallest gaps (T, 8) and
    the law's commanded acceleration -(delta v + f) (T, 2 n, 3; rows as sampled_loop.law_rows, with
    the same arithmetic as the RHS; no platform_motion hold); cr: the (UAV i, platform j != i)
    pairs to check (see _gaps_arg)."""
    T = Y.shape[0]
    parts = np.empty((T, 9))
    rate = np.empty(T)
    diss = np.empty(T)
    gaps = np.empty((T, 8))
    accel = np.empty((T, 2 * n, 3))
    work = force_with_work(n)  # made once: the force's arrays, overwritten per sample
    work_law = force_with_work(n)  # the printed law's own f
    grad = work[0]
    pk = work[1]
    for k in range(T):
        x = Y[k]
        force_parts_into(x, n, 0, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr, cut,
                          True, NO_ROWS, work)  # fmt: skip
        if law == 0 or law == 2:
            f = grad
        else:
            force_parts_into(x, n, law, rp, rv, tgt, eta, oc, ro, be, ga, al, vs, ze, ps, pr,
                              cut, True, NO_ROWS, work_law)  # fmt: skip
            f = work_law[0]
        if law == 2:  # L_rel, its rate and dissipation (see _relative_rate)
            relative_kinetic(x, n, pk)
            rate[k], diss[k] = _relative_rate(x, n, delta, grad)
            parts[k] = pk
            gaps[k] = _gaps(x, n, rp, rv, eta, oc, ro, pr[UAV], pr[PLATFORM], cr)
            _relative_accel(x, n, delta, grad, accel[k])
            continue
        parts[k] = pk
        r = 0.0
        s = 0.0
        for bi in range(2 * n):
            base = 12 * (bi % n) + (3 if bi < n else 9)
            for a in range(3):
                v = x[base + a]
                acc = -(delta[bi, a] * v + f[bi, a])
                accel[k, bi, a] = acc
                r += grad[bi, a] * v + v * acc
                s -= delta[bi, a] * v * v
        rate[k] = r
        diss[k] = s
        gaps[k] = _gaps(x, n, rp, rv, eta, oc, ro, pr[UAV], pr[PLATFORM], cr)
    return parts, rate, diss, gaps, accel


@inline
def _relative_accel(x, n, delta, g, out):
    """The relative law's commanded accelerations (2 n, 3) from the exact gradient g, with
    the arithmetic of forces.rhs_row_relative."""
    for i in range(n):
        b = 12 * i
        for a in range(3):
            u = x[b + 3 + a]
            w = x[b + 9 + a]
            sigma_v = -(delta[n + i, a] * w + g[n + i, a] + g[i, a])
            out[i, a] = sigma_v - delta[i, a] * (u - w) - g[i, a]
            out[n + i, a] = sigma_v
