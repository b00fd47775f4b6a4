"""The sampled-data (digital controller) back-end: the ``control:`` section's run.

``control: {rate: 50, delay: 0.02, saturate: true, dropout: 0.05}``; ``rate: null`` (default) is
the paper's continuous feedback. With a rate, the law is evaluated at t_k = k / rate from the
measured state, the command is held (zero-order hold) until the next sample, ``delay`` (s, a
whole number of samples) postpones its arrival (zero command until the first arrives),
``dropout`` is the probability that a sample's command is lost (per body; the last one is kept),
``saturate`` clips each command's magnitude to the body kind's ``vehicles.*.max_accel``.
Between samples the plant is integrated exactly and contacts are found exactly
(:mod:`uavland.solvers.sampled_loop`); disturbances are in :mod:`uavland.scenario.disturbances`.

The back-end is registered as ``"sampled"``; :func:`uavland.simulate` picks it for a scenario
with a control rate. A ZOH of the damping term -delta v is a stable loop only while
delta h < 2 (h = 1 / rate); :func:`uavland.simulation.status.classify` names an unstable rate.
"""

from __future__ import annotations

import math

import numpy as np

from uavland.model.contact import contact_from_kernels
from uavland.scenario.vehicles import ROUNDING
from uavland.solvers.base import Backend, Outcome, Problem, RunOutput, register_backend
from uavland.solvers.sampled_dense import SampledDense, SampleSummary

__all__ = ["SampledBackend", "recorded_rows", "SAMPLED_MAX_POINTS", "CHUNK"]

CHUNK = 8192  # samples per call of the compiled loop (random numbers are drawn per chunk)
# A plain sampled simulate() call (no max_points) records at most this many rows (fewer for
# n > 100, simulate.auto_max_points): the diagnostics of each recorded row cost more than the
# loop's sample, and the metrics do not depend on which rows are recorded (SampleSummary).
SAMPLED_MAX_POINTS = 10_000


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


