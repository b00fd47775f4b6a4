"""The compiled kernels of the platform filter and the layouts of their arrays (package-private;
the public names are re-exported by :mod:`uavland.loop.estimation`, which documents the filter).

Index-based like the sensing kernels: i is the UAV, the stacked arrays are passed whole, and a
state is a slot: x = fv[i, slot], P = fm[i, slot] (no views: see :mod:`._sensing_kernels`).
"""

from __future__ import annotations

import math

import numpy as np

from uavland.compiled.jit import inline, jit
from uavland.loop._sensing_kernels import (
    ANCHOR,
    ID,
    RECORD,
    S_DUE,
    SOURCE,
    SOURCE_FIX,
    T_ARRIVAL,
    T_CAPTURE,
    VALUE,
    own_error_step,
    sense_step,
)

# small helpers called per sample: inlined (a call passes and reference-counts every array)

SEARCHING = 0
TRACKING = 1
LOST = 2

# Packed filter parameters (float64 vector).
F_ORDER = 0  # 2: cv, 3: ca
F_GATE3 = 2  # NIS thresholds for 3- and 6-dimensional records (inf: no gate)
F_GATE6 = 3
F_TIMEOUT = 4
F_IGNORE = 5
F_LINK_VEL = 6
F_HORIZON = 7
F_R_FIX = 8  # 3 variances
F_R_LINK = 11  # 6 variances
F_REACQUIRE = 17  # 9 variances added on re-acquisition
F_SIZE = 26

# Filter state (float64 vector).
T_NOW = 0
T_ANCHOR = 1
T_ACC_NOW = 2  # capture time of the last accepted record (-inf: none), current estimate
T_ACC_ANCHOR = 3  # the same for the anchor
N_WIN = 4
ACCEPTED = 5  # final decisions, counted when a record leaves the window
REJECTED = 6
REACQUIRED = 7
TOO_LATE = 8
OVERFLOW = 9
RERUNS = 10  # window entries fused again because an older record arrived after them
HEAD = 11  # physical index of the oldest window entry (the window is a ring)
Q_FILTER = 12  # this filter's process noise q
FS_SIZE = 13

# Slots of the state arrays fv (SLOTS + W, 9) and fm (SLOTS + W, 9, 9): the current estimate,
# the anchor, scratch, the own position (sense_and_estimate), then the posterior after each
# window entry (slot SLOTS + its physical index).
X, XA = 0, 1  # fv, fm: the current estimate, the anchor
TMP, FQ, LS, KG = 2, 3, 4, 5  # fm scratch: products, F1 and Q1, a Cholesky factor, the gain
Y, WV, XS = 2, 3, 4  # fv scratch: the innovation, a right-hand side, a solution
SLOTS = 6

# A window entry: the record, then the last-accepted time and the decision after it.
W_TACC = RECORD
W_DECISION = RECORD + 1
WINDOW_RECORD = RECORD + 2

# Output per control sample (float64 vector).
E_POS = 0  # 3: m
E_VEL = 3  # 3: m/s
E_ACC = 6  # 3: m/s^2 (0 for cv)
E_AGE = 9  # s since the capture of the last accepted record (inf: none)
E_STATUS = 10
E_NEES = 11  # full state, nan without truth
E_NEES_POS = 12  # position only
E_SIGMA_XY = 13  # m, the larger horizontal position std
E_ACCEPTED = 14  # final decisions so far
E_REJECTED = 15
EST_SIZE = 16

# decisions per record id
DEC_REJECTED = -1.0
DEC_ACCEPTED = 1.0
DEC_REACQUIRED = 2.0


