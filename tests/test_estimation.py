"""The platform filter (uavland.loop.estimation) against filterpy's KalmanFilter on the same
records: without delay step by step, with delay against filterpy re-run on the time-sorted
records; the lag of a filter that ignores the latency (closed form -v L); NEES inside its
chi-square band; gating of planted outliers; the lost status and the re-acquisition."""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy import stats

from uavland.loop import estimation as E
from uavland.loop import sensing as S

H = 0.02  # s, control period (50 Hz)
# Rounding: each estimate is a few hundred floating-point operations away from the data the
# filter still remembers (it forgets geometrically), so two implementations agree to ~1e3 ulp.
ROUNDING = 1e3 * np.finfo(float).eps


# --------------------------------------------------------------------------- the reference


def _fq(dt: float, q: float, d: int):
    """F, Q of the exact discretisation (module docstring), as numpy kron products."""
    F1 = np.array([[dt ** (b - a) / math.factorial(b - a) if b >= a else 0.0
                    for b in range(d)] for a in range(d)])  # fmt: skip
    Q1 = np.array([[q * dt ** (2 * d - 1 - a - b)
                    / (math.factorial(d - 1 - a) * math.factorial(d - 1 - b) * (2 * d - 1 - a - b))
                    for b in range(d)] for a in range(d)])  # fmt: skip
    return np.kron(F1, np.eye(3)), np.kron(Q1, np.eye(3))


class Reference:
    """filterpy's KalmanFilter driven by records in the given order, with the same gate, lost
    and re-acquisition rules as the filter under test (written from its docstring)."""

    def __init__(self, fspec: E.FilterSpec, fp: np.ndarray, x0, t0=0.0):
        self.d = fspec.order
        ds = 3 * self.d
        self.kf = KalmanFilter(dim_x=ds, dim_z=3)
        self.kf.x = np.asarray(x0, dtype=float)[:ds].copy()
        self.kf.P = np.diag(np.repeat(np.square(fspec.initial_std), 3)[:ds])
        self.q, self.fp, self.t, self.tacc = fspec.process_noise, fp, t0, -math.inf
        self.accepted: list[int] = []
        self.rejected: list[int] = []

    def predict_to(self, t):
        if t > self.t:
            self.kf.F, self.kf.Q = _fq(t - self.t, self.q, self.d)
            self.kf.predict()
        self.t = t

    def fuse(self, rec, t_c=None, anchor=None):
        fp, kf = self.fp, self.kf
        t_c = rec[S.T_CAPTURE] if t_c is None else t_c
        self.predict_to(t_c)
        ds = 3 * self.d
        if rec[S.SOURCE] == S.SOURCE_FIX:
            anc = rec[S.ANCHOR : S.ANCHOR + 3] if anchor is None else anchor
            z, R = rec[S.VALUE : S.VALUE + 3] + anc, np.diag(fp[E.F_R_FIX : E.F_R_FIX + 3])
        else:
            m = 6 if fp[E.F_LINK_VEL] else 3
            z, R = rec[S.VALUE : S.VALUE + m], np.diag(fp[E.F_R_LINK : E.F_R_LINK + m])
        m = len(z)
        Hm = np.hstack([np.eye(m), np.zeros((m, ds - m))])
        seen = self.tacc > -math.inf
        tracking = seen and t_c - self.tacc <= fp[E.F_TIMEOUT]
        if seen and not tracking:
            kf.P = kf.P + np.diag(fp[E.F_REACQUIRE : E.F_REACQUIRE + ds])
        y = z - Hm @ kf.x
        nis = y @ np.linalg.solve(Hm @ kf.P @ Hm.T + R, y)
        if tracking and nis > (fp[E.F_GATE3] if m == 3 else fp[E.F_GATE6]):
            self.rejected.append(int(rec[S.ID]))
            return
        kf.update(z, R=R, H=Hm)
        self.tacc = t_c
        self.accepted.append(int(rec[S.ID]))


def _assert_close(x, ref, what):
    scale = 1.0 + np.abs(ref).max()
    err = np.abs(x - ref).max()
    assert err <= ROUNDING * scale, f"{what}: {err:.3e} > {ROUNDING * scale:.3e}"