class _Inputs:
    """Everything the compiled loop takes for one run, built from the scenario's sections."""

    def __init__(self, scenario, model, t_end: float, max_points, landing):
        from uavland.solvers import sampled_loop as sk  # numba loads with the first run
        from uavland.solvers import tracking

        control, dist, v = scenario.control, scenario.disturbances, scenario.vehicles
        n = self.n = scenario.n
        self.rate = float(control.rate)
        self.h = 1.0 / self.rate
        self.total = max(1, int(math.ceil(t_end * self.rate - 1e-9)))  # the last may be shorter
        self.control, self.dist = control, dist
        self.x = np.array(scenario.initial_state(), dtype=float)
        self.model = model
        code, args, _, cut = model.kernel_arguments()
        pairs, cross, reference, move_limit = model.pair_lists(self.x)
        delta = np.ascontiguousarray(model.delta)
        self.law = sk.LawInputs(code, args, pairs, cut, delta, model.planar, reference, move_limit)
        self.geometry = sk.Geometry(args[0], args[1], args[3], args[4], args[5], cross)
        saturate = control.saturate
        amax = _per_body(
            v.uav.max_accel or np.inf if saturate else np.inf,
            v.platform.max_accel or np.inf if saturate else np.inf,
            n,
        )
        self.link = sk.Link(amax, control.delay_samples, control.delay_fraction, control.dropout)
        mm, wind, noise = dist.mismatch, dist.wind, dist.sensor_noise
        self.kd = _per_body(wind.drag + mm.uav_damping, mm.platform_damping, n)
        self.gusty = wind.drag > 0 and wind.gust_std > 0
        self.plant = sk.Plant(
            1.0 / _per_body(mm.uav_mass_ratio, mm.platform_mass_ratio, n),
            self.kd,
            wind.drag,
            np.asarray(wind.mean, dtype=float),
            math.exp(-self.h / wind.gust_time),
            wind.gust_std * math.sqrt(-math.expm1(-2 * self.h / wind.gust_time)),
            _per_body(noise.uav.position, noise.platform.position, n),
            _per_body(noise.uav.velocity, noise.platform.velocity, n),
        )
        self.rng = np.random.Generator(np.random.PCG64(dist.seed))
        gust = self.rng.standard_normal(3) * wind.gust_std if self.gusty else np.zeros(3)
        whole, fraction = control.delay_samples, control.delay_fraction
        past = whole + 2 if fraction > 0 else 0
        self.state = sk.LoopState(
            np.zeros((whole + 1, 2 * n, 3)),
            np.zeros((past, 12 * n)),
            np.zeros((past, 2 * n, 3)),
            np.zeros((2 * n, 3)),
            gust,
        )
        self.head, self.stride = recorded_rows(self.total, max_points)
        head, stride, total = self.head, self.stride, self.total
        rows = min(total, head) + max(0, math.ceil((total - head) / stride))
        from uavland.solvers import plant_loop as pl

        plant_rows = 0 if scenario.plant.point_mass else rows + 1
        self.record = sk.Record(
            np.empty((rows + 1, 12 * n)),
            np.empty((rows + 1, 2 * n, 3)),
            np.zeros(rows + 1),
            head,
            stride,
            np.zeros((plant_rows, 2 * n, pl.ROW_WIDTH)),
        )
        self.deck, self.motion, self.landing = _touchdown_inputs(scenario, self.x, t_end)
        self.plants, self.plant_state = _plant_inputs(scenario, self.x, self.motion.own)
        self.plants_vehicle_name = scenario.plant.uav.vehicle_name
        self.bank, self.filters, self.estimation = _estimation_inputs(scenario, self.x, self.h)
        hooked = scenario.safety is not None or scenario.communication is not None
        self.hook = sk.Hook(
            hooked,
            np.full(1, -1, dtype=np.int64),
            np.zeros((2 * n, 3)),
            np.zeros((2 * n, 3)),
            np.zeros(12 * n),
            np.zeros(2),
        )
        self.safety = None
        if hooked:
            from uavland.solvers.sampled_safety import LoopSafety

            self.safety = LoopSafety(scenario, self)
        slack = 1.0 + ROUNDING  # a command clipped to a limit is not over it
        self.track = tracking.new_tracker(
            n,
            _per_body(v.uav.max_accel or np.inf, v.platform.max_accel or np.inf, n) * slack,
            _per_body(v.uav.max_speed or np.inf, v.platform.max_speed or np.inf, n) * slack,
            landing.position_tol,
            landing.speed_tol,
            self.x.reshape(n, 12)[:, 8],
        )

    def draws(self, K: int):
        """The random numbers of a chunk of K samples (in this order, so runs are seeded)."""
        from uavland.solvers import sampled_loop as sk

        n, rng = self.n, self.rng
        noise = rng.standard_normal((K, 2 * n, 6)) if self.dist.sensor_noise.active else None
        gust = rng.standard_normal((K, 3)) if self.gusty else np.empty((0, 3))
        drop = rng.random((K, 2 * n)) if self.control.dropout > 0 else np.empty((0, 2 * n))
        return sk.Draws(np.empty((0, 2 * n, 6)) if noise is None else noise, gust, drop)

    def rebuilt(self) -> None:
        """New pair lists at the present state (the cut's lists went stale)."""
        pairs, cross, reference, move_limit = self.model.pair_lists(self.x)
        self.law = self.law._replace(pairs=pairs, reference=reference, move_limit=move_limit)
        self.geometry = self.geometry._replace(cross=cross)


TRACK_MARGIN = 1.0  # s of platform track beyond t_end (events near the end stay covered)


def _tracks(scenario, t_end: float):
    """(own (n,), tracks (n, T, 15), t0 (n,), dt (n,)) of the platforms with their own motion
    (:mod:`uavland.plants.track`), every track covering [0, t_end + TRACK_MARGIN]."""
    from uavland.plants.route import route_track
    from uavland.plants.ship import ship_track

    n = scenario.n
    own = np.zeros(n, dtype=np.bool_)
    built = [None] * n
    span = t_end + TRACK_MARGIN
    for i, pair in enumerate(scenario.pairs):
        motion = pair.platform.motion
        if motion is None:
            continue
        own[i] = True
        if motion.kind == "route":
            built[i] = route_track(motion.to_spec(height=pair.platform.position[2]), span)
        else:
            built[i] = ship_track(motion.to_spec(), pair.platform.position, t_end=span)
    rows = max([1] + [tr.data.shape[0] for tr in built if tr is not None])
    tracks = np.zeros((n, rows, 15))
    t0, dt = np.zeros(n), np.ones(n)
    for i, tr in enumerate(built):
        if tr is not None:
            tracks[i, : tr.data.shape[0]] = tr.data
            tracks[i, tr.data.shape[0] :] = tr.data[-1]
            t0[i], dt[i] = tr.t0, tr.dt
    return own, tracks, t0, dt