@inline
def _transition(fm, i, dt, q, d):
    """F1 into fm[i, FQ, 0:3, 0:3] and Q1 into fm[i, FQ, 3:6, 3:6] (module docstring)."""
    dt2 = dt * dt
    dt3 = dt2 * dt
    if d == 2:
        fm[i, FQ, 0, 0], fm[i, FQ, 0, 1], fm[i, FQ, 1, 0], fm[i, FQ, 1, 1] = 1.0, dt, 0.0, 1.0
        fm[i, FQ, 3, 3], fm[i, FQ, 3, 4] = q * dt3 / 3.0, q * dt2 / 2.0
        fm[i, FQ, 4, 3], fm[i, FQ, 4, 4] = q * dt2 / 2.0, q * dt
    else:
        dt4 = dt3 * dt
        fm[i, FQ, 0, 0], fm[i, FQ, 0, 1], fm[i, FQ, 0, 2] = 1.0, dt, dt2 / 2.0
        fm[i, FQ, 1, 0], fm[i, FQ, 1, 1], fm[i, FQ, 1, 2] = 0.0, 1.0, dt
        fm[i, FQ, 2, 0], fm[i, FQ, 2, 1], fm[i, FQ, 2, 2] = 0.0, 0.0, 1.0
        fm[i, FQ, 3, 3], fm[i, FQ, 3, 4] = q * dt4 * dt / 20.0, q * dt4 / 8.0
        fm[i, FQ, 3, 5], fm[i, FQ, 4, 5] = q * dt3 / 6.0, q * dt2 / 2.0
        fm[i, FQ, 4, 3], fm[i, FQ, 4, 4] = q * dt4 / 8.0, q * dt3 / 3.0
        fm[i, FQ, 5, 3], fm[i, FQ, 5, 4], fm[i, FQ, 5, 5] = q * dt3 / 6.0, q * dt2 / 2.0, q * dt


@inline
def _predict(fv, fm, i, slot, dt, q, d):
    """State slot of UAV i over dt (s): x = F x, P = F P F' + Q, F = F1 (x) I3, Q = Q1 (x) I3."""
    if dt == 0.0:
        return
    # the order as a literal: LLVM unrolls the small loops of each inlined copy
    if d == 2:
        _predict_order(fv, fm, i, slot, dt, q, 2)
    else:
        _predict_order(fv, fm, i, slot, dt, q, 3)


@inline
def _predict_order(fv, fm, i, slot, dt, q, d):
    ds = 3 * d
    _transition(fm, i, dt, q, d)
    for a in range(d):
        for j in range(3):
            s = 0.0
            for c in range(a, d):
                s += fm[i, FQ, a, c] * fv[i, slot, 3 * c + j]
            fv[i, XS, 3 * a + j] = s
    for r in range(ds):
        fv[i, slot, r] = fv[i, XS, r]
    for a in range(d):  # TMP = F P
        for j in range(3):
            for col in range(ds):
                s = 0.0
                for c in range(a, d):
                    s += fm[i, FQ, a, c] * fm[i, slot, 3 * c + j, col]
                fm[i, TMP, 3 * a + j, col] = s
    for r in range(ds):  # P = TMP F' + Q
        for b in range(d):
            for j in range(3):
                s = 0.0
                for e in range(b, d):
                    s += fm[i, TMP, r, 3 * e + j] * fm[i, FQ, b, e]
                fm[i, slot, r, 3 * b + j] = s
    for a in range(d):
        for b in range(d):
            for j in range(3):
                fm[i, slot, 3 * a + j, 3 * b + j] += fm[i, FQ, 3 + a, 3 + b]


@inline
def _cholesky(fm, i, a_slot, n, l_slot):
    """fm[i, l_slot] lower with L L' = fm[i, a_slot, :n, :n]; False if not positive definite."""
    for r in range(n):
        for c in range(r + 1):
            s = fm[i, a_slot, r, c]
            for k in range(c):
                s -= fm[i, l_slot, r, k] * fm[i, l_slot, c, k]
            if r == c:
                if not s > 0.0:
                    return False
                fm[i, l_slot, r, r] = math.sqrt(s)
            else:
                fm[i, l_slot, r, c] = s / fm[i, l_slot, c, c]
    return True


