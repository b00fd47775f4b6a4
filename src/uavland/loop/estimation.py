"""A Kalman filter per UAV for its platform, fed by late fixes and fused at their capture time.

State (world frame, stacked by derivative order): x = [p (3), v (3)] for the constant-velocity
model (``model: cv``, white acceleration of spectral density q, m^2/s^3) or x = [p, v, a (3)] for
the constant-acceleration model (``ca``, white jerk, q in m^2/s^5). Per axis, over dt,

    F1 = [[1, dt], [0, 1]],            Q1 = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]                (cv)
    F1 = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]],
    Q1 = q [[dt^5/20, dt^4/8, dt^3/6], [dt^4/8, dt^3/3, dt^2/2], [dt^3/6, dt^2/2, dt]]      (ca)

and F = F1 (x) I3, Q = Q1 (x) I3 (the exact discretisation, so that predicting over dt1 then dt2
equals predicting over dt1 + dt2). Measurements select the leading states (H = [I 0]):

* a fix: z = r + p_uav_estimate(t_c) (the record's anchor), the platform's position, R = diag of
  the fix noise^2 plus the own position noise^2;
* a link report: z = p (R = position noise^2), and, with ``use_link_velocity``, z = [p, v].

Update (Joseph form, as filterpy's ``KalmanFilter.update``): y = z - H x, S = H P H' + R,
K = P H' S^-1, x += K y, P = (I - K H) P (I - K H)' + K R K'.

Delay: every record carries its capture time. The filter keeps an *anchor* (x, P at t_a, every
record captured up to t_a fused) and a window (a ring) of the records captured since, sorted by
capture time, each with the posterior after it. An arriving record is inserted at its capture
time and the posteriors from there on are recomputed (predict to each capture time, gate,
update); the last one, predicted to t_k, is the estimate. So the estimate at t_k equals the
filter run on the time-sorted sequence of the records arrived by t_k, whatever order they arrived
in (gate decisions of the later records included), and a record arriving in capture order costs
one update. Entries captured before t_k - ``horizon`` leave the window (their posterior becomes
the anchor); a record that arrives older than the anchor is dropped (counted ``too_late``).
``ignore_latency`` fuses each record at its arrival time, as if captured then, with the UAV's
current position estimate as the fix's anchor (what a filter unaware of the delay does).

Gating: while tracking, a record whose innovation's NIS = y' S^-1 y exceeds the chi-square
quantile ``gate`` (for dim y degrees of freedom) is rejected. Lost target: the status is
SEARCHING before the first accepted record, TRACKING while the last accepted one was captured at
most ``lost_timeout`` s ago, LOST after. A record arriving while not tracking is fused without the
gate (re-acquisition); after a loss the covariance is first inflated by diag(reacquire std^2),
admitting that the platform may have manoeuvred beyond the model while unseen.

Safe behaviour for the engine (the filter only reports the status): on SEARCHING or LOST the UAV
stops descending: it holds its height, or climbs towards :func:`search_height` so that the cone's
footprint covers the predicted platform's k-sigma disc, and keeps following the prediction
horizontally (the estimate stays defined; its covariance grows); it resumes the approach when the
status is TRACKING again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from uavland.loop._filter_kernels import (
    ACCEPTED,
    DEC_ACCEPTED,
    DEC_REACQUIRED,
    DEC_REJECTED,
    E_ACC,
    E_ACCEPTED,
    E_AGE,
    E_NEES,
    E_NEES_POS,
    E_POS,
    E_REJECTED,
    E_SIGMA_XY,
    E_STATUS,
    E_VEL,
    EST_SIZE,
    F_GATE3,
    F_GATE6,
    F_HORIZON,
    F_IGNORE,
    F_LINK_VEL,
    F_ORDER,
    F_R_FIX,
    F_R_LINK,
    F_REACQUIRE,
    F_SIZE,
    F_TIMEOUT,
    FS_SIZE,
    LOST,
    OVERFLOW,
    Q_FILTER,
    REACQUIRED,
    REJECTED,
    RERUNS,
    SEARCHING,
    SLOTS,
    T_ACC_ANCHOR,
    T_ACC_NOW,
    T_ANCHOR,
    T_NOW,
    TOO_LATE,
    TRACKING,
    WINDOW_RECORD,
    XA,
    X,
    _offline_loop,
    _online_chunk,
    filter_finish,
    filter_step,
    search_height,
    sense_and_estimate,
)
from uavland.loop.sensing import RECORD, T_ARRIVAL, SensingSpec, SensorBank

__all__ = [
    "EstimationError",
    "FilterSpec",
    "PlatformFilters",
    "OfflineEstimate",
    "filter_step",
    "filter_finish",
    "sense_and_estimate",
    "search_height",
    "estimate_offline",
    "run_online",
    "SEARCHING",
    "TRACKING",
    "LOST",
    "E_POS",
    "E_VEL",
    "E_ACC",
    "E_AGE",
    "E_STATUS",
    "E_NEES",
    "E_NEES_POS",
    "E_SIGMA_XY",
    "E_ACCEPTED",
    "E_REJECTED",
    "EST_SIZE",
    "DEC_ACCEPTED",
    "DEC_REJECTED",
    "DEC_REACQUIRED",
]


class EstimationError(ValueError):
    """Bad ``estimation:`` input; the message starts with the field's path."""