def _touchdown_inputs(scenario, x0: np.ndarray, t_end: float):
    """(Deck, Motion, Landing) of the loop from the scenario's ``landing:`` section and its
    platforms' decks and motions."""
    from uavland.solvers import sampled_loop as sk
    from uavland.solvers import touchdown as tdk

    n, landing = scenario.n, scenario.landing
    radius = np.array(
        [p.platform.deck_radius or p.platform.radius for p in scenario.pairs], dtype=float
    )
    offset = radius if landing.max_offset is None else np.full(n, float(landing.max_offset))
    d, q = landing.descent, landing.quiescent
    deck = sk.Deck(
        landing.touchdown,
        radius,
        np.ascontiguousarray(np.minimum(offset, radius)),
        np.array(
            [
                landing.max_vertical_speed,
                landing.max_horizontal_speed,
                math.radians(landing.max_tilt),
                0.0,
            ]
        ),
        np.array(
            [
                d.capture_radius,
                d.capture_speed,
                d.capture_height,
                d.speed,
                d.gain,
                d.align_radius,
                d.align_speed,
            ]
        ),
        np.array([math.radians(q.roll), math.radians(q.pitch), q.heave_rate]),
        landing.stop == "touchdown",
    )
    motion = sk.Motion(*_tracks(scenario, t_end))
    records = np.full((n, tdk.RECORD_WIDTH), np.nan)
    records[:, tdk.R_TIME] = -1.0
    records[:, tdk.R_DESCENT] = -1.0
    records[:, tdk.R_ALIGN] = -1.0
    state = sk.Landing(np.zeros(n, dtype=np.int64), np.zeros((n, 3)), records)
    return deck, motion, state


def _plant_inputs(scenario, x0: np.ndarray, own: np.ndarray):
    """(Plants, PlantState) of the loop from the scenario's ``plant:`` section: quadrotors at
    hover where the UAVs start, cars at rest (or rolling along their initial velocity) headed
    for their targets."""
    from uavland.plants import quadrotor as quad
    from uavland.plants.quadrotor_control import interval_work
    from uavland.solvers import plant_loop as pl
    from uavland.solvers import sampled_loop as sk

    n, plant = scenario.n, scenario.plant
    quads = plant.uav.model == "quadrotor"
    cars_on = plant.platform.model == "car"
    vehicle = np.zeros(quad.NP)
    control = np.zeros(quad.NC)
    S = np.zeros((n, quad.NS))
    blocks = x0.reshape(n, 4, 3)
    if quads:
        params = plant.uav.quadrotor_params()
        settings = quad.LowLevelSettings(
            max_tilt=math.radians(plant.uav.max_tilt),
            inner_rate=plant.uav.inner_rate,
            max_step=plant.uav.max_step,
        )
        vehicle, control = params.pack(), settings.pack(params)
        if plant.uav.dynamics == "rotorpy":  # RotorPy's own Multirotor flies the UAVs
            from uavland.plants.rotorpy_loop import attach_fleet

            u = plant.uav
            attach_fleet(control, u.rotorpy_quad_params(), settings, n, u.integrator_kwargs)
        for i in range(n):
            S[i] = quad.hover_state(params, blocks[i, 0], blocks[i, 1])
    c = plant.platform.car
    limits = (c.wheelbase, c.max_steer, c.max_steer_rate, c.max_speed, c.max_accel, c.max_brake)
    car = np.array([*limits, c.step, 0.0])
    cars = np.zeros((n, pl.CAR_WIDTH))
    for i in range(n):
        pos, vel = blocks[i, 2], blocks[i, 3]
        speed = math.hypot(vel[0], vel[1])
        to_target = scenario.params.target[i] - pos
        heading = math.atan2(vel[1], vel[0]) if speed > 0 else math.atan2(*to_target[1::-1])
        cars[i] = (pos[0], pos[1], heading, speed, 0.0)
    plants = sk.Plants(quads, vehicle, control, float(plant.uav.max_saturation_time), cars_on, car)
    state = sk.PlantState(
        quads=S,
        quads_next=S.copy(),
        quad_reports=np.zeros((n, quad.NREP)),
        cars=cars,
        cars_next=cars.copy(),
        car_reports=np.zeros((n, pl.PLANT_WIDTH)),
        report=np.zeros((2 * n, pl.PLANT_WIDTH)),
        car_accel=np.zeros((n, 3)),
        quad_work=interval_work(),
    )
    return plants, state