@inline
def _solve(fm, i, l_slot, n, fv, b_slot, out_slot):
    """fv[i, out_slot] = (L L')^-1 fv[i, b_slot, :n], L = fm[i, l_slot]; returns b' (L L')^-1 b."""
    for r in range(n):
        s = fv[i, b_slot, r]
        for k in range(r):
            s -= fm[i, l_slot, r, k] * fv[i, out_slot, k]
        fv[i, out_slot, r] = s / fm[i, l_slot, r, r]
    quad = 0.0
    for r in range(n):
        quad += fv[i, out_slot, r] ** 2
    for r in range(n - 1, -1, -1):
        s = fv[i, out_slot, r]
        for k in range(r + 1, n):
            s -= fm[i, l_slot, k, r] * fv[i, out_slot, k]
        fv[i, out_slot, r] = s / fm[i, l_slot, r, r]
    return quad


@jit
def _fuse(win, i, row, fv, fm, slot, t, tacc, fp, q):
    """Fuse window record win[i, row] into state slot (known at t): predict to its capture
    time with process noise q, gate, update. Returns (new last-accepted time, decision)."""
    d = int(fp[F_ORDER])
    ds = 3 * d
    t_c = win[i, row, T_CAPTURE]
    _predict(fv, fm, i, slot, t_c - t, q, d)
    fix = int(win[i, row, SOURCE]) == SOURCE_FIX
    r0 = F_R_FIX if fix else F_R_LINK
    m = 3 if fix or fp[F_LINK_VEL] == 0.0 else 6
    for a in range(m):
        fv[i, Y, a] = win[i, row, VALUE + a] - fv[i, slot, a]
    if fix:
        for a in range(3):
            fv[i, Y, a] += win[i, row, ANCHOR + a]
    seen = tacc > -math.inf
    tracking = seen and t_c - tacc <= fp[F_TIMEOUT]
    if seen and not tracking:
        for r in range(ds):
            fm[i, slot, r, r] += fp[F_REACQUIRE + r]
    for a in range(m):  # S = H P H' + R
        for b in range(m):
            fm[i, TMP, a, b] = fm[i, slot, a, b]
        fm[i, TMP, a, a] += fp[r0 + a]
    if not _cholesky(fm, i, TMP, m, LS):
        return tacc, DEC_REJECTED
    nis = _solve(fm, i, LS, m, fv, Y, XS)
    if tracking and nis > (fp[F_GATE3] if m == 3 else fp[F_GATE6]):
        return tacc, DEC_REJECTED
    for r in range(ds):  # K = P H' S^-1: row r of K solves S k = P[r, :m]'
        for a in range(m):
            fv[i, WV, a] = fm[i, slot, r, a]
        _solve(fm, i, LS, m, fv, WV, XS)
        for a in range(m):
            fm[i, KG, r, a] = fv[i, XS, a]
    for r in range(ds):
        s = 0.0
        for a in range(m):
            s += fm[i, KG, r, a] * fv[i, Y, a]
        fv[i, slot, r] += s
    for r in range(ds):  # Joseph: P = A P A' + K R K', A = I - K H; first TMP = A P
        for c in range(ds):
            s = fm[i, slot, r, c]
            for a in range(m):
                s -= fm[i, KG, r, a] * fm[i, slot, a, c]
            fm[i, TMP, r, c] = s
    for r in range(ds):
        for c in range(ds):
            s = fm[i, TMP, r, c]
            for a in range(m):
                s += (fm[i, KG, r, a] * fp[r0 + a] - fm[i, TMP, r, a]) * fm[i, KG, c, a]
            fm[i, slot, r, c] = s
    return t_c, DEC_ACCEPTED if (tracking or not seen) else DEC_REACQUIRED


@inline
def _copy_state(fv, fm, i, dst, src, ds):
    for r in range(ds):
        fv[i, dst, r] = fv[i, src, r]
        for c in range(ds):
            fm[i, dst, r, c] = fm[i, src, r, c]


