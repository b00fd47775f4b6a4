"""simulate(scenario, ...) -> Result: the single entry point."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uavland.backends._record import HermiteDense
from uavland.backends.base import RunOutput, SaveAt, get_backend
from uavland.feasibility import commanded_acceleration
from uavland.integrate import integrate
from uavland.metrics import LandingCriteria, evaluate_trajectory
from uavland.model.control import ControlLaw, get_law, rhs_from_accelerations
from uavland.model.planar import constrain_rhs
from uavland.result import Result, SimulationFailed, SolverStats, Status
from uavland.scenario import Scenario

__all__ = ["simulate", "auto_max_points", "AUTO_SAMPLING_MIN_N"]

# Automatic sampling for large n (docs/performance.md, "Output that scales"). Every stored
# sample costs an O(n^2) diagnostics evaluation (L, dL/dt, breakdown, clearances, the
# commanded accelerations), ~10 ms at n = 1000, so storing each of ~2000 steps more than
# doubled a plain call. Above AUTO_SAMPLING_MIN_N pairs (where CVODE's one-call fast path
# ends, backends/cvode.py: FAST_PATH_MAX_N) a call with neither t_eval nor max_points keeps
# at most max(AUTO_MIN_POINTS, AUTO_PAIR_BUDGET / n^2) samples. Up to AUTO_SAMPLING_MIN_N
# (Table I, every small scenario) every accepted step is stored, as before.
AUTO_SAMPLING_MIN_N = 100
AUTO_MIN_POINTS = 200
AUTO_PAIR_BUDGET = 2.0e7


def auto_max_points(n: int) -> int | None:
    """The ``max_points`` a plain call gets for n pairs: None (every step) up to
    AUTO_SAMPLING_MIN_N, else max(AUTO_MIN_POINTS, floor(AUTO_PAIR_BUDGET / n^2))."""
    if n <= AUTO_SAMPLING_MIN_N:
        return None
    return max(AUTO_MIN_POINTS, int(AUTO_PAIR_BUDGET // (n * n)))


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a positive finite number, got {value}")
    return value


def simulate(
    scenario: Scenario,
    t_end: float | None = None,
    law: str | ControlLaw | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    t_eval: np.ndarray | None = None,
    *,
    solver: str = "cvode",
    landing: LandingCriteria | None = None,
    progress: Callable[[float], None] | None = None,
    throw: bool = False,
    max_points: int | None = None,
    interaction_radius: float | None = None,
    rate: float | None = None,
    delay: float | None = None,
    saturate: bool | None = None,
    dropout: float | None = None,
    seed: int | None = None,
) -> Result:
    """Simulate the closed loop of eq. (3) + (15) from the scenario's initial state.

    Parameters left as None take the scenario's ``simulation`` settings (Table I defaults:
    t_end = 2200 s, law "exact", rtol 1e-8, atol 1e-10).

    t_eval: times (s) at which to store the state; None stores every accepted step (for
        n <= AUTO_SAMPLING_MIN_N = 100 pairs; beyond, see ``max_points``).
    solver: "cvode" (default: SUNDIALS CVODE BDF on the compiled model, dense LU for small n,
        GMRES with a per-pair block preconditioner for n >= integrate.KRYLOV_MIN_N, the
        Newton systems solved on those blocks alone for threaded models: n >= 1000 with a
        cut; ``backends.cvode.default_linear``), "cvode-dense", "cvode-krylov",
        "cvode-blocks", "radau", "bdf", "lsoda" (scipy.integrate),
        "bdf-sparse" or "radau-jit" (scipy's Radau compiled whole with numba; small n, no
        interaction radius); always with an analytic Jacobian (see :mod:`uavland.integrate` and
        docs/performance.md). One rule, applied here and nowhere else: a law without a
        compiled kernel (a user-defined one) runs on "radau" when the default "cvode" is
        asked for; ``Result.stats.solver`` says which ran. Any other name that cannot run the
        law (e.g. "cvode-dense" for a user law) is a ValueError.
    landing: tolerances of the landing test (:class:`uavland.metrics.LandingCriteria`).
    progress: called with the simulated time after every accepted step.
    throw: raise :class:`uavland.result.SimulationFailed` unless the run reached t_end.
    max_points: keep at most this many samples (every accepted step, evenly thinned as the
        run goes); ``Result.at`` then interpolates between the kept samples (cubic Hermite).
        Each stored sample costs an O(n^2) diagnostics evaluation, so for n > 100 pairs a
        call that gives neither ``t_eval`` nor ``max_points`` keeps at most
        max(200, 2e7 // n^2) samples (:func:`auto_max_points`: 1960 at n = 101, 500 at
        n = 200, 200 from n = 317); pass ``max_points`` (or ``t_eval``) to choose otherwise.
        Up to n = 100 (Table I) every accepted step is stored. A sampled run (``rate``)
        records rows of control samples instead: a plain call keeps at most
        ``sampled.SAMPLED_MAX_POINTS`` = 10,000 of them (and no more than the rule above for
        n > 100); with max_points M the first M // 2 samples, then every m-th, and the final
        state (``sampled.recorded_rows``). The controller still runs every sample, and the
        metrics (landing and touchdown times, peaks, time over limits, smallest gaps, the
        largest rise of L) are tracked on every sample in the compiled loop, so they do not
        depend on what is recorded (``Result.sample_summary``).
    interaction_radius: metres; pairs of bodies farther apart than this feel no mutual
        repulsion (cut smoothed so L stays C^5; a departure from the paper, see
        docs/performance.md). None (default) is the paper: all pairs interact.

    law: "exact" (default), "paper", "relative" (velocity matching; then ``Result.lyapunov``
        is L_rel, see docs/model.md) or a :class:`~uavland.model.control.ControlLaw`.
    The scenario's ``pairing: auto`` reorders its platforms by the Hungarian assignment before
    integrating; ``Result.scenario`` is the reordered scenario and ``Result.pairing`` says
    which file platform each UAV got (docs/model.md, "Pairing").
    rate, delay, saturate, dropout: override the scenario's ``control:`` section: a sampled
        (digital) controller at ``rate`` Hz with a zero-order hold, exact propagation and exact
        contact detection between samples (see :mod:`uavland.sampled`); None keeps the
        scenario's (default: continuous, the paper). seed: overrides ``disturbances.seed``.
        A sampled run takes ``interaction_radius`` (the cut law, its pair lists rebuilt inside
        the loop as bodies move) but no ``t_eval`` and no ``solver``.

    A collision, a wall strike or a solver failure is not an exception: the Result says so in
    ``status`` and ``message`` and holds the trajectory up to that moment.
    """
    scenario = _with_control(scenario, rate, delay, saturate, dropout, seed)
    settings = scenario.simulation
    t_end = _positive("t_end", settings.t_end if t_end is None else t_end)
    rtol = _positive("rtol", settings.rtol if rtol is None else rtol)
    atol = _positive("atol", settings.atol if atol is None else atol)
    control = get_law(settings.law if law is None else law)
    landing = LandingCriteria() if landing is None else landing
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
        if t_eval.ndim != 1 or np.any(np.diff(t_eval) <= 0) or t_eval[0] < 0 or t_eval[-1] > t_end:
            raise ValueError("t_eval: must be increasing times within [0, t_end]")
    get_backend(solver)  # an unknown name fails before anything is built
    if t_eval is None and max_points is None:
        max_points = auto_max_points(scenario.n)
        if scenario.control.rate is not None:  # a sampled run records at most this many rows
            from uavland.sampled import SAMPLED_MAX_POINTS

            max_points = min(max_points or SAMPLED_MAX_POINTS, SAMPLED_MAX_POINTS)
    save = SaveAt(t_eval=t_eval, max_points=max_points)
    from uavland.model.kernels import compiled_model  # numba loads with the first run

    # pairing "auto": the platforms reordered so that pair i is UAV i and its assigned
    # platform (the model and kernels run unchanged); the Result holds that scenario
    pairing = scenario.assignment
    scenario = scenario.assigned()
    params = scenario.params
    is_sampled = scenario.control.rate is not None
    if is_sampled and t_eval is not None:
        raise ValueError("t_eval: a sampled run records control samples (use max_points)")
    if is_sampled and solver != "cvode":
        raise ValueError(
            f"solver: a sampled run integrates exactly between samples, not {solver!r}"
        )
    # One compiled model per run, shared by the integration, the diagnostics and the Result.
    model = compiled_model(params, control, interaction_radius)
    sampled = None
    if is_sampled:
        from uavland.sampled import integrate_sampled

        sampled = integrate_sampled(
            scenario,
            control,
            model,
            t_end,
            max_points=max_points,
            progress=progress,
            landing=landing,
        )
        out = sampled.out
    else:
        if solver == "cvode" and model is None:
            # The documented rule for a run without a compiled kernel (a user-defined law):
            # the default runs on scipy's Radau with the law's own force_jacobian;
            # Result.stats.solver says so.
            solver = "radau"
        out = integrate(
            scenario.initial_state(),
            params,
            control,
            t_end,
            solver=solver,
            rtol=rtol,
            atol=atol,
            save=save,
            progress=progress,
            model=model,
        )
    diag = evaluate_trajectory(out.y, params, control, model=model)
    dense = out.dense
    if dense is None and out.t.size >= 2 and model is not None:
        # thinned samples: cubic Hermite through them with the compiled xdot as slopes (else
        # Result's own): from the diagnostics' commanded accelerations (no RHS call per
        # sample), or for a sampled run the RHS at each sample
        if sampled is None:
            xdot = constrain_rhs(rhs_from_accelerations(out.y, diag.accel), params)
        else:
            xdot = np.stack([model.rhs(x) for x in out.y])
        dense = HermiteDense(out.t, out.y, xdot, None)
    draft = Result(
        scenario=scenario,
        law=control.name,
        rtol=rtol,
        atol=atol,
        t_end=t_end,
        t=out.t,
        y=out.y,
        lyapunov=diag.lyapunov,
        lyapunov_rate=diag.lyapunov_rate
        if sampled is None
        else diag.lyapunov_rate + sampled.rate_fix,
        dissipation=diag.dissipation,
        breakdown=diag.breakdown,
        clearance=diag.clearance,
        status=Status.MAX_TIME,
        message=out.message,
        stats=SolverStats(out.solver, out.steps, out.nfev, out.njev, out.nlu),
        landing=landing,
        contact=out.contact,
        contact_time=out.contact_time,
        dense=dense,
        interaction_radius=interaction_radius,
        model=model,
        pairing=pairing,
        sample_summary=None if sampled is None else sampled.summary,
        accel=_commanded(out.y, params, control, interaction_radius, model, diag, sampled),
    )
    status, message = _outcome(out, draft)
    if sampled is not None:
        from uavland.sampled import sampled_outcome

        status, message = sampled_outcome(scenario, status, message, sampled.summary)
    status, message = _envelope_outcome(draft, status, message)
    result = draft.with_outcome(status, message)
    if throw:
        result.raise_for_status()
    return result


def _commanded(y, params, control, interaction_radius, model, diag, sampled) -> np.ndarray:
    """The commanded accelerations (T, 2 n, 3) of the run: the sampled loop's, else those the
    compiled diagnostics computed with L (every compiled model gives them; the values of
    ``commanded_acceleration`` to rounding), else computed here."""
    if sampled is not None:
        return sampled.accel
    if diag.accel is not None:
        return diag.accel
    return commanded_acceleration(y, params, control, interaction_radius, model=model)


def _outcome(out: RunOutput, draft: Result) -> tuple[Status, str]:
    """The status and message of a run: failure, contact, or how the pairs ended at t_end."""
    if not out.success:
        return Status.SOLVER_FAILED, out.message
    if out.contact is not None:
        status = Status.OUT_OF_BOUNDS if out.contact.out_of_bounds else Status.COLLISION
        return status, out.message
    if draft.metrics.all_landed:
        return Status.LANDED, "reached t_end; every pair landed"
    waiting = [str(p.pair) for p in draft.metrics.pairs if not p.landed]
    return Status.MAX_TIME, f"reached t_end; pair(s) {', '.join(waiting)} not landed"


def _with_control(scenario: Scenario, rate, delay, saturate, dropout, seed) -> Scenario:
    """The scenario with the keyword overrides of ``control:`` / ``disturbances.seed``, validated
    (a bad value is a one-line ValueError naming the field)."""
    control = {
        k: v
        for k, v in {"rate": rate, "delay": delay, "saturate": saturate, "dropout": dropout}.items()
        if v is not None
    }
    if not control and seed is None:
        return scenario
    from pydantic import ValidationError

    from uavland.io import format_validation_error
    from uavland.scenario import ScenarioError

    data = scenario.model_dump()
    data["control"].update(control)
    if seed is not None:
        data["disturbances"]["seed"] = seed
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise format_validation_error(exc) from None
    except ScenarioError as exc:
        raise ValueError(str(exc)) from None


def _envelope_outcome(draft: Result, status: Status, message: str) -> tuple[Status, str]:
    """A run over its vehicle limits says so: never a silent success (uavland.feasibility)."""
    metrics = draft.metrics
    if metrics.envelope_ok:
        return status, message
    if status.ok:
        status = Status.ENVELOPE_EXCEEDED
    note = "; ".join(metrics.envelope_violations)
    return status, f"{message}; vehicle limits exceeded: {note}"


__all__ += ["SimulationFailed"]
