"""SUNDIALS CVODE (variable-order BDF, through scikit-sundae) with the compiled model.

Two linear-solver set-ups for the Newton iteration of each implicit step:

* ``"cvode-dense"``: dense direct solve with the analytic closed-loop Jacobian from
  :mod:`uavland.model.kernels` (the fastest choice for small n);
* ``"cvode-krylov"``: Jacobian-free Newton-Krylov: GMRES with Jacobian-vector products by
  difference quotients of the compiled RHS, preconditioned by the exact per-pair 12 x 12
  diagonal blocks of the Jacobian, (I - gamma J_ii)^-1. The stiff part of the problem
  (delta_i6 = 1e6, walls, attraction) lives inside those blocks; the pair couplings left out
  are weak, so GMRES converges in a few iterations. Memory and work are O(n) per Krylov
  vector plus the O(K) pair loop of the RHS, where a dense LU would be O(n^3).

Collision and boundary events: one CVODE root function, the smallest surface gap of the
state (continuous; its argmin may switch, which root finding tolerates). CVODE checks its
sign on every step and locates the crossing on its own interpolant, so the run stops at the
contact and never integrates through it. scikit-sundae does not expose CVODE's
interpolant (CVodeGetDky) after the run, so the dense output for ``Result.at`` samples it at
4 interior points of every step while the step is current and keeps one degree-5 polynomial
per step (:class:`~uavland.backends._steppoly.StepPolynomials`); for n > STEP_SAMPLING_MAX_N
a cubic Hermite through the steps. ``t_eval`` samples come from CVODE's own interpolation.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uavland.backends._record import HermiteDense, Recorder
from uavland.backends._steppoly import STEP_NODES, StepPolynomials
from uavland.model.kernels import Kernels, block_apply, block_inverse

__all__ = ["integrate_cvode", "STEP_SAMPLING_MAX_N"]

# Up to this n the dense output samples CVODE's own interpolant at 4 interior points of every
# step (exact for its order <= 5 polynomial; 4 cheap calls per step). Above it, a cubic
# Hermite through the steps with y' = f(y) (no extra storage; less accurate in the stiff
# velocity components, where f is a difference of large terms).
STEP_SAMPLING_MAX_N = 100
DENSE_OUTPUT_QUINTIC_MAX_N = 0

_ROOT_RETURN = 2  # CV_ROOT_RETURN

# CVODE is run at TOL_SCALE times the requested rtol and atol. Its BDF controls the local
# error like scipy's Radau, but its global error on Table I is larger: measured against the
# tight reference (tests/data/regression_table1.json) the worst state error is up to 32
# (rtol |x| + atol) at the requested tolerances, 3.7 at a tenth of them, where Radau gives
# 0.42. Scaling keeps "rtol" meaning the same accuracy on every back-end (cost: ~1.4x steps).
TOL_SCALE = 0.1


def integrate_cvode(
    x0: np.ndarray,
    model: Kernels,
    t_end: float,
    *,
    linear: str = "dense",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    t_eval: np.ndarray | None = None,
    max_points: int | None = None,
    progress: Callable[[float], None] | None = None,
    krylov_dim: int = 12,
):
    """Integrate with CVODE BDF; returns an :class:`uavland.integrate.IntegrationOutput`."""
    from sksundae.cvode import CVODE, CVODEPrecond

    from uavland.integrate import IntegrationOutput, contact_from_kernels

    x0 = np.ascontiguousarray(x0, dtype=float)

    calls = [0]  # every RHS evaluation, the Krylov difference quotients included

    def rhs(_t, y, yp):
        calls[0] += 1
        model.rhs(y, yp)

    def events(_t, y, g):
        g[0] = model.event_gap(y)

    events.terminal = [True]
    events.direction = [-1]
    options = dict(
        rtol=rtol * TOL_SCALE,
        atol=atol * TOL_SCALE,
        method="BDF",
        eventsfn=events,
        num_events=1,
        max_num_steps=1_000_000,
    )
    if linear == "dense":

        def jac(_t, y, _yp, JJ):
            model.jacobian(y, JJ)

        options.update(linsolver="dense", jacfn=jac)
    elif linear == "krylov":
        store = {}

        def psetup(_t, y, _yp, jok, jnew, gamma):
            if jok and "blocks" in store:
                jnew[0] = 0
            else:
                store["blocks"] = model.block_jacobian(y)
                store["nje"] = store.get("nje", 0) + 1
                jnew[0] = 1
            store["inv"] = block_inverse(store["blocks"], gamma)

        def psolve(_t, _y, _yp, rvec, zvec, _gamma, _delta, _lr):
            block_apply(store["inv"], rvec, zvec)

        options.update(
            linsolver="gmres", krylov_dim=krylov_dim, precond=CVODEPrecond(psetup, psolve)
        )
    else:
        raise ValueError(f"linear: 'dense' or 'krylov', got {linear!r}")

    solver = CVODE(rhs, **options)
    solver.init_step(0.0, x0)
    rec = Recorder(x0, t_eval, max_points)
    keep_steps = max_points is None  # dense output from every step unless thinning
    sample_steps = keep_steps and model.n <= STEP_SAMPLING_MAX_N
    step_t, step_y, step_nodes = [0.0], [x0.copy()], []

    t_prev, steps, success, message = 0.0, 0, True, ""
    contact, contact_time = None, None
    nfev = njev = 0

    def interpolate(ts):
        return np.stack([np.array(solver.step(float(tq)).y, dtype=float) for tq in ts])

    while True:
        out = solver.step(t_end, method="onestep", tstop=t_end)
        nfev, njev = int(out.nfev), int(out.njev)
        if not out.success:
            success, message = False, f"solver failed at t = {t_prev:.6g}: {out.message}"
            break
        t_now = float(out.t)
        if t_now <= t_prev:  # CVODE re-reports its last step after an interpolation call
            continue
        y = np.array(out.y, dtype=float)
        steps += 1
        if not np.all(np.isfinite(y)):
            success, message = False, f"non-finite state at t = {t_now:.6g}"
            break
        hit = out.status == _ROOT_RETURN
        if hit:
            for _ in range(8):  # exactly touching gives L = inf: report the last ulp before
                if model.min_gap(y) != 0.0:
                    break
                t_now = float(np.nextafter(t_now, t_prev))
                y = interpolate([t_now])[0]
            contact_time = t_now
            contact = contact_from_kernels(model, y)
        rec.step(t_prev, t_now, y, interpolate, stopped=hit)
        if sample_steps:
            nodes = t_prev + STEP_NODES[1:-1] * (t_now - t_prev)
            step_nodes.append(np.vstack([step_y[-1], interpolate(nodes), y]))
        if keep_steps:
            step_t.append(t_now)
            step_y.append(y)
        if progress is not None:
            progress(t_now)
        t_prev = t_now
        if hit:
            message = f"{contact.describe()} at t = {contact_time:.6g}"
            break
        if t_now >= t_end:
            break
    if success and contact is None:
        message = "reached t_end"
    t, ys = rec.arrays()
    nfev = calls[0]  # CVODE's own nfev leaves out the RHS calls of the Jv quotients
    if linear == "krylov":
        njev = store.get("nje", 0)
    dense = None
    if sample_steps and step_nodes:
        dense = StepPolynomials(np.asarray(step_t), np.asarray(step_nodes))
    elif keep_steps:
        dense = _dense_output(model, np.asarray(step_t), np.asarray(step_y))
    return IntegrationOutput(
        t=t,
        y=ys,
        interpolants=[],
        step_times=np.asarray(step_t),
        success=success,
        message=message,
        contact=contact,
        contact_time=contact_time,
        steps=steps,
        nfev=nfev,
        njev=njev,
        nlu=0,
        dense=dense,
    )


def _dense_output(model: Kernels, t: np.ndarray, y: np.ndarray) -> HermiteDense | None:
    if t.size < 2:
        return None
    yp = np.stack([model.rhs(row) for row in y])
    ypp = None
    if model.n <= DENSE_OUTPUT_QUINTIC_MAX_N:
        ypp = np.stack([model.jacobian(row) @ d for row, d in zip(y, yp, strict=True)])
    return HermiteDense(t, y, yp, ypp)
