"""Landing, clearance and Lyapunov checks along a trajectory.

"Landed" is not defined in the paper. Here pair i is *landed* at a sample when

    |uav_pos_i - landing_point_i| <= position_tol   and   |uav_vel_i - platform_vel_i| <= speed_tol

where landing_point_i = platform_pos_i + (0, 0, rv_i + rp_i) (the point eq. 4 pulls the UAV to),
and its *landing time* is the first time from which it stays landed to the end of the run
(located between samples on the dense output with Brent's method).
Both tolerances are parameters (:class:`LandingCriteria`).

Touchdown. Pair i *touches down* at the first time its UAV's surface comes within position_tol
of its platform's surface on the platform's top cap (the UAV centre at least
``model.potentials.LANDING_CAP`` (rp_i + rv_i) above the platform centre): the gap
|uav_pos_i - platform_pos_i| - (rp_i + rv_i) <= position_tol, both conditions together refined
between samples with Brent's method (a UAV coming in from the side touches down where it
reaches the cap). The touchdown speed is |uav_vel_i - platform_vel_i| then (m/s), and the
touchdown is *hard* when that exceeds ``LandingCriteria.hard_landing_speed``. The paper's law
approaches the landing point asymptotically, so the gap itself reaches 0 only in the limit.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from scipy.optimize import brentq

from uavland.model import potentials as pt
from uavland.model.control import ControlLaw
from uavland.model.params import Params
from uavland.model.state import norms
from uavland.scenario.landing import LandingCriteria

if TYPE_CHECKING:
    from uavland.compiled import Kernels

__all__ = [
    "TrajectoryDiagnostics",
    "PairMetrics",
    "Metrics",
    "evaluate_trajectory",
    "compiled_diagnostics",
    "landing_error",
    "compute_metrics",
    "CLEARANCE_KINDS",
]

CLEARANCE_KINDS = pt.CLEARANCE_KINDS  # defined once, in the model


class TrajectoryDiagnostics(NamedTuple):
    """Per-sample quantities computed from the states (T samples)."""

    lyapunov: np.ndarray  # (T,) L of eq. (14); L_rel for the "relative" law
    lyapunov_rate: np.ndarray  # (T,) grad L . xdot under the law that was run
    dissipation: np.ndarray  # (T,) -sum(delta v^2), the rate the stability proof predicts
    # (for "relative": -sum(delta_v w^2) - sum(delta_p (u - w)^2))
    breakdown: dict[str, np.ndarray]  # part of L -> (T,)
    clearance: dict[str, np.ndarray]  # kind -> (T,) smallest gap (m), NaN if nothing to measure
    # (T, 2 n, 3) the law's commanded acceleration, m/s^2, when the compiled diagnostics give
    # it (feasibility.commanded_acceleration's values, to rounding); else None
    accel: np.ndarray | None = None


def evaluate_trajectory(
    y: np.ndarray,
    params: Params,
    law: ControlLaw,
    *,
    compiled: bool = True,
    interaction_radius: float | None = None,
    model: Kernels | None = None,
) -> TrajectoryDiagnostics:
    """L, dL/dt, the breakdown of L and the smallest gaps for each state row of y (T, 12 n).

    dL/dt is evaluated as the exact gradient of L dotted with the closed-loop xdot, so it is
    the true rate of change of L for any law (not the rate the law's designer assumed).
    compiled: use the numba kernels when the law has one (the loop below is the reference);
    interaction_radius: evaluate the cut L of :mod:`uavland.compiled` (compiled only);
    model: the run's compiled kernels, when the caller has them (then ``compiled`` and
    ``interaction_radius`` are those of the model).
    """
    if model is None and (compiled or interaction_radius is not None):
        from uavland.compiled import compiled_model

        model = compiled_model(params, law, interaction_radius)
    if model is not None:
        return compiled_diagnostics(y, model)
    T = y.shape[0]
    lyap = np.empty(T)
    rate = np.empty(T)
    dissipation = np.empty(T)
    breakdown: dict[str, np.ndarray] = {}
    clearance = {kind: np.full(T, np.nan) for kind in CLEARANCE_KINDS}
    for k in range(T):
        x = y[k]
        parts = law.lyapunov_breakdown(x, params)  # L (eq. 14), or the law's own (L_rel)
        for key, value in parts.items():
            breakdown.setdefault(key, np.empty(T))[k] = value
        lyap[k] = sum(parts.values())
        rate[k] = law.lyapunov_rate(x, params)
        dissipation[k] = law.dissipation(x, params)
        gaps = pt.clearances(x, params)
        for kind, arr in zip(CLEARANCE_KINDS, gaps, strict=True):
            if arr.size and np.isfinite(np.min(arr)):  # n = 1: the pair matrix is all +inf
                clearance[kind][k] = np.min(arr)
    # A kind with nothing to measure (q = 0, or n = 1 for pairs) stays NaN.
    return TrajectoryDiagnostics(lyap, rate, dissipation, breakdown, clearance)


def compiled_diagnostics(y: np.ndarray, model: Kernels) -> TrajectoryDiagnostics:
    """:class:`TrajectoryDiagnostics` for states y (T, 12 n) from the compiled model.

    Same quantities and conventions as the numpy loop of :func:`evaluate_trajectory`: kinds
    with nothing to measure (q = 0; n = 1 for the pair kinds) are NaN. With an interaction
    radius, L and its rate are those of the cut L, and the pair gaps cover the pairs within
    the radius (NaN if none).
    """
    y = np.ascontiguousarray(np.atleast_2d(y), dtype=float)
    parts, rate, diss, gaps, accel = model.diagnostics(y)
    gaps = np.where(np.isfinite(gaps), gaps, np.nan)
    breakdown = {key: parts[:, k].copy() for k, key in enumerate(pt.BREAKDOWN_KEYS)}
    clearance = {kind: gaps[:, k].copy() for k, kind in enumerate(CLEARANCE_KINDS)}
    return TrajectoryDiagnostics(parts.sum(axis=1), rate, diss, breakdown, clearance, accel)


def landing_point(platform_pos: np.ndarray, params: Params) -> np.ndarray:
    """(..., n, 3): platform centre raised by rv_i + rp_i (eq. 4)."""
    point = np.array(platform_pos, dtype=float)
    point[..., 2] += params.platform_radius + params.uav_radius
    return point


def landing_error(uav_pos: np.ndarray, platform_pos: np.ndarray, params: Params) -> np.ndarray:
    """(..., n): distance from each UAV centre to its landing point (m)."""
    return norms(uav_pos - landing_point(platform_pos, params))


@dataclass(frozen=True)
class PairMetrics:
    """Outcome for pair i."""

    pair: int
    landed: bool
    landing_time: float | None  # s; first time from which it stays landed to the end
    final_landing_error: float  # m
    final_relative_speed: float  # m/s
    final_target_distance: float  # m, platform centre to its target centre
    inside_target: bool  # platform centre inside the target sphere (radius r_tau_i)
    max_height_change: float  # m, largest |zv_i(t) - zv_i(0)|
    # vehicle envelope over the whole run, t = 0 included (uavland.analysis.feasibility)
    uav_peak_accel: float = float("nan")  # m/s^2, peak |commanded acceleration|
    uav_peak_speed: float = float("nan")  # m/s
    platform_peak_accel: float = float("nan")  # m/s^2
    platform_peak_speed: float = float("nan")  # m/s
    # s over each limit of the scenario's vehicles: section; None where no limit is set
    uav_time_over_accel: float | None = None
    uav_time_over_speed: float | None = None
    platform_time_over_accel: float | None = None
    platform_time_over_speed: float | None = None
    touchdown_time: float | None = None  # s; first contact on the top cap (module docstring)
    touchdown_speed: float | None = None  # m/s; |uav_vel_i - platform_vel_i| at touchdown
    hard_landing: bool | None = None  # touchdown_speed > LandingCriteria.hard_landing_speed
    # touchdown mode (landing: {mode: touchdown}; None otherwise): the deck event's kind
    # ("soft", "hard", "missed"), the speeds relative to the deck along its normal (down) and
    # across it (m/s), the offset from the deck's centre (m), the tilt (deg: the deck's, or a
    # 6-DoF UAV's), whether the deck was quiescent, when the final descent last began and when
    # the UAV first began to align over its deck (s)
    touchdown_kind: str | None = None
    touchdown_vertical_speed: float | None = None
    touchdown_horizontal_speed: float | None = None
    touchdown_offset: float | None = None
    touchdown_tilt: float | None = None
    touchdown_deck_quiescent: bool | None = None
    touchdown_descent_start: float | None = None
    touchdown_align_start: float | None = None  # s: when it first began to align over its deck
    # sensing: (None otherwise): the RMS error of the UAV's estimate of its platform's position
    # (m) and velocity (m/s) over the run, its mean NEES while tracking (the filter's
    # consistency: the state's dimension on average), the time without a recent fix (s), the
    # fixes the filter accepted and rejected
    estimate_position_rms: float | None = None
    estimate_velocity_rms: float | None = None
    estimate_nees: float | None = None
    estimate_time_without_fix: float | None = None
    estimate_fixes_accepted: int | None = None
    estimate_fixes_rejected: int | None = None


@dataclass(frozen=True)
class Metrics:
    """Outcome of one run; ``to_dict()`` is what summary.json holds."""

    pairs: list[PairMetrics]
    all_landed: bool
    min_clearance: dict[str, float | None]  # kind -> smallest gap over the run (m); None if none
    lyapunov_initial: float
    lyapunov_final: float
    lyapunov_max_rise: float  # largest L(t_k) - min_{j <= k} L(t_j); <= tolerance for "exact"
    steps: int
    nfev: int
    njev: int
    nlu: int
    envelope_ok: bool = True  # no body over a vehicle limit (True when none is set)
    envelope_violations: list[str] | None = None  # one phrase per exceeded limit

    def to_dict(self) -> dict:
        return asdict(self)


def _length(a: float, b: float, c: float) -> float:
    """|(a, b, c)| in Python floats: the sum of :func:`~uavland.model.state.norms`, without
    numpy's per-call cost (these run inside Brent's method, a few dozen times a pair)."""
    return math.sqrt(a * a + b * b + c * c)


def _pair_at(result, i: int, t: float) -> list[float]:
    """Pair i's 12 state entries at time t (dense output) as Python floats (state.py order)."""
    x = result.state_at(t)
    return x[12 * i : 12 * i + 12].tolist()