# ----------------------------------------------------------------------------- scenarios


def _truth_cv(t, v=(3.0, -1.0, 0.0), p0=(0.0, 0.0, 0.0), wiggle=1.0):
    """A platform on the ground with a smooth sideways weave: pos, vel, acc at times t."""
    t = np.asarray(t, dtype=float)
    w = 0.4
    p = np.stack([p0[0] + v[0] * t, p0[1] + v[1] * t + wiggle * np.sin(w * t), 0 * t + p0[2]], 1)
    vel = np.stack([v[0] + 0 * t, v[1] + wiggle * w * np.cos(w * t), 0 * t], 1)
    acc = np.stack([0 * t, -wiggle * w * w * np.sin(w * t), 0 * t], 1)
    return p, vel, acc


HOVER = np.array([0.0, 0.0, 10.0])  # m, a UAV holding its position


def _above(p):
    return p + HOVER


def _hovering(p):
    return np.tile(HOVER, (len(p), 1))


def _records(spec, t_end, truth=_truth_cv, uav_at=_above, uav=0):
    """Delivered records of both sources, sorted by arrival, and the streams; the UAV at
    uav_at(platform positions) (default: 10 m above the platform)."""
    streams = []
    for kind in (S.SOURCE_FIX, S.SOURCE_LINK):
        if spec.source(kind) is None:
            continue
        tc = S.capture_times(spec, kind, t_end, uav)
        p, v, _ = truth(tc)
        streams.append(S.generate(spec, kind, tc, uav_at(p), p, v, uav=uav))
    return S.Stream.merge(*streams), streams


def _filters(fspec, spec, x0, decisions=0):
    F = E.PlatformFilters(fspec, 1, H, spec, decisions=decisions)
    F.reset(0, x0[:3], x0[3:6], x0[6:9] if len(x0) > 6 else None)
    return F


# ------------------------------------------------------------------- 1. filterpy, no delay