def _estimation_inputs(scenario, x0: np.ndarray, h: float):
    """(bank, filters, Estimation) of the loop from the scenario's ``sensing:`` section: a
    sensor bank and a platform filter per UAV, each filter's prior at its platform's start (the
    filter's initial std); empty arrays of the right shapes when sensing is off."""
    from uavland.solvers import sampled_loop as sk

    n = scenario.n
    if scenario.sensing is None:
        # the arrays' dimensions, in Estimation's order from sp to decisions
        dims = (2, 3, 4, 4, 4, 3, 2, 3, 2, 2, 1, 3, 4, 3, 2, 2, 2)
        empty = tuple(np.zeros((1,) * d) for d in dims)
        return (
            None,
            None,
            sk.Estimation(False, *empty, np.zeros((1, 3)), np.zeros((1, sk.ESTIMATE_WIDTH))),
        )
    from uavland.loop.estimation import PlatformFilters
    from uavland.loop.sensing import SensorBank

    spec, fspec = scenario.sensing.specs(scenario.disturbances.seed)
    bank = SensorBank(spec, n, h, chunk=CHUNK)
    filters = PlatformFilters(fspec, n, h, sensing=spec)
    blocks = x0.reshape(n, 4, 3)
    for i in range(n):
        filters.reset(i, blocks[i, 2], blocks[i, 3])
    b, f = bank, filters
    estimation = sk.Estimation(
        on=True,
        sp=b.sp,
        ss=b.ss,
        dn=b.dn,
        du=b.du,
        ring=b.ring,
        out=b.out,
        own_par=b.own_par,
        own_draws=b.own_draws,
        own_err=b.own_err,
        own_est=b.own_est,
        fp=f.fp,
        fv=f.fv,
        fm=f.fm,
        win=f.win,
        fs=f.fs,
        est=f.est,
        decisions=f.decisions,
        held=np.zeros((2 * n, 3)),
        stats=np.zeros((n, sk.ESTIMATE_WIDTH)),
    )
    return bank, filters, estimation


def _run_chunks(inputs: _Inputs, t_end: float, progress) -> tuple[int, int, float]:
    """The compiled loop over every chunk: (status, last sample, time reached)."""
    from uavland.solvers import sampled_loop as sk

    status, k_last, t_stop = sk.RUNNING, inputs.total - 1, t_end
    for k0 in range(0, inputs.total, CHUNK):
        k1 = min(k0 + CHUNK, inputs.total)
        draws = inputs.draws(k1 - k0)
        if inputs.bank is not None:
            inputs.bank.refill(k0, k1)
        k, stale = k0, -1
        while True:
            status, k_last, t_stop = sk.run_samples(
                inputs.x,
                k,
                k1,
                k0,
                inputs.h,
                t_end,
                inputs.n,
                inputs.law,
                inputs.geometry,
                inputs.plant,
                inputs.link,
                inputs.state,
                draws,
                inputs.record,
                inputs.track,
                inputs.deck,
                inputs.motion,
                inputs.landing,
                inputs.plants,
                inputs.plant_state,
                inputs.estimation,
                inputs.hook,
            )
            if status == sk.FILTER:
                inputs.safety(k_last)  # the commands of sample k_last, then on from it
                k = k_last
                continue
            if status != sk.REBUILD:
                break
            if k_last == stale:  # still stale right after a rebuild: the measured state
                limit = math.sqrt(inputs.law.move_limit)
                raise ValueError(
                    "interaction_radius: the measured state (sensor noise, delay) is more than "
                    f"half the pair lists' skin ({limit:g} m) from the true state at "
                    f"t = {t_stop:.6g}; use a larger interaction_radius"
                )
            stale = k = k_last  # sample k_last is not done yet: new lists, then on from it
            inputs.rebuilt()
        if progress is not None:
            progress(float(t_stop))
        if status != sk.RUNNING:
            break
    return status, k_last, t_stop