@jit
def _refuse(i, w, fp, fv, fm, win, fs):
    """Recompute the posterior after window entry w (logical index) from the one before it
    (the anchor for w = 0) and store it, with its last-accepted time and decision."""
    W = win.shape[1]
    ds = 3 * int(fp[F_ORDER])
    head = int(fs[i, HEAD])
    ph = (head + w) % W
    if w == 0:
        _copy_state(fv, fm, i, SLOTS + ph, XA, ds)
        t, tacc = fs[i, T_ANCHOR], fs[i, T_ACC_ANCHOR]
    else:
        pp = (head + w - 1) % W
        _copy_state(fv, fm, i, SLOTS + ph, SLOTS + pp, ds)
        t, tacc = win[i, pp, T_CAPTURE], win[i, pp, W_TACC]
    tacc, dec = _fuse(win, i, ph, fv, fm, SLOTS + ph, t, tacc, fp, fs[i, Q_FILTER])
    win[i, ph, W_TACC] = tacc
    win[i, ph, W_DECISION] = dec


@jit
def _finalize_first(i, fp, fv, fm, win, fs, decisions):
    """The oldest window entry leaves: its posterior becomes the anchor; count its decision."""
    W = win.shape[1]
    head = int(fs[i, HEAD])
    _copy_state(fv, fm, i, XA, SLOTS + head, 3 * int(fp[F_ORDER]))
    fs[i, T_ANCHOR] = win[i, head, T_CAPTURE]
    fs[i, T_ACC_ANCHOR] = win[i, head, W_TACC]
    dec = win[i, head, W_DECISION]
    if dec == DEC_REJECTED:
        fs[i, REJECTED] += 1.0
    else:
        fs[i, ACCEPTED] += 1.0
        if dec == DEC_REACQUIRED:
            fs[i, REACQUIRED] += 1.0
    rid = int(win[i, head, ID])
    if 0 <= rid < decisions.shape[1]:
        decisions[i, rid] = dec
    fs[i, HEAD] = (head + 1) % W
    fs[i, N_WIN] -= 1.0


@jit
def _insert(i, t_k, own_est, meas, n_meas, fp, fv, fm, win, fs, decisions):
    """Put the arrivals meas[i, :n_meas] into the window in capture-time order; returns the
    oldest logical entry whose posterior must be recomputed (N_WIN if none)."""
    ignore = fp[F_IGNORE] != 0.0
    W = win.shape[1]
    n = int(fs[i, N_WIN])
    first = n
    for m in range(n_meas):
        t_c = meas[i, m, T_ARRIVAL] if ignore else meas[i, m, T_CAPTURE]
        if n == W:  # full: the oldest entry leaves early (its posterior made valid first)
            if first == 0:
                _refuse(i, np.int64(0), fp, fv, fm, win, fs)  # int64: no literal compile
                first = 1
            _finalize_first(i, fp, fv, fm, win, fs, decisions)
            fs[i, OVERFLOW] += 1.0
            n -= 1
            first -= 1
        if t_c < fs[i, T_ANCHOR]:
            fs[i, TOO_LATE] += 1.0
            continue
        head = int(fs[i, HEAD])
        pos = n
        while pos > 0 and win[i, (head + pos - 1) % W, T_CAPTURE] > t_c:
            dst, src = (head + pos) % W, (head + pos - 1) % W
            for c in range(WINDOW_RECORD):
                win[i, dst, c] = win[i, src, c]
            pos -= 1
        ph = (head + pos) % W
        for c in range(RECORD):
            win[i, ph, c] = meas[i, m, c]
        win[i, ph, T_CAPTURE] = t_c
        win[i, ph, W_DECISION] = 0.0  # not fused yet
        if ignore and int(meas[i, m, SOURCE]) == SOURCE_FIX:
            for a in range(3):
                win[i, ph, ANCHOR + a] = own_est[i, a]
        n += 1
        fs[i, N_WIN] = n
        first = min(first, pos)
    return first


