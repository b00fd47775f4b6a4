"""scipy's implicit steppers (``radau``, ``bdf``, ``lsoda``, ``bdf-sparse``) as back-ends.

One loop for all of them: step, check the gaps at the step's end and at interior points of its
dense output, locate a crossing with Brent's method and stop there. The Jacobian is analytic:
the compiled one when the law has a kernel, the law's own ``force_jacobian`` (numpy)
otherwise; ``bdf-sparse`` uses the per-pair block-diagonal part of the compiled Jacobian as a
sparse matrix (an approximate Newton matrix for large n; measured in docs/performance.md).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import BDF, LSODA, OdeSolution, Radau
from scipy.optimize import brentq
from scipy.sparse import bsr_matrix

from uavland.model.contact import contact_from_kernels, find_contact, min_gap
from uavland.model.control import closed_loop_rhs
from uavland.model.jacobian import closed_loop_jacobian
from uavland.solvers.base import (
    INTERIOR_CHECKS,
    Backend,
    Outcome,
    Problem,
    RunOutput,
    just_before_contact,
    register_backend,
)
from uavland.solvers.recorder import Recorder

__all__ = ["ScipyBackend", "RadauBackend", "BDFBackend", "LSODABackend", "SparseBDFBackend"]


def _block_sparse_jacobian(model, x: np.ndarray):
    """The per-pair diagonal blocks of the Jacobian as a CSC matrix (12 n, 12 n)."""
    blocks = model.block_jacobian(x)
    n = blocks.shape[0]
    return bsr_matrix((blocks, np.arange(n), np.arange(n + 1)), shape=(12 * n, 12 * n)).tocsc()


class ScipyBackend(Backend):
    """A scipy ``OdeSolver`` stepped one accepted step at a time."""

    method: type = Radau
    sparse_jacobian: bool = False

    def _functions(self, problem: Problem):
        model, params, law = problem.model, problem.params, problem.law
        if model is not None:

            def fun(_t, x):
                return model.rhs(x)

            if self.sparse_jacobian:

                def jac(_t, x):
                    return _block_sparse_jacobian(model, x)

            else:

                def jac(_t, x):
                    return model.jacobian(x)

            return fun, jac, model.event_gap

        def fun(_t, x):
            return closed_loop_rhs(x, params, law)

        def jac(_t, x):
            return closed_loop_jacobian(x, params, law)

        def gap(x):
            return min_gap(x, params)

        return fun, jac, gap

    def run(self, problem: Problem) -> RunOutput:
        self.check(problem)
        fun, jac, gap = self._functions(problem)
        model, params, save = problem.model, problem.params, problem.save
        progress = problem.progress
        x0 = np.asarray(problem.x0, dtype=float)
        ode = self.method(
            fun, 0.0, x0, problem.t_end, rtol=problem.rtol, atol=problem.atol, jac=jac
        )
        rec = Recorder(ode.y, save)
        keep_dense = save.max_points is None  # each step's dense output is kept unless thinning
        interpolants, step_times = [], [0.0]
        steps, contact, contact_time, message = 0, None, None, ""
        outcome = Outcome.REACHED_END
        while ode.status == "running":
            t_old, y_old = ode.t, ode.y.copy()
            step_message = ode.step()
            if ode.status == "failed":
                outcome = Outcome.SOLVER_FAILED
                message = f"solver failed at t = {ode.t:.6g}: {step_message}"
                rec.end(t_old, y_old)
                break
            steps += 1
            if not np.all(np.isfinite(ode.y)):
                outcome, message = Outcome.DIVERGED, f"non-finite state at t = {ode.t:.6g}"
                rec.end(t_old, y_old)
                break
            dense = ode.dense_output()
            # Collision and boundary check on this step (never integrate through one).
            checks = [t_old + f * (ode.t - t_old) for f in INTERIOR_CHECKS] + [ode.t]
            crossed_at = next((tc for tc in checks if gap(dense(tc)) <= 0.0), None)
            t_stop = ode.t
            if crossed_at is not None:
                contact_time = brentq(
                    lambda tc, d=dense: gap(d(tc)),
                    t_old,
                    crossed_at,
                    xtol=1e-12,
                    rtol=1e-12,
                )
                contact_time, x_hit = just_before_contact(
                    contact_time, dense(contact_time), t_old, dense, gap
                )
                contact = (
                    find_contact(x_hit, params)
                    if model is None
                    else contact_from_kernels(model, x_hit)
                )
                t_stop = contact_time
            if keep_dense:
                interpolants.append(dense)
                step_times.append(ode.t)
            y_stop = x_hit if crossed_at is not None else ode.y.copy()
            rec.step(
                t_old, t_stop, y_stop, lambda ts, d=dense: d(ts).T, stopped=crossed_at is not None
            )
            if progress is not None:
                progress(t_stop)
            if crossed_at is not None:
                message = f"{contact.describe()} at t = {contact_time:.6g}"
                break
        if contact is not None:
            outcome = Outcome.CONTACT
        elif outcome is Outcome.REACHED_END:
            message = "reached t_end"
        t, y = rec.arrays()
        return RunOutput(
            t=t,
            y=y,
            dense=OdeSolution(np.asarray(step_times), interpolants) if interpolants else None,
            outcome=outcome,
            message=message,
            solver=self.name,
            contact=contact,
            contact_time=contact_time,
            steps=steps,
            nfev=int(ode.nfev),
            njev=int(ode.njev),
            nlu=int(ode.nlu),
        )


@register_backend
class RadauBackend(ScipyBackend):
    """scipy Radau IIA (order 5) with the dense analytic Jacobian."""

    name = "radau"
    method = Radau


@register_backend
class BDFBackend(ScipyBackend):
    """scipy BDF (orders 1-5) with the dense analytic Jacobian."""

    name = "bdf"
    method = BDF


@register_backend
class LSODABackend(ScipyBackend):
    """scipy LSODA (Adams / BDF switching) with the dense analytic Jacobian."""

    name = "lsoda"
    method = LSODA


@register_backend
class SparseBDFBackend(ScipyBackend):
    """scipy BDF with the per-pair block-diagonal Jacobian as a sparse matrix (compiled only)."""

    name = "bdf-sparse"
    method = BDF
    sparse_jacobian = True
    needs_kernels = True