def _landing_margin(result, i: int, t: float) -> float:
    """<= 0 where pair i meets both landing tolerances at time t (dense output)."""
    s = _pair_at(result, i, t)
    params = result.scenario.params
    lift = float(params.platform_radius[i] + params.uav_radius[i])  # as landing_point
    err = _length(s[0] - s[6], s[1] - s[7], s[2] - (s[8] + lift)) / result.landing.position_tol
    speed = _length(s[3] - s[9], s[4] - s[10], s[5] - s[11]) / result.landing.speed_tol
    return max(err, speed) - 1.0


def _landing_time(result, i: int, landed: np.ndarray) -> float | None:
    """First time from which pair i stays landed to the end; refined between samples."""
    t = result.t
    if landed.size == 0 or not landed[-1]:
        return None
    not_landed = np.nonzero(~landed)[0]
    if not_landed.size == 0:
        return float(t[0])
    k = not_landed[-1]
    lo, hi = float(t[k]), float(t[k + 1])
    if _landing_margin(result, i, lo) > 0 >= _landing_margin(result, i, hi):
        return float(brentq(lambda tt: _landing_margin(result, i, tt), lo, hi, xtol=1e-9))
    return hi


def _own_gap(result, i: int, t: float) -> tuple[float, float, float]:
    """(surface gap, height of UAV centre over platform centre, relative speed) of pair i."""
    s = _pair_at(result, i, t)
    params = result.scenario.params
    reach = float(params.uav_radius[i] + params.platform_radius[i])
    speed = _length(s[3] - s[9], s[4] - s[10], s[5] - s[11])
    return _length(s[0] - s[6], s[1] - s[7], s[2] - s[8]) - reach, s[2] - s[8], speed


