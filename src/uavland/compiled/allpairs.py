"""The paper's all-pairs repulsion (no interaction radius), for :mod:`.forces`.

Two forms of the same terms: :func:`_pair_forces_all`, one visit per pair scattered into both
bodies (below ``ROW_SUM_MIN_N`` pairs, Table I's bits), and the row sums (one sum per body over
all the others, :func:`_pair_row`, which the compiler vectorises), serial here and on numba's
threads in ``threaded._pair_rows_par``.
"""

from __future__ import annotations

import numpy as np

from uavland.compiled.jit import njit

# the row sums: reassociation lets the compiler vectorise them (the same terms, summed in
# another order)
_VECTOR = dict(nogil=True, error_model="numpy", fastmath={"reassoc", "contract"})


@njit(**_VECTOR)
def _pair_forces_all(x, n, law, body, radius, gain, gainT, G, A, f, parts, scratch):
    """As :func:`_pair_forces` for every pair i < j without a cut, in a loop the compiler can
    vectorise: positions and gains are read contiguously (gainT[i, j] = gain[j, i]).
    scratch (6, n) is overwritten (positions and forces by axis: made once by the caller, as
    six small allocations here cost more than the terms at n = 2)."""
    off = 6 * body
    row = n * body
    mult = 1.0 if law == 0 else 2.0
    px, py, pz, fx, fy, fz = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5]
    for i in range(n):
        px[i] = x[12 * i + off]
        py[i] = x[12 * i + off + 1]
        pz[i] = x[12 * i + off + 2]
        fx[i] = 0.0
        fy[i] = 0.0
        fz[i] = 0.0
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


# From ROW_SUM_MIN_N pairs the all-pairs terms are summed body by body (_pair_forces_rows)
ROW_SUM_MIN_N = 64
# "no precomputed row sums" for force_parts (a read-only constant inside the kernels; a
# caller's own rows, made read-only, have the same type: one specialisation)
NO_ROWS = np.zeros((2, 0, 4))
NO_ROWS.flags.writeable = False


@njit(**_VECTOR)
def _row_terms(px, py, pz, radius, grow, gtrow, G, i, j0, j1, law):
    """Body i's pair terms against the bodies j0 <= j < j1 (not i), as sums that the compiler
    vectorises (reads only): (sum_j c_ij phi_ij, the three components of its force share).
    grow[j] = c_ij, gtrow[j] = c_ji. The terms are those of :func:`_pair_forces_all`."""
    xi, yi, zi, ri, Gi = px[i], py[i], pz[i], radius[i], G[i]
    a = 0.0
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for j in range(j0, j1):
        d0 = xi - px[j]
        d1 = yi - py[j]
        d2 = zi - pz[j]
        reach = ri + radius[j]
        M = 0.5 * (d0 * d0 + d1 * d1 + d2 * d2 - reach * reach)
        phi = 1.0 / M
        dphi = -phi * phi
        cij = grow[j]
        a += cij * phi
        bij = cij * Gi * dphi
        if law == 0:
            w = bij + gtrow[j] * G[j] * dphi
        else:
            w = 2.0 * bij
        s0 += w * d0
        s1 += w * d1
        s2 += w * d2
    return a, s0, s1, s2


@njit(**_VECTOR)
def _body_coords(x, n, body):
    """(3, n) the positions of one kind of body (0: UAVs, 1: platforms) as three rows."""
    out = np.empty((3, n))
    off = 6 * body
    for i in range(n):
        out[0, i] = x[12 * i + off]
        out[1, i] = x[12 * i + off + 1]
        out[2, i] = x[12 * i + off + 2]
    return out


@njit(**_VECTOR)
def _pair_row(p, radius, grow, gtrow, G, i, law, out):
    """out (4,) = body i's all-pairs row sums (sum_j c_ij phi_ij, its force share (3,)); p the
    (3, n) positions of its kind (:func:`_body_coords`), grow[j] = c_ij, gtrow[j] = c_ji."""
    n = p.shape[1]
    px, py, pz = p[0], p[1], p[2]
    a1, x1, y1, z1 = _row_terms(px, py, pz, radius, grow, gtrow, G, i, 0, i, law)
    a2, x2, y2, z2 = _row_terms(px, py, pz, radius, grow, gtrow, G, i, i + 1, n, law)
    out[0] = a1 + a2
    out[1] = x1 + x2
    out[2] = y1 + y2
    out[3] = z1 + z2


@njit(**_VECTOR)
def _add_pair_rows(rows, n, body, G, A, f, parts):
    """Adds one kind's row sums rows (n, 4) (:func:`_pair_row`) to A, f and L's parts."""
    off = n * body
    total = 0.0
    for i in range(n):
        A[i] += rows[i, 0]
        total += G[i] * rows[i, 0]
        f[off + i, 0] += rows[i, 1]
        f[off + i, 1] += rows[i, 2]
        f[off + i, 2] += rows[i, 3]
    parts[4 + 3 * body] += total


@njit(**_VECTOR)
def _pair_forces_rows(x, n, law, body, radius, gain, gainT, G, A, f, parts):
    """:func:`_pair_forces_all` as one sum per body over all the others: twice the terms
    (each pair is evaluated from both ends), but in loops the compiler vectorises (no scatter
    into the partner's sums), ~1.7x faster at n = 1000. Equal to it to rounding (the order of
    the additions differs); used from ROW_SUM_MIN_N pairs, so Table I keeps its bits. The rows
    are independent: ``threaded._pair_rows_par`` computes the same ones on numba's threads."""
    p = _body_coords(x, n, body)
    rows = np.empty((n, 4))
    for i in range(n):
        _pair_row(p, radius, gain[i], gainT[i], G, i, law, rows[i])
    _add_pair_rows(rows, n, body, G, A, f, parts)