@pytest.mark.parametrize("model", ["cv", "ca"])
def test_equals_filterpy_without_delay(model):
    spec = S.SensingSpec(
        fix=S.FixSource(rate=10, latency=0.0, noise=0.05, half_angle=89, outlier_rate=0.05,
                        outlier_size=1.0, dropout=0.1),
        link=S.LinkSource(rate=4, latency=0.0, position_noise=0.3, velocity_noise=0.1),
        own=S.OwnState(position_noise=0.02),
        seed=21,
    )  # fmt: skip
    T = 400
    t = np.arange(T) * H
    rec, _ = _records(spec, t[-1])
    fspec = E.FilterSpec(model=model, process_noise=0.3, gate=0.999, lost_timeout=0.5)
    x0 = np.array([0.5, -0.5, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    F = _filters(fspec, spec, x0)
    out = E.estimate_offline(F, rec, t)
    ref = Reference(fspec, F.fp, x0)
    r = 0
    ds = 3 * fspec.order
    for k in range(T):
        while r < len(rec) and rec[r, S.T_ARRIVAL] <= t[k]:
            ref.fuse(rec[r])
            r += 1
        ref.predict_to(t[k])
        _assert_close(out.est[k, :ds], ref.kf.x, f"x at sample {k}")
        _assert_close(out.cov[k], ref.kf.P, f"P at sample {k}")
    # the gate did act (planted outliers), in the same places
    assert len(ref.rejected) > 0
    assert out.counters["rejected"] == len(ref.rejected)
    assert out.counters["reruns"] == 0  # zero latency: always incremental


# --------------------------------------------------- 2. delayed fusion = sorted re-run


@pytest.mark.parametrize("model, timeout", [("cv", math.inf), ("ca", math.inf), ("cv", 0.25)])
def test_delayed_fusion_equals_the_time_sorted_rerun(model, timeout):
    # jitter > 1 / rate: fixes of one source overtake each other; the link crosses the fixes
    spec = S.SensingSpec(
        fix=S.FixSource(rate=10, latency=0.06, jitter=0.15, noise=0.05, half_angle=89,
                        dropout=0.3, outlier_rate=0.05, outlier_size=1.0),
        link=S.LinkSource(rate=4, latency=0.25, jitter=0.05, jitter_kind="gaussian",
                          position_noise=0.3, velocity_noise=0.1, dropout=0.3),
        seed=22,
    )  # fmt: skip
    T = 350
    t = np.arange(T) * H
    rec, _ = _records(spec, t[-1])
    fspec = E.FilterSpec(model=model, process_noise=0.3, gate=0.999, lost_timeout=timeout)
    x0 = np.array([0.5, -0.5, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    F = _filters(fspec, spec, x0)
    out = E.estimate_offline(F, rec, t)
    ds = 3 * fspec.order
    assert np.any(np.diff(rec[:, S.T_CAPTURE]) < 0), "arrivals should cross"
    assert out.counters["reruns"] > 0 and out.counters["too_late"] == 0
    for k in range(0, T, 7):
        arrived = rec[rec[:, S.T_ARRIVAL] <= t[k]]
        ref = Reference(fspec, F.fp, x0)
        for r in arrived[np.argsort(arrived[:, S.T_CAPTURE], kind="stable")]:
            ref.fuse(r)
        ref.predict_to(t[k])
        _assert_close(out.est[k, :ds], ref.kf.x, f"x at sample {k}")
        _assert_close(out.cov[k], ref.kf.P, f"P at sample {k}")
        if ref.tacc > -math.inf:
            assert out.age[k] == pytest.approx(t[k] - ref.tacc, abs=1e-12)
    if timeout < math.inf:
        assert out.counters["reacquired"] > 0  # the lost path was exercised


# ----------------------------------------------- 3. ignoring the latency lags by v L


def test_ignoring_the_latency_lags_by_velocity_times_latency():
    fixed, jitter = 0.15, 0.04
    v = np.array([4.0, -2.0, 0.0])
    spec = S.SensingSpec(
        fix=S.FixSource(rate=10, latency=fixed, jitter=jitter, noise=0.05, half_angle=89),
        seed=23,
    )

    def straight(tt):
        tt = np.asarray(tt, dtype=float)
        return tt[:, None] * v, np.tile(v, (len(tt), 1)), np.zeros((len(tt), 3))

    T = 600
    t = np.arange(T) * H
    # the UAV holds its position: its anchor is the same at capture and at arrival, so the two
    # filters differ by the fusion time alone
    rec, _ = _records(spec, t[-1], truth=straight, uav_at=_hovering)
    p_true = straight(t)[0]
    err = {}
    sigma = {}
    for ignore in (False, True):
        fspec = E.FilterSpec(process_noise=0.01, gate=1.0, ignore_latency=ignore)
        F = _filters(fspec, spec, np.r_[0.0, 0.0, 0.0, v])
        out = E.estimate_offline(F, rec, t, own_pos=_hovering(t))
        settled = t > 4.0
        err[ignore] = (out.pos - p_true)[settled]
        sigma[ignore] = np.sqrt(out.cov[settled, 0, 0]).max()
    # compensated: unbiased to a few of its own std; ignoring: the CV filter tracks the delayed
    # ramp p(t - L) without steady-state error, so it lags by v L (L = fixed + jitter / 2)
    # (the jitter adds a lag noise of std |v| jitter / sqrt(12) per axis to the latter)
    lag = v * (fixed + jitter / 2)
    assert np.all(np.abs(err[False].mean(0)) <= 4 * sigma[False])
    lag_noise = np.abs(v) * jitter / math.sqrt(12)
    assert np.all(np.abs(err[True].mean(0) + lag) <= 4 * (sigma[True] + lag_noise))
    rms = {k: np.sqrt(np.mean(np.sum(e**2, 1))) for k, e in err.items()}
    assert rms[True] > 5 * rms[False]


# ------------------------------------------------------------------ 4. NEES consistency


def _cv_process(times, x0, P0, q, d, rng):
    """Exact samples of the white-acceleration (d = 2) or white-jerk (d = 3) process at the
    sorted times, the first drawn from N(x0, P0)."""
    ds = 3 * d
    dts = np.diff(times)
    F1 = np.zeros((len(dts), d, d))
    Q1 = np.zeros((len(dts), d, d))
    for a in range(d):
        for b in range(d):
            if b >= a:
                F1[:, a, b] = dts ** (b - a) / math.factorial(b - a)
            e = 2 * d - 1 - a - b
            Q1[:, a, b] = q * dts**e / (math.factorial(d - 1 - a) * math.factorial(d - 1 - b) * e)
    # the axes are independent: x[3 b + axis] follows F1, Q1; Q1 is ill-conditioned over short
    # steps, so its square root comes from eigh, not Cholesky
    lam, V = np.linalg.eigh(Q1)
    root = V * np.sqrt(np.maximum(lam, 0.0))[:, None, :]
    x = rng.multivariate_normal(x0[:ds], P0).reshape(d, 3)
    out = np.empty((len(times), d, 3))
    out[0] = x
    xi = rng.standard_normal((len(dts), d, 3))
    for j in range(len(dts)):
        x = F1[j] @ x + root[j] @ xi[j]
        out[j + 1] = x
    return out.reshape(len(times), ds)


@pytest.mark.parametrize("model", ["cv", "ca"])
def test_nees_inside_its_chi_square_band(model):
    q = 0.5
    spec = S.SensingSpec(
        fix=S.FixSource(rate=10, latency=0.1, jitter=0.05, noise=0.05, dropout=0.05,
                        half_angle=89),
        link=S.LinkSource(rate=2, latency=0.3, jitter=0.1, position_noise=0.4,
                          velocity_noise=0.1),
        own=S.OwnState(position_noise=0.02),
        seed=24,
    )  # fmt: skip
    fspec = E.FilterSpec(model=model, process_noise=q, gate=1.0, initial_std=(0.5, 0.5, 0.5))
    d = fspec.order
    ds = 3 * d
    runs, T = 60, 200
    t = np.arange(T) * H
    rng = np.random.default_rng(240)
    x0 = np.array([0.0, 0.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    P0 = np.diag(np.repeat(np.square(fspec.initial_std), 3)[:ds])
    nees = np.empty((runs, 2))
    for run in range(runs):
        tcs = [S.capture_times(spec, k, t[-1], uav=run) for k in (0, 1)]
        grid, inverse = np.unique(np.concatenate([t, *tcs]), return_inverse=True)
        x = _cv_process(grid, x0, P0, q, d, rng)
        at = np.split(inverse, np.cumsum([len(t), len(tcs[0])]))
        streams = []
        for kind, tc, idx in zip((0, 1), tcs, at[1:], strict=True):
            p, v = x[idx, :3], x[idx, 3:6]
            err = rng.normal(0, 0.02, (len(tc), 3))  # the UAV's own position error
            streams.append(S.generate(spec, kind, tc, p + [0, 0, 10.0], p, v, err, uav=run))
        F = _filters(fspec, spec, x0)
        xt = x[at[0]]
        truth = np.zeros((T, 3, 3))
        truth[:, :d] = xt.reshape(T, d, 3)
        out = E.estimate_offline(F, S.Stream.merge(*streams), t, truth=truth)
        nees[run] = out.nees[-1], out.nees_pos[-1]
    for column, dof in ((0, ds), (1, 3)):
        lo, hi = stats.chi2.interval(0.95, runs * dof) / np.array(runs)
        mean = nees[:, column].mean()
        assert lo <= mean <= hi, (column, mean, lo, hi)


def test_nees_leaves_its_band_when_the_filter_is_overconfident():
    """The same check fails for a filter whose process noise is 100 times too small."""
    q = 2.0
    spec = S.SensingSpec(fix=S.FixSource(rate=10, latency=0.1, noise=0.05, half_angle=89),
                         seed=25)  # fmt: skip
    fspec = E.FilterSpec(process_noise=q / 100, gate=1.0, initial_std=(0.5, 0.5, 0.5))
    runs, T = 40, 200
    t = np.arange(T) * H
    rng = np.random.default_rng(250)
    x0 = np.zeros(9)
    P0 = np.diag(np.repeat(np.square(fspec.initial_std), 3)[:6])
    nees = []
    for run in range(runs):
        tc = S.capture_times(spec, 0, t[-1], uav=run)
        grid, inverse = np.unique(np.concatenate([t, tc]), return_inverse=True)
        x = _cv_process(grid, x0, P0, q, 2, rng)
        p = x[inverse[len(t) :], :3]
        s = S.generate(spec, 0, tc, p + [0, 0, 10.0], p, np.zeros_like(p), uav=run)
        truth = np.zeros((T, 3, 3))
        truth[:, :2] = x[inverse[: len(t)]].reshape(T, 2, 3)
        out = E.estimate_offline(_filters(fspec, spec, x0), s.delivered(), t, truth=truth)
        nees.append(out.nees[-1])
    hi = stats.chi2.ppf(0.975, runs * 6) / runs
    assert np.mean(nees) > hi


# ----------------------------------------------------------------------------- 5. gating


def test_the_gate_rejects_planted_outliers():
    gate = 0.999
    spec = S.SensingSpec(
        fix=S.FixSource(rate=10, latency=0.1, jitter=0.05, noise=0.05, half_angle=89,
                        outlier_rate=0.1, outlier_size=1.0),
        seed=26,
    )  # fmt: skip
    T = 1500
    t = np.arange(T) * H

    def truth(tt):  # straight at constant speed: the filter's own model
        return _truth_cv(tt, wiggle=0.0)

    rec, (stream,) = _records(spec, t[-1], truth=truth)
    rec = rec[rec[:, S.T_ARRIVAL] <= t[-1]]  # what the run sees
    x0 = np.array([0.0, 0.0, 0.0, 3.0, -1.0, 0.0])
    results = {}
    for g in (gate, 1.0):
        fspec = E.FilterSpec(process_noise=0.01, gate=g, lost_timeout=math.inf)
        F = _filters(fspec, spec, x0, decisions=2 * len(stream.status) + 2)
        results[g] = E.estimate_offline(F, rec, t)
    dec = results[gate].decisions[rec[:, S.ID].astype(int)]
    planted = (rec[:, S.FLAGS].astype(int) & S.FLAG_OUTLIER) != 0
    assert planted.sum() > 20
    assert np.all(dec[planted] == E.DEC_REJECTED)
    clean = ~planted
    false_rejects = int(np.sum(dec[clean] == E.DEC_REJECTED))
    assert false_rejects <= stats.binom.ppf(1 - 1e-4, int(clean.sum()), 1 - gate)
    p_true = truth(t)[0]
    rms = {g: np.sqrt(np.mean(np.sum((r.pos - p_true)[t > 2] ** 2, 1))) for g, r in results.items()}
    assert rms[gate] < rms[1.0] / 3


# ------------------------------------------------------------------- 6. lost, re-acquired


def test_lost_after_the_timeout_and_reacquired():
    timeout = 0.5
    spec = S.SensingSpec(
        fix=S.FixSource(rate=10, latency=0.1, jitter=0.05, noise=0.05, half_angle=30.0),
        seed=27,
    )

    def weave(tt):  # under the UAV and out of its cone (radius 10 tan 30 = 5.8 m) and back
        tt = np.asarray(tt, dtype=float)
        w, a = 0.5, 9.0
        z = np.zeros_like(tt)
        p = np.stack([a * np.sin(w * tt), z, z], 1)
        return (
            p,
            np.stack([a * w * np.cos(w * tt), z, z], 1),
            np.stack([-a * w * w * p[:, 0], z, z], 1),
        )

    T = 1600
    t = np.arange(T) * H
    rec, (stream,) = _records(spec, t[-1], truth=weave, uav_at=_hovering)
    fspec = E.FilterSpec(process_noise=0.5, gate=0.9999, lost_timeout=timeout)
    F = _filters(fspec, spec, np.r_[0.0, 0.0, 0.0, 4.5, 0.0, 0.0], 2 * len(stream.status) + 2)
    out = E.estimate_offline(F, rec, t)
    # expected age: since the latest capture among the accepted records arrived by t_k
    accepted = out.decisions[rec[:, S.ID].astype(int)] != E.DEC_REJECTED
    assert out.counters["rejected"] <= 2
    last = np.full(T, -math.inf)
    for r in rec[accepted]:
        k = int(np.ceil(r[S.T_ARRIVAL] / H - 1e-9))
        if k < T:
            last[k:] = np.maximum(last[k:], r[S.T_CAPTURE])
    seen = last > -math.inf
    np.testing.assert_allclose(out.age[seen], (t - last)[seen], rtol=0, atol=1e-12)
    expect = np.where(~seen, E.SEARCHING, np.where(t - last > timeout, E.LOST, E.TRACKING))
    np.testing.assert_array_equal(out.status, expect)
    # several losses and re-acquisitions happened
    rises = np.flatnonzero((out.status[1:] == E.LOST) & (out.status[:-1] == E.TRACKING))
    clears = np.flatnonzero((out.status[1:] == E.TRACKING) & (out.status[:-1] == E.LOST))
    assert len(rises) >= 2 and len(clears) >= 2
    assert out.counters["reacquired"] == len(clears)
    # while lost the estimate follows the prediction: finite, its uncertainty growing
    lost = out.status == E.LOST
    assert np.all(np.isfinite(out.pos[lost]))
    for a in rises:
        b = a + 1
        while b < T and out.status[b] == E.LOST:
            b += 1
        assert np.all(np.diff(out.est[a + 1 : b, E.E_SIGMA_XY]) > 0)
    # after each re-acquisition (the platform turned while unseen) the estimate is back within
    # a few fix-noise std of the truth within a second
    p_true = weave(t)[0]
    for c in clears:
        window = slice(c + 50, c + 60)
        if window.stop <= T:
            assert np.all(np.abs(out.pos[window, 0] - p_true[window, 0]) < 0.3)


def test_search_height_covers_the_k_sigma_disc():
    half = math.radians(30.0)
    assert E.search_height(0.5, math.tan(half), 3.0, 2.0, 30.0) == pytest.approx(
        3 * 0.5 / math.tan(half)
    )
    assert E.search_height(0.01, math.tan(half), 3.0, 2.0, 30.0) == 2.0
    assert E.search_height(100.0, math.tan(half), 3.0, 2.0, 30.0) == 30.0


# --------------------------------------------------------- 7. online = offline, chunking


def test_online_loop_equals_offline_and_ignores_chunking():
    spec = S.SensingSpec(
        fix=S.FixSource(rate=10, latency=0.1, jitter=0.08, noise=0.05, half_angle=85,
                        dropout=0.1),
        link=S.LinkSource(rate=3, latency=0.2, jitter=0.1, position_noise=0.3),
        seed=28,
    )  # fmt: skip
    T = 500
    t = np.arange(T) * H
    p, v, a = _truth_cv(t)
    # ZOH-consistent truth: constant-acceleration pieces exact at the samples
    plat_kin = np.zeros((T, 1, 3, 3))
    uav_kin = np.zeros((T, 1, 3, 3))
    plat_kin[0, 0, 0], plat_kin[0, 0, 1] = p[0], v[0]
    for k in range(1, T):
        acc = a[k]
        plat_kin[k, 0, 2] = acc
        plat_kin[k, 0, 0] = plat_kin[k - 1, 0, 0] + H * plat_kin[k - 1, 0, 1] + 0.5 * H * H * acc
        plat_kin[k, 0, 1] = plat_kin[k - 1, 0, 1] + H * acc
    uav_kin[:, 0] = plat_kin[:, 0]
    uav_kin[:, 0, 0] += [0.0, 0.0, 10.0]
    fspec = E.FilterSpec(process_noise=0.3)
    x0 = np.r_[p[0], v[0]]
    runs = []
    for chunk in (8192, 37):
        bank = S.SensorBank(spec, 1, H, chunk=chunk)
        F = _filters(fspec, spec, x0)
        runs.append(E.run_online(bank, F, uav_kin, plat_kin, with_truth=True))
    assert runs[0].tobytes() == runs[1].tobytes()

    def kin_at(tt):  # the same ZOH truth at capture times, forward from t_{k-1}
        k = np.clip(np.ceil(tt / H - 1e-12).astype(int), 1, T - 1)
        dt = (tt - (k - 1) * H)[:, None]
        acc = plat_kin[k, 0, 2]
        pos = plat_kin[k - 1, 0, 0] + dt * plat_kin[k - 1, 0, 1] + 0.5 * dt * dt * acc
        return pos, plat_kin[k - 1, 0, 1] + dt * acc, acc

    rec, _ = _records(spec, t[-1], truth=kin_at)
    F = _filters(fspec, spec, x0)
    off = E.estimate_offline(F, rec, t)
    online = runs[0][:, 0]
    scale = 1.0 + np.abs(off.pos).max()
    assert np.abs(online[:, :6] - off.est[:, :6]).max() <= ROUNDING * scale
    np.testing.assert_array_equal(online[:, E.E_STATUS], off.est[:, E.E_STATUS])
    assert np.all(np.isfinite(online[:, E.E_NEES]))


# ------------------------------------------------------ 8. one process noise per filter


def test_each_filter_runs_with_its_own_process_noise():
    # filter i of a bank given (q0, q1) equals a one-filter bank given q_i, bit for bit, and
    # the two differ (q reaches the prediction)
    spec = S.SensingSpec(
        fix=S.FixSource(rate=10, latency=0.1, jitter=0.08, noise=0.05, half_angle=85),
        seed=29,
    )
    T = 300
    t = np.arange(T) * H
    rec, _ = _records(spec, t[-1])
    x0 = np.array([0.5, -0.5, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    qs = (0.3, 0.003)
    bank = E.PlatformFilters(E.FilterSpec(model="ca", process_noise=qs), 2, H, spec)
    outs = []
    for i, q in enumerate(qs):
        bank.reset(i, x0[:3], x0[3:6], x0[6:9])
        got = E.estimate_offline(bank, rec, t, i=i)
        one = _filters(E.FilterSpec(model="ca", process_noise=q), spec, x0)
        ref = E.estimate_offline(one, rec, t)
        assert got.est.tobytes() == ref.est.tobytes()
        assert got.cov.tobytes() == ref.cov.tobytes()
        outs.append(got)
    assert np.abs(outs[0].cov[-1] - outs[1].cov[-1]).max() > 1e-6


def test_a_process_noise_list_needs_one_value_per_filter():
    with pytest.raises(E.EstimationError, match=r"^estimation\.process_noise: needs 2 values"):
        E.PlatformFilters(
            E.FilterSpec(process_noise=(0.1, 0.2, 0.3)), 2, H, S.SensingSpec(fix=S.FixSource())
        )


# ---------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"model": "ekf"}, "estimation.model: must be 'cv' or 'ca'"),
        ({"process_noise": 0.0}, "estimation.process_noise: must be > 0"),
        ({"process_noise": (0.1, -1.0)}, "estimation.process_noise: every value must be > 0"),
        ({"process_noise": ()}, "estimation.process_noise: every value must be > 0"),
        ({"gate": 0.0}, "estimation.gate: must be in (0, 1]"),
        ({"gate": 1.5}, "estimation.gate: must be in (0, 1]"),
        ({"lost_timeout": 0.0}, "estimation.lost_timeout: must be > 0"),
        ({"fix_noise": 0.0}, "estimation.fix_noise: must be > 0"),
        ({"initial_std": (0.0, 1.0, 1.0)}, "estimation.initial_std: position and velocity"),
        ({"horizon": -1.0}, "estimation.horizon: must be >= 0"),
    ],
)
def test_bad_filter_input_names_the_field(kw, message):
    with pytest.raises(E.EstimationError) as info:
        E.FilterSpec(**kw)
    assert str(info.value).startswith(message)


def test_without_a_sensing_spec_the_noises_and_horizon_are_needed():
    with pytest.raises(E.EstimationError, match=r"^estimation\.horizon: needed"):
        E.FilterSpec().packed(H)
    with pytest.raises(E.EstimationError, match=r"^estimation\.fix_noise: needed"):
        E.FilterSpec(horizon=0.2).packed(H)
    fp = E.FilterSpec(horizon=0.2, fix_noise=0.05, link_position_noise=0.3,
                      link_velocity_noise=0.1).packed(H)  # fmt: skip
    np.testing.assert_allclose(fp[E.F_R_FIX : E.F_R_FIX + 3], 0.05**2)
    np.testing.assert_allclose(fp[E.F_R_LINK : E.F_R_LINK + 6], [0.09] * 3 + [0.01] * 3)