def _touchdown(result, i: int, near: np.ndarray) -> tuple[float | None, float | None]:
    """(time, relative speed) of pair i's first touchdown (module docstring), or (None, None).

    near: (T,) bool, sample k within position_tol on the top cap."""
    hits = np.nonzero(near)[0]
    if hits.size == 0:
        return None, None
    k = int(hits[0])
    t = float(result.t[k])
    if k > 0:
        tol = result.landing.position_tol
        params = result.scenario.params
        cap = pt.LANDING_CAP * float(params.uav_radius[i] + params.platform_radius[i])

        def margin(tt):
            gap, height, _ = _own_gap(result, i, tt)
            return _near_margin(gap - tol, cap - height)

        lo = float(result.t[k - 1])
        if margin(lo) > 0 >= margin(t):
            t = float(brentq(margin, lo, t, xtol=1e-9))
    return t, _own_gap(result, i, t)[2]


def _near_margin(over_tol: float, below_cap: float) -> float:
    """<= 0 where a UAV is near its platform's top cap: its surface gap within position_tol
    (over_tol <= 0) and its centre at least LANDING_CAP reach above the platform's
    (below_cap <= 0); a touchdown between samples is where this first reaches 0."""
    return max(over_tol, below_cap)


def _tracked(result):
    """The sampled run's per-sample summary when it was tracked with this Result's landing
    tolerances (uavland.solvers.sampled_dense.SampleSummary), else None."""
    summary = getattr(result, "sample_summary", None)
    crit = result.landing
    if summary is None or (summary.position_tol, summary.speed_tol) != (
        crit.position_tol,
        crit.speed_tol,
    ):
        return None
    return summary