def _check(path: str, ok: bool, what: str, value) -> None:
    if not ok:
        raise EstimationError(f"{path}: {what} (got {value!r})")


@dataclass(frozen=True)
class FilterSpec:
    """The platform filter of every UAV.

    model: "cv" or "ca"; process_noise: q (m^2/s^3 for cv, m^2/s^5 for ca), one for every
    filter or a tuple of one per filter (UAV); gate: chi-square
    probability of the NIS gate in (0, 1], 1 disables it; lost_timeout: s; ignore_latency: fuse at
    arrival; use_link_velocity: fuse the link's velocity; fix_noise, link_position_noise,
    link_velocity_noise: std per axis (m, m/s) the filter assumes, None: the sensing spec's (the
    fix's combined with the own position noise, exact while that is white); initial_std:
    (position, velocity, acceleration) std of the prior; reacquire_std: the same, added on
    re-acquisition; horizon: s, the oldest
    capture the filter can still fuse in its place, None: the sensing's longest latency + 2 h.
    """

    model: str = "cv"
    process_noise: float | tuple[float, ...] = 1.0
    gate: float = 0.999
    lost_timeout: float = 1.0
    ignore_latency: bool = False
    use_link_velocity: bool = True
    fix_noise: tuple[float, float, float] | None = None
    link_position_noise: tuple[float, float, float] | None = None
    link_velocity_noise: tuple[float, float, float] | None = None
    initial_std: tuple[float, float, float] = (1.0, 1.0, 1.0)
    reacquire_std: tuple[float, float, float] = (0.0, 1.0, 1.0)
    horizon: float | None = None

    def __post_init__(self) -> None:
        p = "estimation"
        _check(f"{p}.model", self.model in ("cv", "ca"), "must be 'cv' or 'ca'", self.model)
        q = self.process_noise
        if isinstance(q, (tuple, list)):
            ok = len(q) > 0 and all(_finite(a) and a > 0 for a in q)
            _check(f"{p}.process_noise", ok, "every value must be > 0 and finite", q)
            object.__setattr__(self, "process_noise", tuple(float(a) for a in q))
        else:
            _check(f"{p}.process_noise", _finite(q) and q > 0, "must be > 0 and finite", q)
        g = self.gate
        _check(f"{p}.gate", _finite(g) and 0 < g <= 1, "must be in (0, 1]", g)
        t = self.lost_timeout
        _check(f"{p}.lost_timeout", isinstance(t, (int, float)) and t > 0, "must be > 0", t)
        for name in ("fix_noise", "link_position_noise", "link_velocity_noise"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _stds(f"{p}.{name}", v, positive=True))
        for name in ("initial_std", "reacquire_std"):
            object.__setattr__(self, name, _stds(f"{p}.{name}", getattr(self, name), False))
        _check(
            f"{p}.initial_std",
            self.initial_std[0] > 0 and self.initial_std[1] > 0,
            "position and velocity must be > 0",
            self.initial_std,
        )
        if self.horizon is not None:
            hz = self.horizon
            _check(f"{p}.horizon", _finite(hz) and hz >= 0, "must be >= 0 and finite", hz)

    @property
    def order(self) -> int:
        return 2 if self.model == "cv" else 3

    def process_noises(self, n: int) -> np.ndarray:
        """(n,) q of each of n filters."""
        q = self.process_noise
        if isinstance(q, tuple):
            _check("estimation.process_noise", len(q) == n, f"needs {n} values", q)
            return np.asarray(q, dtype=float)
        return np.full(n, float(q))

    def packed(self, h: float, sensing: SensingSpec | None = None) -> np.ndarray:
        """(F_SIZE,) for the kernels, at control period h (s)."""
        fp = np.zeros(F_SIZE)
        fp[F_ORDER] = self.order
        fp[F_GATE3] = math.inf if self.gate >= 1 else chi2.ppf(self.gate, 3)
        fp[F_GATE6] = math.inf if self.gate >= 1 else chi2.ppf(self.gate, 6)
        fp[F_TIMEOUT] = self.lost_timeout
        fp[F_IGNORE] = float(self.ignore_latency)
        fp[F_LINK_VEL] = float(self.use_link_velocity)
        if self.horizon is not None:
            fp[F_HORIZON] = self.horizon
        elif sensing is not None:
            fp[F_HORIZON] = sensing.max_latency + 2.0 * h
        else:
            raise EstimationError("estimation.horizon: needed without a sensing spec")
        fp[F_R_FIX : F_R_FIX + 3] = np.square(self._noise("fix_noise", sensing))
        fp[F_R_LINK : F_R_LINK + 3] = np.square(self._noise("link_position_noise", sensing))
        fp[F_R_LINK + 3 : F_R_LINK + 6] = np.square(self._noise("link_velocity_noise", sensing))
        fp[F_REACQUIRE : F_REACQUIRE + 9] = np.repeat(np.square(self.reacquire_std), 3)
        return fp

    def _noise(self, name: str, sensing: SensingSpec | None) -> np.ndarray:
        v = getattr(self, name)
        if v is not None:
            return np.asarray(v, dtype=float)
        if sensing is None:
            raise EstimationError(f"estimation.{name}: needed without a sensing spec")
        own = np.asarray(sensing.own.position_noise)
        if name == "fix_noise" and sensing.fix is not None:
            return np.sqrt(np.square(sensing.fix.noise) + np.square(own))
        if name != "fix_noise" and sensing.link is not None:
            src = sensing.link
            return np.asarray(
                src.position_noise if name == "link_position_noise" else src.velocity_noise
            )
        return np.ones(3)  # a source that is off: never used


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _stds(path: str, v, positive: bool) -> tuple[float, float, float]:
    if _finite(v):
        v = (v, v, v)
    ok = isinstance(v, (tuple, list)) and len(v) == 3 and all(_finite(a) for a in v)
    _check(path, ok, "must be a number or three numbers", v)
    ok = all(a > 0 for a in v) if positive else all(a >= 0 for a in v)
    _check(path, ok, "must be > 0" if positive else "must be >= 0", v)
    return tuple(float(a) for a in v)  # type: ignore[return-value]