@jit
def filter_step(i, t_k, own_est, meas, n_meas, fp, fv, fm, win, fs, truth, est, decisions):
    """Fuse the records that reached UAV i by t_k and write its estimate at t_k.

    t_k: s (non-decreasing over calls); own_est: (n, 6) the UAVs' own position and velocity
    estimates at t_k (the fix's anchor when latency is ignored); meas: (n, M, RECORD), its
    meas[i, :n_meas] the arrivals since the previous call, any order; fp: (F_SIZE,); fv:
    (n, SLOTS + W, 9), fm: (n, SLOTS + W, 9, 9), win: (n, W, WINDOW_RECORD), fs: (n, FS_SIZE)
    the filters' state (:class:`PlatformFilters`); truth: (3, 3) the true platform position,
    velocity, acceleration for the NEES, or (0, 3) for none; est: (n, EST_SIZE) output;
    decisions: (n, D) final decision per record id (D = 0: none kept).
    Returns the status (SEARCHING, TRACKING, LOST).
    """
    d = int(fp[F_ORDER])
    ds = 3 * d
    W = win.shape[1]
    first = n = int(fs[i, N_WIN])
    if n_meas > 0:
        first = _insert(i, t_k, own_est, meas, n_meas, fp, fv, fm, win, fs, decisions)
        n = int(fs[i, N_WIN])
    if first < n:
        head = int(fs[i, HEAD])
        for w in range(first, n):
            if win[i, (head + w) % W, W_DECISION] != 0.0:
                fs[i, RERUNS] += 1.0  # fused before: an older record arrived after it
            _refuse(i, w, fp, fv, fm, win, fs)
        last = (head + n - 1) % W
        _copy_state(fv, fm, i, X, SLOTS + last, ds)
        t, tacc = win[i, last, T_CAPTURE], win[i, last, W_TACC]
    else:
        t, tacc = fs[i, T_NOW], fs[i, T_ACC_NOW]
    _predict(fv, fm, i, X, t_k - t, fs[i, Q_FILTER], d)
    fs[i, T_NOW] = t_k
    fs[i, T_ACC_NOW] = tacc
    limit = t_k - fp[F_HORIZON]
    while fs[i, N_WIN] > 0 and win[i, int(fs[i, HEAD]), T_CAPTURE] < limit:
        _finalize_first(i, fp, fv, fm, win, fs, decisions)
    return _output(i, t_k, fp, fv, fm, fs, truth, est)


@inline
def _output(i, t_k, fp, fv, fm, fs, truth, est):
    d = int(fp[F_ORDER])
    ds = 3 * d
    for r in range(9):
        est[i, r] = fv[i, X, r] if r < ds else 0.0
    tacc = fs[i, T_ACC_NOW]
    age = t_k - tacc
    est[i, E_AGE] = age
    if tacc == -math.inf:
        status = SEARCHING
    elif age > fp[F_TIMEOUT]:
        status = LOST
    else:
        status = TRACKING
    est[i, E_STATUS] = status
    est[i, E_SIGMA_XY] = math.sqrt(max(fm[i, X, 0, 0], fm[i, X, 1, 1]))
    est[i, E_ACCEPTED] = fs[i, ACCEPTED]
    est[i, E_REJECTED] = fs[i, REJECTED]
    est[i, E_NEES] = math.nan
    est[i, E_NEES_POS] = math.nan
    if truth.shape[0] > 0:
        _nees(i, ds, fv, fm, truth, est)
    return status