def _pair_margin(s, point_lift: float, crit: LandingCriteria) -> float:
    """<= 0 where the pair state s (a PairState) meets both landing tolerances."""
    point = s.platform_pos + np.array([0.0, 0.0, point_lift])
    err = np.linalg.norm(s.uav_pos - point) / crit.position_tol
    speed = np.linalg.norm(s.uav_vel - s.platform_vel) / crit.speed_tol
    return max(err, speed) - 1.0


def _tracked_landing_time(result, summary, i: int, landed_at_end: bool) -> float | None:
    """:func:`_landing_time` over every control sample (the run's SampleSummary): refined on
    the exact solution over the interval after the last not-landed sample."""
    last = int(summary.events[0, i])
    if not landed_at_end or last == summary.samples:
        return None
    if last < 0:
        return float(result.t[0])
    lift = float(result.scenario.params.platform_radius[i] + result.scenario.params.uav_radius[i])
    lo, hi = float(summary.segments[0, i, 0]), summary.segment_end(0, i)

    def margin(tt):
        return _pair_margin(summary.pair_state(0, i, tt), lift, result.landing)

    if margin(lo) > 0 >= margin(hi):
        return float(brentq(margin, lo, hi, xtol=1e-9))
    return hi


def _tracked_touchdown(result, summary, i: int) -> tuple[float | None, float | None]:
    """:func:`_touchdown` over every control sample, refined on the exact solution."""
    first = int(summary.events[1, i])
    if first < 0:
        return None, None
    if first == 0:
        return float(result.t[0]), _own_gap(result, i, float(result.t[0]))[2]
    params = result.scenario.params
    reach = float(params.uav_radius[i] + params.platform_radius[i])
    tol = result.landing.position_tol

    def margin(tt):
        s = summary.pair_state(1, i, tt)
        rel = s.uav_pos - s.platform_pos
        return _near_margin(
            float(np.linalg.norm(rel) - reach) - tol, pt.LANDING_CAP * reach - float(rel[2])
        )

    lo, t = float(summary.segments[1, i, 0]), summary.segment_end(1, i)
    if margin(lo) > 0 >= margin(t):
        t = float(brentq(margin, lo, t, xtol=1e-9))
    s = summary.pair_state(1, i, t)
    return t, float(np.linalg.norm(s.uav_vel - s.platform_vel))


_KINDS = {1: "soft", 2: "hard", 3: "missed"}


def _deck_touchdown(summary, i: int) -> dict | None:
    """Pair i's deck touchdown as PairMetrics fields (touchdown mode), or None if none."""
    from uavland.solvers import touchdown as tdk

    r = summary.touchdowns[i]
    if not r[tdk.R_TIME] >= 0.0:
        return None
    vertical, horizontal = float(r[tdk.R_VERTICAL]), float(r[tdk.R_HORIZONTAL])
    kind = _KINDS[int(r[tdk.R_KIND])]
    return {
        "touchdown_time": float(r[tdk.R_TIME]),
        "touchdown_speed": math.hypot(vertical, horizontal),
        "hard_landing": kind != "soft",
        "touchdown_kind": kind,
        "touchdown_vertical_speed": vertical,
        "touchdown_horizontal_speed": horizontal,
        "touchdown_offset": float(r[tdk.R_OFFSET]),
        "touchdown_tilt": math.degrees(float(r[tdk.R_TILT])),
        "touchdown_deck_quiescent": bool(r[tdk.R_QUIET]),
        "touchdown_descent_start": None if r[tdk.R_DESCENT] < 0 else float(r[tdk.R_DESCENT]),
        "touchdown_align_start": None if not r[tdk.R_ALIGN] >= 0 else float(r[tdk.R_ALIGN]),
    }


def _estimate(summary, i: int) -> dict:
    """Pair i's estimation numbers as PairMetrics fields (sensing), or nothing."""
    stats = getattr(summary, "estimation", None) if summary is not None else None
    if stats is None:
        return {}
    pos2, vel2, count, nees, tracked, blind, accepted, rejected = (float(v) for v in stats[i])
    return {
        "estimate_position_rms": math.sqrt(pos2 / count) if count else None,
        "estimate_velocity_rms": math.sqrt(vel2 / count) if count else None,
        "estimate_nees": nees / tracked if tracked else None,
        "estimate_time_without_fix": blind,
        "estimate_fixes_accepted": int(accepted),
        "estimate_fixes_rejected": int(rejected),
    }