# ------------------------------------------------------------------------------ Python side


class PlatformFilters:
    """The preallocated filters of n UAVs: ``fp`` (F_SIZE,), ``fv`` (n, SLOTS + W, 9), ``fm``
    (n, SLOTS + W, 9, 9), ``win`` (n, W, WINDOW_RECORD), ``fs`` (n, FS_SIZE), ``est``
    (n, EST_SIZE), ``decisions`` (n, D).

    h: s, the control period; sensing: the spec the default noises and horizon come from;
    decisions: how many record ids to keep final decisions for (0: none)."""

    def __init__(
        self,
        spec: FilterSpec,
        n: int,
        h: float,
        sensing: SensingSpec | None = None,
        decisions: int = 0,
    ) -> None:
        self.spec, self.n, self.h = spec, n, float(h)
        self.fp = spec.packed(h, sensing)
        rates = (
            0.0
            if sensing is None
            else sum(s.rate for s in (sensing.fix, sensing.link) if s is not None)
        )
        cap = math.ceil(max(rates, 1.0 / h) * (self.fp[F_HORIZON] + 2.0 * h)) + 8
        self.fv = np.zeros((n, SLOTS + cap, 9))
        self.fm = np.zeros((n, SLOTS + cap, 9, 9))
        self.win = np.zeros((n, cap, WINDOW_RECORD))
        self.fs = np.zeros((n, FS_SIZE))
        self.q = spec.process_noises(n)
        self.est = np.zeros((n, EST_SIZE))
        self.decisions = np.zeros((n, decisions))
        for i in range(n):
            self.reset(i, np.zeros(3), np.zeros(3))

    @property
    def size(self) -> int:
        """Number of states: 6 (cv) or 9 (ca)."""
        return 3 * self.spec.order

    def reset(self, i: int, pos, vel, acc=None, t0: float = 0.0) -> None:
        """Prior of UAV i's filter at t0 (s): mean pos (m), vel (m/s), acc (m/s^2, ca only), with
        the spec's ``initial_std``; status SEARCHING."""
        ds = self.size
        x = np.zeros(9)
        x[:3], x[3:6] = pos, vel
        if acc is not None and ds == 9:
            x[6:9] = acc
        P0 = np.zeros((9, 9))
        P0[np.arange(ds), np.arange(ds)] = np.repeat(np.square(self.spec.initial_std), 3)[:ds]
        for slot in (X, XA):
            self.fv[i, slot] = x
            self.fm[i, slot] = P0
        self.fs[i] = 0.0
        self.fs[i, Q_FILTER] = self.q[i]
        self.fs[i, [T_NOW, T_ANCHOR]] = t0
        self.fs[i, [T_ACC_NOW, T_ACC_ANCHOR]] = -math.inf
        self.decisions[i] = 0.0

    def covariance(self, i: int) -> np.ndarray:
        """(size, size) the current covariance of UAV i's estimate."""
        return self.fm[i, X, : self.size, : self.size].copy()

    def counters(self, i: int) -> dict[str, int]:
        """accepted, rejected, reacquired (final decisions), too_late, overflow, reruns."""
        fs = self.fs[i]
        keys = {
            "accepted": ACCEPTED,
            "rejected": REJECTED,
            "reacquired": REACQUIRED,
            "too_late": TOO_LATE,
            "overflow": OVERFLOW,
            "reruns": RERUNS,
        }
        return {k: int(fs[v]) for k, v in keys.items()}