def _plant_failure(status: int, inputs: _Inputs, t_stop: float) -> tuple[Outcome, str]:
    """The outcome and message of a run stopped by a plant: a quadrotor that flipped or
    diverged, or one held at full thrust for longer than the plant allows."""
    from uavland.plants import quadrotor as quad
    from uavland.solvers import plant_loop as pl
    from uavland.solvers import sampled_loop as sk

    S, report = inputs.plant_state.quads, inputs.plant_state.report
    vehicle = inputs.plants_vehicle_name
    if status == sk.PLANT_SATURATED:
        i = int(np.argmax(report[: inputs.n, pl.Q_SAT_RUN]))
        return Outcome.PLANT_SATURATED, (
            f"uav {i} ({vehicle}) held at full thrust for {report[i, pl.Q_SAT_RUN]:.3g} s by "
            f"t = {t_stop:.6g}: its command is beyond the vehicle (thrust at its limit)"
        )
    tilts = [quad.tilt_angle(S[i]) for i in range(inputs.n)]
    i = int(np.argmax(tilts))
    what = "flipped (tilt beyond 90 deg)" if tilts[i] > 0.5 * math.pi else "diverged (non-finite)"
    return Outcome.PLANT_FAILED, f"uav {i} ({vehicle}) {what} at t = {t_stop:.6g}"


def _estimation_summary(inputs) -> np.ndarray | None:
    """Per pair (n, 8): the error sums of the loop's estimates (sampled_loop.S_*), then the
    fixes the filter accepted and rejected; None without sensing."""
    if inputs.filters is None:
        return None
    from uavland.loop.estimation import E_ACCEPTED, E_REJECTED

    est = inputs.filters.est
    counts = np.column_stack([est[:, E_ACCEPTED], est[:, E_REJECTED]])
    return np.hstack([inputs.estimation.stats, counts])


def _touchdown_failure(status: int, records: np.ndarray, t_stop: float) -> tuple[Outcome, str]:
    """The outcome and message of a run stopped at a hard touchdown or a missed deck."""
    from uavland.solvers import sampled_loop as sk
    from uavland.solvers import touchdown as tdk

    i = (
        int(np.argmax(records[:, tdk.R_TIME] == t_stop))
        if np.any(records[:, tdk.R_TIME] == t_stop)
        else int(np.nanargmax(records[:, tdk.R_TIME]))
    )
    r = records[i]
    if status == sk.MISSED_DECK:
        return Outcome.MISSED_DECK, (
            f"uav {i} met its deck's plane {r[tdk.R_OFFSET]:.3g} m from the deck centre, beside "
            f"the deck, at t = {t_stop:.6g}"
        )
    return Outcome.HARD_LANDING, (
        f"uav {i} touched down hard at t = {t_stop:.6g}: {r[tdk.R_VERTICAL]:.3g} m/s down, "
        f"{r[tdk.R_HORIZONTAL]:.3g} m/s across, {r[tdk.R_OFFSET]:.3g} m off centre, deck tilt "
        f"{math.degrees(r[tdk.R_TILT]):.2g} deg, deck {'quiescent' if r[tdk.R_QUIET] else 'moving'}"
    )


def _safety_summary(inputs) -> dict | None:
    """The safety filter's and the decentralised views' record, with its message note."""
    if inputs.safety is None:
        return None
    record = inputs.safety.summary()
    record["note"] = inputs.safety.note()
    return record


def _summary(
    track, samples: int, kd: np.ndarray, landing, plant_report=None, estimation=None, safety=None
) -> SampleSummary:
    from uavland.solvers import tracking as tr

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
        touchdowns=landing.records.copy(),
        estimation=estimation,
        plant_report=None if plant_report is None else plant_report.copy(),
        phases=landing.phase.copy(),
        lyapunov_rise_before_landing=float(scalars[tr.L_RISE_FREE]),
        landing_phase_start=float(scalars[tr.PHASE_AT]) if scalars[tr.PHASE_ON] else -1.0,
        safety=safety,
    )


