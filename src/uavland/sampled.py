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
from uavland.backends.sampled_dense import SampledDense
from uavland.control_settings import ControlSettings
from uavland.result import Status

__all__ = [
    "ControlSettings",
    "run_sampled",
    "SampledRun",
    "SampledDense",
    "integrate_sampled",
    "sampled_outcome",
]

CHUNK = 8192  # samples per call of the compiled loop (random numbers are drawn per chunk)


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


def _per_body(uav_value: float, platform_value: float, n: int) -> np.ndarray:
    return np.concatenate([np.full(n, float(uav_value)), np.full(n, float(platform_value))])


def run_sampled(scenario, model, t_end: float, *, max_points=None, progress=None) -> SampledRun:
    """Run the sampled loop of the scenario's ``control:`` and ``disturbances:`` to t_end.

    model: the compiled :class:`uavland.model.kernels.Kernels` of the law (no interaction
    radius). Every sample is kept unless ``max_points`` (then every m-th, first and last kept).
    """
    from uavland.model.kernels import sampled as sk

    control, dist = scenario.control, scenario.disturbances
    params = scenario.params
    n = params.n
    rate = float(control.rate)
    h = 1.0 / rate
    total = max(1, int(math.ceil(t_end * rate - 1e-9)))  # intervals; the last may be shorter
    code, args, pairs, cut = sk.kernel_arguments(model)
    if pairs is None:
        raise ValueError("interaction_radius: not available with a sampled controller")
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

    # rows kept: samples 0, stride, 2 stride, ... and the last state
    stride = 1 if max_points is None else max(1, math.ceil(total / max(int(max_points) - 1, 1)))
    rows = total // stride + 1
    Y = np.empty((rows + 1, 12 * n))
    A = np.empty((rows + 1, 2 * n, 3))
    rate_fix = np.zeros(rows + 1)
    x = np.array(scenario.initial_state(), dtype=float)
    Y[0] = x
    buffer = np.zeros((control.delay_samples + 1, 2 * n, 3))
    applied = np.zeros((2 * n, 3))
    empty3 = np.empty((0, 2 * n, 6))
    status, k_last, t_stop = sk.RUNNING, total - 1, t_end
    for k0 in range(0, total, CHUNK):
        k1 = min(k0 + CHUNK, total)
        K = k1 - k0
        noise = rng.standard_normal((K, 2 * n, 6)) if noise_cfg.active else empty3
        gust_noise = rng.standard_normal((K, 3)) if gusty else np.empty((0, 3))
        drop_u = rng.random((K, 2 * n)) if control.dropout > 0 else np.empty((0, 2 * n))
        status, k_last, t_stop = sk.run_samples(
            x, k0, k1, h, t_end, n, code, args, pairs, cut, delta, model.planar,
            amax, control.delay_samples, buffer, applied, inv_ratio, kd, wind.drag,
            np.asarray(wind.mean, dtype=float), gust, gust_phi, gust_step, pos_std, vel_std,
            noise, gust_noise, drop_u, control.dropout, rp, rv, eta, oc, ro, Y, A, rate_fix,
            stride,
        )  # fmt: skip
        if progress is not None:
            progress(float(t_stop))
        if status != sk.RUNNING:
            break
    # rows 0 .. k_last // stride hold samples 0, stride, 2 stride ...; the end (t_stop, x) is
    # the row after them (it may repeat the last one when stride divides the sample count)
    last = k_last // stride
    kept = last + 2
    t = np.append(np.minimum((np.arange(last + 1) * stride) * h, t_end), t_stop)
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
        samples=k_last + 1,
        status=int(status),
        t_stop=float(t_stop),
        message=message.get(int(status), ""),
    )


@dataclass(frozen=True, eq=False)
class SampledOutput:
    """The sampled run as the back-ends' :class:`~uavland.backends.base.RunOutput`, plus the
    held commands and the dL/dt correction (see :class:`SampledRun`)."""

    out: RunOutput
    accel: np.ndarray
    rate_fix: np.ndarray


def integrate_sampled(scenario, law, model, t_end: float, *, max_points=None, progress=None):
    """:func:`run_sampled` on the run's compiled model (``uavland.model.kernels.Kernels``, or
    None for a law without one: a ValueError), packaged for :func:`uavland.simulate`."""
    from uavland.model.contact import contact_from_kernels
    from uavland.model.kernels import sampled as sk

    if model is None:
        raise ValueError(
            f"law: a sampled run needs a compiled law (exact or paper), not {law.name!r}"
        )
    run = run_sampled(scenario, model, t_end, max_points=max_points, progress=progress)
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
    return SampledOutput(out, run.accel, run.rate_fix)


def sampled_outcome(scenario, status: Status, message: str, t, lyapunov) -> tuple[Status, str]:
    """(status, message) of a sampled run: an unstable rate or a rising L is named in them
    (never silent). t (T,) s and lyapunov (T,) along the run; the rest passes through."""
    from uavland.feasibility import unstable_gains

    rate = scenario.control.rate
    bad = unstable_gains(scenario.params, rate)
    if bad:
        name, delta, dh = bad[0]
        return Status.UNSTABLE, (
            f"{name} = {delta:g} at {rate:g} Hz: delta*h = {dh:.3g} > 2, the sampled loop is "
            f"unstable (needs a rate above {delta / 2:g} Hz); {message}"
        )
    lyap = np.asarray(lyapunov)
    if lyap.size < 2 or not np.all(np.isfinite(lyap)):
        return status, message
    rise = lyap - np.minimum.accumulate(lyap)
    k = int(np.argmax(rise))
    if rise[k] > 1e-9 * abs(lyap[0]):
        message += (
            f"; L is not monotone in this sampled run: it rose by {rise[k]:.3g} "
            f"(largest rise, reached at t = {t[k]:.4g} s), so the continuous-time "
            "guarantee dL/dt <= 0 does not hold here"
        )
    return status, message