@dataclass(frozen=True)
class OfflineEstimate:
    """The filter's output at every control sample: t (T,) s; est (T, EST_SIZE) (columns
    E_POS ...); cov (T, size, size); decisions (D,) per record id; counters."""

    t: np.ndarray
    est: np.ndarray
    cov: np.ndarray
    decisions: np.ndarray
    counters: dict

    @property
    def pos(self) -> np.ndarray:
        return self.est[:, E_POS : E_POS + 3]

    @property
    def vel(self) -> np.ndarray:
        return self.est[:, E_VEL : E_VEL + 3]

    @property
    def acc(self) -> np.ndarray:
        return self.est[:, E_ACC : E_ACC + 3]

    @property
    def status(self) -> np.ndarray:
        return self.est[:, E_STATUS].astype(np.int64)

    @property
    def age(self) -> np.ndarray:
        return self.est[:, E_AGE]

    @property
    def nees(self) -> np.ndarray:
        return self.est[:, E_NEES]

    @property
    def nees_pos(self) -> np.ndarray:
        return self.est[:, E_NEES_POS]


def estimate_offline(
    filters: PlatformFilters,
    records: np.ndarray,
    t: np.ndarray,
    own_pos: np.ndarray | None = None,
    truth: np.ndarray | None = None,
    i: int = 0,
) -> OfflineEstimate:
    """Run UAV i's filter (as reset) over samples t (T,) s on records (D, RECORD) sorted by
    arrival (:meth:`Stream.merge`), each fed at the first t_k >= its arrival. own_pos: (T, 3)
    m, the UAV's own position estimate per sample (used when latency is ignored); truth:
    (T, 3, 3) platform position, velocity, acceleration for the NEES."""
    T = len(t)
    records = np.ascontiguousarray(records, dtype=float)
    if records.shape[0] > 1 and np.any(np.diff(records[:, T_ARRIVAL]) < 0):
        raise ValueError("records must be sorted by arrival time")
    own = np.zeros((T, 3)) if own_pos is None else np.ascontiguousarray(own_pos, dtype=float)
    tr = np.empty((0, 3, 3)) if truth is None else np.ascontiguousarray(truth, dtype=float)
    est = np.zeros((T, EST_SIZE))
    ds = filters.size
    cov = np.zeros((T, ds, ds))
    buf = np.zeros((filters.n, max(records.shape[0], 1), RECORD))
    _offline_loop(
        i, np.ascontiguousarray(t, dtype=float), records, own, tr, filters.fp, filters.fv,
        filters.fm, filters.win, filters.fs, filters.est, filters.decisions, buf,
        np.zeros((filters.n, 6)), est, cov,
    )  # fmt: skip
    return OfflineEstimate(
        t=np.asarray(t, dtype=float),
        est=est,
        cov=cov,
        decisions=filters.decisions[i].copy(),
        counters=filters.counters(i),
    )