@register_backend
class SampledBackend(Backend):
    """The sampled loop of the scenario's ``control:`` and ``disturbances:`` to t_end.

    Needs the compiled model (``problem.model``): with an interaction radius its Verlet pair
    lists (the pairs within R + skin) are rebuilt whenever the loop finds a body skin / 2 from
    where they were built, so the cut law is exact. Every sample is recorded unless
    ``problem.save.max_points`` (:func:`recorded_rows`); the metrics' per-sample quantities are
    tracked on every sample either way (``RunOutput.sample_summary``, for the landing
    tolerances of ``problem.landing``).
    """

    name = "sampled"
    needs_kernels = True

    def check(self, problem: Problem) -> None:
        if problem.model is None:
            raise ValueError(
                f"law: a sampled run needs a compiled law (exact or paper), not "
                f"{problem.law.name!r}"
            )
        if problem.scenario is None or problem.scenario.control.rate is None:
            raise ValueError("solver 'sampled': the scenario has no control rate (control.rate)")
        if problem.save.t_eval is not None:
            raise ValueError("t_eval: a sampled run records control samples (use max_points)")

    def run(self, problem: Problem) -> RunOutput:
        from uavland.solvers import sampled_loop as sk

        self.check(problem)
        scenario, model = problem.scenario, problem.model
        inputs = _Inputs(scenario, model, problem.t_end, problem.save.max_points, problem.landing)
        status, k_last, t_stop = _run_chunks(inputs, problem.t_end, problem.progress)
        samples = k_last + 1
        if inputs.law.move_limit < np.inf:
            inputs.rebuilt()
        sk.observe_final(
            inputs.x, samples, t_stop, inputs.n, inputs.law, inputs.geometry.cross, inputs.track
        )
        t, y, accel, rate_fix, plant_rows = self._rows(inputs, samples, t_stop)
        contact, message = None, "reached t_end"
        outcome = Outcome.REACHED_END
        if status == sk.CONTACT:
            contact = contact_from_kernels(model, y[-1])
            message, outcome = f"{contact.describe()} at t = {t_stop:.6g}", Outcome.CONTACT
        elif status == sk.DIVERGED:
            message, outcome = f"non-finite state at t = {t_stop:.6g}", Outcome.DIVERGED
        elif status in (sk.HARD_LANDING, sk.MISSED_DECK):
            outcome, message = _touchdown_failure(status, inputs.landing.records, t_stop)
        elif status in (sk.PLANT_FAILED, sk.PLANT_SATURATED):
            outcome, message = _plant_failure(status, inputs, t_stop)
        elif status == sk.ALL_LANDED:
            outcome = Outcome.ALL_LANDED
            message = (
                f"stopped at t = {t_stop:.6g}, the last pair's soft touchdown (landing.stop: "
                f"touchdown; t_end {problem.t_end:g} not flown)"
            )
        return RunOutput(
            t=t,
            y=y,
            dense=SampledDense(t, y) if t.size >= 2 else None,
            outcome=outcome,
            message=message,
            solver=f"sampled-zoh {scenario.control.rate:g} Hz",
            contact=contact,
            contact_time=t_stop if contact is not None else None,
            steps=samples,
            nfev=samples,
            accel=accel,
            rate_fix=rate_fix,
            plant_rows=plant_rows,
            sample_summary=_summary(
                inputs.track,
                samples,
                inputs.kd,
                inputs.landing,
                None if scenario.plant.point_mass else inputs.plant_state.report,
                _estimation_summary(inputs),
                _safety_summary(inputs),
            ),
        )

    @staticmethod
    def _rows(inputs: _Inputs, samples: int, t_stop: float):
        """(t, y, accel, rate_fix) of the recorded samples 0 .. samples - 1, then the end."""
        Y, A, rate_fix = inputs.record.Y, inputs.record.A, inputs.record.rate_fix
        head, stride = inputs.head, inputs.stride
        ks = np.arange(min(samples, head))
        if samples > head:
            ks = np.append(ks, np.arange(head, samples, stride))
        kept = ks.size + 1
        t = np.append(ks * inputs.h, t_stop)
        Y[kept - 1] = inputs.x
        A[kept - 1] = inputs.state.applied
        rate_fix[kept - 1] = rate_fix[kept - 2]
        P = inputs.record.P
        plant_rows = None
        if P.shape[0]:
            from uavland.solvers import plant_loop as pl

            ps, plants = inputs.plant_state, inputs.plants
            own, phase = inputs.motion.own, inputs.landing.phase
            quads, cars = (plants.quads, ps.quads), (plants.cars, ps.cars)
            pl.plant_row(inputs.n, *quads, plants.vehicle, *cars, own, phase, P[kept - 1])
            plant_rows = np.ascontiguousarray(P[:kept])
        return (
            t,
            np.ascontiguousarray(Y[:kept]),
            np.ascontiguousarray(A[:kept]),
            rate_fix[:kept],
            plant_rows,
        )
