"""The sampled-data (digital controller) simulation: ``control:`` section and its run.

``control: {rate: 50, delay: 0.02, saturate: true, dropout: 0.05}``; ``rate: null`` (default) is
the paper's continuous feedback. With a rate, the law is evaluated at t_k = k / rate from the
measured state, the command is held (zero-order hold) until the next sample, ``delay`` (s, a
whole number of samples) postpones its arrival (zero command until the first arrives),
``dropout`` is the probability that a sample's command is lost (per body; the last one is kept),
``saturate`` clips each command's magnitude to the body kind's ``vehicles.*.max_accel``.
Between samples the plant is integrated exactly and contacts are found exactly
(:mod:`uavland.model.kernels.sampled`); disturbances are in :mod:`uavland.disturbances`.

A ZOH of the damping term -delta v is a stable loop only while delta h < 2 (h = 1 / rate): a run
at a rate below that ends with ``Status.UNSTABLE`` and a message naming the gain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavland.backends.base import RunOutput
from uavland.backends.sampled_dense import SampledDense, SampleSummary
from uavland.control_settings import ControlSettings
from uavland.feasibility import ROUNDING
from uavland.metrics import LandingCriteria
from uavland.result import Status

__all__ = [
    "ControlSettings",
    "run_sampled",
    "SampledRun",
    "SampledDense",
    "integrate_sampled",
    "sampled_outcome",
    "recorded_rows",
    "SAMPLED_MAX_POINTS",
]

CHUNK = 8192  # samples per call of the compiled loop (random numbers are drawn per chunk)
# A plain sampled simulate() call (no max_points) records at most this many rows (fewer for
# n > 100, simulate.auto_max_points): the diagnostics of each recorded row cost more than the
# loop's sample, and the metrics do not depend on which rows are recorded (SampleSummary).
SAMPLED_MAX_POINTS = 10_000


@dataclass
class SampledRun:
    """What the sampled loop returns to :func:`uavland.simulate`."""

    t: np.ndarray  # (T,) s
    y: np.ndarray  # (T, 12 n) true states at the samples kept
    accel: np.ndarray  # (T, 2 n, 3) m/s^2, the command applied from each kept sample on
    rate_fix: np.ndarray  # (T,) dL/dt(t_k+) minus the continuous closed loop's at the state
    samples: int  # control samples taken
    status: int  # RUNNING (reached t_end), CONTACT or DIVERGED
    t_stop: float
    message: str
    summary: SampleSummary  # the metrics' per-sample quantities over every sample


def _per_body(uav_value: float, platform_value: float, n: int) -> np.ndarray:
    return np.concatenate([np.full(n, float(uav_value)), np.full(n, float(platform_value))])


def recorded_rows(samples: int, max_points: int | None) -> tuple[int, int]:
    """(head, stride) of the samples a run of ``samples`` control samples records: every one
    when max_points is None or at least samples + 1; else the first max_points // 2 of them,
    then every stride-th, so that with the final state at most max_points rows are kept (the
    start of the run, where a log time axis looks, stays resolved sample by sample)."""
    if max_points is None or max_points >= samples + 1:
        return samples, 1
    m = max(int(max_points), 2)
    head = max(0, min(m // 2, m - 2))
    stride = max(1, math.ceil((samples - head) / max(m - head - 1, 1)))
    return head, stride


def run_sampled(
    scenario, model, t_end: float, *, max_points=None, progress=None, landing=None
) -> SampledRun:
    """Run the sampled loop of the scenario's ``control:`` and ``disturbances:`` to t_end.

    model: the compiled :class:`uavland.model.kernels.Kernels` of the law; with an
    interaction radius its Verlet pair lists (the pairs within R + skin) are rebuilt whenever
    the loop finds a body skin / 2 from where they were built, so the cut law is exact. Every
    sample is recorded unless ``max_points`` (:func:`recorded_rows`); the
    metrics' per-sample quantities are tracked on every sample either way (``summary``, for
    the landing tolerances of ``landing``, a :class:`uavland.metrics.LandingCriteria`).
    """
    from uavland.model.kernels import sampled as sk
    from uavland.model.kernels import tracking

    control, dist = scenario.control, scenario.disturbances
    params = scenario.params
    n = params.n
    rate = float(control.rate)
    h = 1.0 / rate
    total = max(1, int(math.ceil(t_end * rate - 1e-9)))  # intervals; the last may be shorter
    code, args, _, cut = sk.kernel_arguments(model)
    x = np.array(scenario.initial_state(), dtype=float)
    pairs, cross, reference, move_limit = sk.pair_lists(model, x)
    delta = np.ascontiguousarray(model.delta)
    v = scenario.vehicles
    amax = _per_body(
        v.uav.max_accel or np.inf if control.saturate else np.inf,
        v.platform.max_accel or np.inf if control.saturate else np.inf,
        n,
    )
    mm, wind, noise_cfg = dist.mismatch, dist.wind, dist.sensor_noise
    inv_ratio = 1.0 / _per_body(mm.uav_mass_ratio, mm.platform_mass_ratio, n)
    kd = _per_body(wind.drag + mm.uav_damping, mm.platform_damping, n)
    pos_std = _per_body(noise_cfg.uav.position, noise_cfg.platform.position, n)
    vel_std = _per_body(noise_cfg.uav.velocity, noise_cfg.platform.velocity, n)
    gusty = wind.drag > 0 and wind.gust_std > 0
    gust_phi = math.exp(-h / wind.gust_time)
    gust_step = wind.gust_std * math.sqrt(-math.expm1(-2 * h / wind.gust_time))
    rng = np.random.Generator(np.random.PCG64(dist.seed))
    gust = rng.standard_normal(3) * wind.gust_std if gusty else np.zeros(3)
    rp, rv, _, eta, oc, ro = args[:6]

    head, stride = recorded_rows(total, max_points)
    rows = min(total, head) + max(0, math.ceil((total - head) / stride))
    Y = np.empty((rows + 1, 12 * n))
    A = np.empty((rows + 1, 2 * n, 3))
    rate_fix = np.zeros(rows + 1)
    slack = 1.0 + ROUNDING  # a command clipped to a limit is not over it (feasibility)
    track = tracking.new_tracker(
        n,
        _per_body(v.uav.max_accel or np.inf, v.platform.max_accel or np.inf, n) * slack,
        _per_body(v.uav.max_speed or np.inf, v.platform.max_speed or np.inf, n) * slack,
        (landing or LandingCriteria()).position_tol,
        (landing or LandingCriteria()).speed_tol,
        x.reshape(n, 12)[:, 8],
    )
    whole, fraction = control.delay_samples, control.delay_fraction
    buffer = np.zeros((whole + 1, 2 * n, 3))
    past = whole + 2 if fraction > 0 else 0
    history_x = np.zeros((past, 12 * n))
    history_f = np.zeros((past, 2 * n, 3))
    applied = np.zeros((2 * n, 3))
    empty3 = np.empty((0, 2 * n, 6))
    status, k_last, t_stop = sk.RUNNING, total - 1, t_end
    for k0 in range(0, total, CHUNK):
        k1 = min(k0 + CHUNK, total)
        K = k1 - k0
        noise = rng.standard_normal((K, 2 * n, 6)) if noise_cfg.active else empty3
        gust_noise = rng.standard_normal((K, 3)) if gusty else np.empty((0, 3))
        drop_u = rng.random((K, 2 * n)) if control.dropout > 0 else np.empty((0, 2 * n))
        k, stale = k0, -1
        while True:
            status, k_last, t_stop = sk.run_samples(
                x, k, k1, k0, h, t_end, n, code, args, pairs, cut, delta, model.planar,
                reference, move_limit, amax, whole, fraction, buffer, history_x, history_f, applied,
                inv_ratio, kd, wind.drag, np.asarray(wind.mean, dtype=float), gust, gust_phi,
                gust_step, pos_std, vel_std, noise, gust_noise, drop_u, control.dropout, rp, rv,
                eta, oc, ro, cross, Y, A, rate_fix, head, stride, track,
            )  # fmt: skip
            if status != sk.REBUILD:
                break
            if k_last == stale:  # still stale right after a rebuild: the measured state
                raise ValueError(
                    "interaction_radius: the measured state (sensor noise, delay) is more than "
                    f"half the pair lists' skin ({math.sqrt(move_limit):g} m) from the true state "
                    f"at t = {t_stop:.6g}; use a larger interaction_radius"
                )
            stale = k = k_last  # sample k_last is not done yet: new lists, then on from it
            pairs, cross, reference, move_limit = sk.pair_lists(model, x)
        if progress is not None:
            progress(float(t_stop))
        if status != sk.RUNNING:
            break
    samples = k_last + 1
    if move_limit < np.inf:
        pairs, cross, _, _ = sk.pair_lists(model, x)
    sk.observe_final(
        x, samples, t_stop, n, code, args, pairs, cut, delta, model.planar, cross, track
    )
    # the rows of samples 0 .. k_last that were recorded, then the end (t_stop, x)
    ks = np.arange(min(samples, head))
    if samples > head:
        ks = np.append(ks, np.arange(head, samples, stride))
    kept = ks.size + 1
    t = np.append(ks * h, t_stop)
    Y[kept - 1] = x
    A[kept - 1] = applied
    rate_fix[kept - 1] = rate_fix[kept - 2]
    Y, A, rate_fix = Y[:kept], A[:kept], rate_fix[:kept]
    message = {sk.RUNNING: "reached t_end", sk.DIVERGED: f"non-finite state at t = {t_stop:.6g}"}
    return SampledRun(
        t=t,
        y=np.ascontiguousarray(Y),
        accel=np.ascontiguousarray(A),
        rate_fix=rate_fix,
        samples=samples,
        status=int(status),
        t_stop=float(t_stop),
        message=message.get(int(status), ""),
        summary=_summary(track, samples, kd),
    )


def _summary(track, samples: int, kd: np.ndarray) -> SampleSummary:
    from uavland.model.kernels import tracking as tr

    body, _, scalars, lowest, height, _, criteria, events, segments = track
    return SampleSummary(
        samples=samples,
        peak_accel=body[:, tr.PEAK_ACCEL].copy(),
        peak_speed=body[:, tr.PEAK_SPEED].copy(),
        time_over_accel=body[:, tr.OVER_ACCEL].copy(),
        time_over_speed=body[:, tr.OVER_SPEED].copy(),
        lowest=lowest.copy(),
        lyapunov_first=float(scalars[tr.L_FIRST]),
        lyapunov_max_rise=float(scalars[tr.L_RISE]),
        lyapunov_rise_time=float(scalars[tr.L_RISE_AT]),
        max_height_change=height.copy(),
        events=events.copy(),
        segments=segments.copy(),
        kd=kd.copy(),
        position_tol=float(criteria[0]),
        speed_tol=float(criteria[1]),
    )


@dataclass(frozen=True, eq=False)
class SampledOutput:
    """The sampled run as the back-ends' :class:`~uavland.backends.base.RunOutput`, plus the
    held commands and the dL/dt correction (see :class:`SampledRun`)."""

    out: RunOutput
    accel: np.ndarray
    rate_fix: np.ndarray
    summary: SampleSummary


def integrate_sampled(
    scenario, law, model, t_end: float, *, max_points=None, progress=None, landing=None
):
    """:func:`run_sampled` on the run's compiled model (``uavland.model.kernels.Kernels``, or
    None for a law without one: a ValueError), packaged for :func:`uavland.simulate`."""
    from uavland.model.contact import contact_from_kernels
    from uavland.model.kernels import sampled as sk

    if model is None:
        raise ValueError(
            f"law: a sampled run needs a compiled law (exact or paper), not {law.name!r}"
        )
    run = run_sampled(
        scenario, model, t_end, max_points=max_points, progress=progress, landing=landing
    )
    contact = None
    message = run.message
    if run.status == sk.CONTACT:
        contact = contact_from_kernels(model, run.y[-1])
        message = f"{contact.describe()} at t = {run.t_stop:.6g}"
    out = RunOutput(
        t=run.t,
        y=run.y,
        dense=SampledDense(run.t, run.y) if run.t.size >= 2 else None,
        success=run.status != sk.DIVERGED,
        message=message,
        solver=f"sampled-zoh {scenario.control.rate:g} Hz",
        contact=contact,
        contact_time=run.t_stop if contact is not None else None,
        steps=run.samples,
        nfev=run.samples,
    )
    return SampledOutput(out, run.accel, run.rate_fix, run.summary)


def sampled_outcome(
    scenario, status: Status, message: str, summary: SampleSummary
) -> tuple[Status, str]:
    """(status, message) of a sampled run: an unstable rate or a rising L (over every control
    sample, ``summary``) is named in them (never silent); the rest passes through."""
    from uavland.feasibility import unstable_gains

    rate = scenario.control.rate
    bad = unstable_gains(scenario.params, rate)
    if bad:
        name, delta, dh = bad[0]
        return Status.UNSTABLE, (
            f"{name} = {delta:g} at {rate:g} Hz: delta*h = {dh:.3g} > 2, the sampled loop is "
            f"unstable (needs a rate above {delta / 2:g} Hz); {message}"
        )
    first, rise = summary.lyapunov_first, summary.lyapunov_max_rise
    if summary.samples < 1 or not np.isfinite(first):
        return status, message
    if rise > 1e-9 * abs(first):
        message += (
            f"; L is not monotone in this sampled run: it rose by {rise:.3g} "
            f"(largest rise, reached at t = {summary.lyapunov_rise_time:.4g} s), so the "
            "continuous-time guarantee dL/dt <= 0 does not hold here"
        )
    return status, message