def run_online(
    bank: SensorBank,
    filters: PlatformFilters,
    uav_kin: np.ndarray,
    plat_kin: np.ndarray,
    with_truth: bool = False,
    record: bool = True,
) -> np.ndarray:
    """The engine's pattern on a given true trajectory: samples t_k = k h, k < T, in chunks
    of ``bank.chunk``, one :func:`sense_and_estimate` per UAV and sample.

    uav_kin, plat_kin: (T, n, 3, 3) true position, velocity, held acceleration (m, m/s,
    m/s^2) of each UAV and platform at each sample. Returns est (T, n, EST_SIZE) (empty
    (0, n, EST_SIZE) when ``record`` is False)."""
    T, n = uav_kin.shape[:2]
    est_out = np.zeros((T if record else 0, n, EST_SIZE))
    uk = np.ascontiguousarray(uav_kin, dtype=float)
    pk = np.ascontiguousarray(plat_kin, dtype=float)
    for k0 in range(0, T, bank.chunk):
        k1 = min(k0 + bank.chunk, T)
        bank.refill(k0, k1)
        _online_chunk(
            k0, k1, bank.h, uk, pk, with_truth, bank.sp, bank.ss, bank.dn, bank.du, bank.ring,
            bank.out, bank.own_par, bank.own_draws, bank.own_err, bank.own_est, filters.fp,
            filters.fv, filters.fm, filters.win, filters.fs, filters.est, filters.decisions,
            est_out,
        )  # fmt: skip
    for i in range(n):
        filter_finish(i, filters.fp, filters.fv, filters.fm, filters.win, filters.fs,
                      filters.decisions)  # fmt: skip
    return est_out