def _pair_landing(result, summary, i: int, landed, near) -> tuple[float | None, dict]:
    """Pair i's landing time and its touchdown and estimate fields: from the samples of a
    continuous run, from the loop's tracker of a sampled one (its deck event in touchdown mode)."""
    deck = None
    if summary is None:
        landing_time = _landing_time(result, i, landed)
        touch_time, touch_speed = _touchdown(result, i, near)
    elif result.scenario.landing.touchdown:  # landed: a soft touchdown, held on the deck
        deck = _deck_touchdown(summary, i)
        soft = deck is not None and deck["touchdown_kind"] == "soft"
        landing_time = deck["touchdown_time"] if soft else None
        touch_time = touch_speed = None
    else:
        landing_time = _tracked_landing_time(result, summary, i, bool(landed[-1]))
        touch_time, touch_speed = _tracked_touchdown(result, summary, i)
    hard = None if touch_speed is None else touch_speed > result.landing.hard_landing_speed
    fields = {"touchdown_time": touch_time, "touchdown_speed": touch_speed, "hard_landing": hard}
    return landing_time, {**fields, **(deck or {}), **_estimate(summary, i)}


def compute_metrics(result) -> Metrics:
    """Metrics of a :class:`uavland.simulation.result.Result` (consumes the Result only)."""
    params = result.scenario.params
    crit = result.landing
    err = landing_error(result.uav_pos, result.platform_pos, params)
    rel_speed = norms(result.uav_vel - result.platform_vel)
    landed = (err <= crit.position_tol) & (rel_speed <= crit.speed_tol)
    target_dist = norms(result.platform_pos - params.target)
    height_change = np.max(
        np.abs(result.platform_pos[..., 2] - result.platform_pos[0, :, 2]), axis=0
    )
    from uavland.analysis.feasibility import envelope as vehicle_envelope

    env = vehicle_envelope(result)

    def over(key: str, i: int) -> float | None:
        spent = env.time_over[key]
        return None if spent is None else float(spent[i])

    rel = result.uav_pos - result.platform_pos
    reach = params.uav_radius + params.platform_radius
    near = (norms(rel) - reach <= crit.position_tol) & (rel[..., 2] >= pt.LANDING_CAP * reach)
    summary = _tracked(result)
    if summary is not None:  # a sampled run: over every control sample, recorded or not
        height_change = summary.max_height_change
    pairs = []
    for i in range(params.n):
        landing_time, fields = _pair_landing(result, summary, i, landed[:, i], near[:, i])
        pairs.append(
            PairMetrics(
                pair=i,
                landed=landing_time is not None,
                landing_time=landing_time,
                final_landing_error=float(err[-1, i]),
                final_relative_speed=float(rel_speed[-1, i]),
                final_target_distance=float(target_dist[-1, i]),
                inside_target=bool(target_dist[-1, i] < params.target_radius[i]),
                max_height_change=float(height_change[i]),
                uav_peak_accel=float(env.uav_peak_accel[i]),
                uav_peak_speed=float(env.uav_peak_speed[i]),
                platform_peak_accel=float(env.platform_peak_accel[i]),
                platform_peak_speed=float(env.platform_peak_speed[i]),
                uav_time_over_accel=over("uav_accel", i),
                uav_time_over_speed=over("uav_speed", i),
                platform_time_over_accel=over("platform_accel", i),
                platform_time_over_speed=over("platform_speed", i),
                **fields,
            )
        )
    lyap = result.lyapunov
    rise = float(np.max(lyap - np.minimum.accumulate(lyap))) if lyap.size else 0.0
    min_clearance = {
        k: None if np.all(np.isnan(v)) else float(np.nanmin(v)) for k, v in result.clearance.items()
    }
    if summary is not None:
        rise = summary.lyapunov_max_rise
        min_clearance = {
            k: float(g) if np.isfinite(g) else None
            for k, g in zip(CLEARANCE_KINDS, summary.lowest, strict=True)
        }
    return Metrics(
        pairs=pairs,
        all_landed=all(p.landed for p in pairs),
        min_clearance=min_clearance,
        lyapunov_initial=float(lyap[0]),
        lyapunov_final=float(lyap[-1]),
        lyapunov_max_rise=rise,
        steps=result.stats.steps,
        nfev=result.stats.nfev,
        njev=result.stats.njev,
        nlu=result.stats.nlu,
        envelope_ok=env.ok,
        envelope_violations=env.violations(),
    )