@jit
def _nees(i, ds, fv, fm, truth, est):
    """e' P^-1 e of the current estimate against truth (3, 3), full state and position."""
    for r in range(ds):
        fv[i, Y, r] = fv[i, X, r] - truth[r // 3, r % 3]
    for n, col in ((ds, E_NEES), (3, E_NEES_POS)):
        if _cholesky(fm, i, X, n, LS):
            est[i, col] = _solve(fm, i, LS, n, fv, Y, XS)


@jit
def filter_finish(i, fp, fv, fm, win, fs, decisions):
    """Count every record left in UAV i's window as final (counts and decisions; the estimate
    is unchanged). For the end of a run."""
    while fs[i, N_WIN] > 0:
        _finalize_first(i, fp, fv, fm, win, fs, decisions)


@jit
def search_height(sigma_xy, tan_half_angle, k_sigma, h_min, h_max):
    """m, the height above the platform at which the cone's footprint (radius height tan(half
    angle)) covers the predicted platform's k_sigma disc, clipped to [h_min, h_max]."""
    return min(max(k_sigma * sigma_xy / tan_half_angle, h_min), h_max)


@inline
def sense_and_estimate(
    i, row, t_k, uav_kin, plat_kin, truth, sp, ss, dn, du, ring, out, own_par, own_draws,
    own_err, own_est, fp, fv, fm, win, fs, est, decisions,
):  # fmt: skip
    """One control sample of UAV i: own-state error, both sources, the filter.

    row: k - k0, this sample's row in ``own_draws``; uav_kin, plat_kin: (3, 3) true position,
    velocity, held acceleration (m, m/s, m/s^2) of UAV i and platform i at t_k; truth: (3, 3)
    for the NEES or (0, 3). The other arrays are :class:`SensorBank`'s and
    :class:`PlatformFilters`', whole (this kernel touches row i). Afterwards own_est[i] is the
    UAV's own position and velocity estimate and est[i] the platform's (E_POS ...).
    Returns the status (SEARCHING, TRACKING, LOST).
    """
    own_error_step(i, row, own_par, own_draws, own_err)
    for a in range(3):
        own_est[i, a] = uav_kin[0, a] + own_err[i, a]
        own_est[i, 3 + a] = uav_kin[1, a] + own_err[i, 3 + a]
    n_out = np.int64(0)  # not a literal: one compiled signature of the callees
    for s in range(2):
        if t_k >= ss[i, s, S_DUE]:  # else nothing to capture or release: skip the call
            n_out = sense_step(
                i, s, t_k, uav_kin, plat_kin, own_err, sp, ss, dn, du, ring, out, n_out
            )
    return filter_step(i, t_k, own_est, out, n_out, fp, fv, fm, win, fs, truth, est, decisions)


@jit
def _offline_loop(i, t, records, own_pos, truth, fp, fv, fm, win, fs, est, decisions, buf,
                  own_est, est_out, cov):  # fmt: skip
    R = records.shape[0]
    r = 0
    ds = 3 * int(fp[F_ORDER])
    no_truth = np.empty((0, 3))
    for k in range(t.shape[0]):
        n = np.int64(0)
        while r < R and records[r, T_ARRIVAL] <= t[k]:
            for c in range(RECORD):
                buf[i, n, c] = records[r, c]
            n += 1
            r += 1
        for a in range(3):
            own_est[i, a] = own_pos[k, a]
        tr = truth[k] if truth.shape[0] > 0 else no_truth
        filter_step(i, t[k], own_est, buf, n, fp, fv, fm, win, fs, tr, est, decisions)
        for c in range(EST_SIZE):
            est_out[k, c] = est[i, c]
        for a in range(ds):
            for b in range(ds):
                cov[k, a, b] = fm[i, X, a, b]
    filter_finish(i, fp, fv, fm, win, fs, decisions)


@jit
def _online_chunk(
    k0, k1, h, uav_kin, plat_kin, with_truth, sp, ss, dn, du, ring, out, own_par, own_draws,
    own_err, own_est, fp, fv, fm, win, fs, est, decisions, est_out,
):  # fmt: skip
    n = uav_kin.shape[1]
    no_truth = np.empty((0, 3))
    for k in range(k0, k1):
        t_k = k * h
        for i in range(n):
            truth = plat_kin[k, i] if with_truth else no_truth
            sense_and_estimate(
                i, k - k0, t_k, uav_kin[k, i], plat_kin[k, i], truth, sp, ss, dn, du, ring,
                out, own_par, own_draws, own_err, own_est, fp, fv, fm, win, fs, est, decisions,
            )  # fmt: skip
            if est_out.shape[0] > 0:
                for c in range(EST_SIZE):
                    est_out[k, i, c] = est[i, c]
