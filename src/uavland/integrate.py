"""Stiff solver back-ends behind one function, with collision and boundary events.

The system is stiff (delta_i6 = 1e6 against O(1)-O(100) dynamics elsewhere), so only implicit
methods with an analytic Jacobian are offered. Back-ends step one accepted step at a time so
that events are checked on every step and nothing is integrated through a collision:

* after every accepted step the surface gaps (:func:`uavland.model.potentials.clearances`) are
  evaluated at the step's end and at interior points of its dense output;
* if any gap is <= 0 the crossing time is located with Brent's method on the dense output, the
  run stops there with status COLLISION (body-obstacle or body-body) or OUT_OF_BOUNDS (a wall).

Back-ends (``solver=``), all with an analytic Jacobian and all returning the same output:

* ``"cvode"`` (default): SUNDIALS CVODE BDF (scikit-sundae) on the compiled model
  (:mod:`uavland.model.kernels`): ``"cvode-dense"`` (dense LU of the analytic Jacobian) for
  n <= ``KRYLOV_MIN_N``, ``"cvode-krylov"`` (GMRES, per-pair block preconditioner) above;
  collision and boundary events are a CVODE root function (see :mod:`uavland.backends.cvode`);
* ``"radau"``, ``"bdf"``, ``"lsoda"``: scipy's steppers, the loop below, with the dense
  analytic Jacobian (compiled when the law has a kernel, numpy otherwise);
* ``"bdf-sparse"``: scipy BDF with the per-pair block-diagonal part of the Jacobian as a
  sparse matrix (an approximate Newton matrix for large n; measured in docs/performance.md).

benchmarks/ and docs/performance.md give the measurements behind the default.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import BDF, LSODA, Radau
from scipy.optimize import brentq

from uavland.metrics import CLEARANCE_KINDS
from uavland.model import potentials as pt
from uavland.model.control import ControlLaw, closed_loop_rhs
from uavland.model.jacobian import closed_loop_jacobian
from uavland.scenario import Params

__all__ = [
    "Contact",
    "IntegrationOutput",
    "integrate",
    "find_contact",
    "contact_from_kernels",
    "SOLVERS",
    "KRYLOV_MIN_N",
]

SCIPY_SOLVERS = {"radau": Radau, "bdf": BDF, "lsoda": LSODA, "bdf-sparse": BDF}
SOLVERS = ("cvode", "cvode-dense", "cvode-krylov", "radau", "bdf", "lsoda", "bdf-sparse")

# "cvode" switches from the dense direct solver to GMRES at this many pairs (measured, n = 10:
# dense 38 ms vs Krylov 48 ms; n = 20: 90 vs 62 ms; "crossover" rows of benchmarks/results.json).
KRYLOV_MIN_N = 16

# Interior points of each step at which gaps are checked (fractions of the step).
_INTERIOR_CHECKS = (0.25, 0.5, 0.75)


@dataclass(frozen=True)
class Contact:
    """The first gap to reach zero: which bodies, which kind, when."""

    kind: str  # "wall", "obstacle", "uav", "platform"
    body: str  # e.g. "uav 0" or "platform 1"
    other: str  # e.g. "wall z_max", "obstacle 1", "uav 1"
    gap: float  # the gap at the reported state (m), <= 0 up to root-finding tolerance

    @property
    def out_of_bounds(self) -> bool:
        return self.kind == "wall"

    def describe(self) -> str:
        return f"{self.body} touched {self.other}"


_WALL_NAMES = ("x = 0", "y = 0", "z = 0", "x = max", "y = max", "z = max")


def find_contact(x: np.ndarray, params: Params) -> Contact:
    """Name the smallest gap of state x."""
    gaps = pt.clearances(x, params)
    best = None
    for kind_name, arr in zip(gaps._fields, gaps, strict=True):
        if arr.size == 0:
            continue
        idx = np.unravel_index(np.argmin(arr), arr.shape)
        value = float(arr[idx])
        if best is None or value < best[0]:
            best = (value, kind_name, idx)
    value, kind_name, idx = best
    body_kind, other_kind = kind_name.split("_")
    body = f"{body_kind} {idx[0]}"
    if other_kind == "wall":
        return Contact("wall", body, f"wall {_WALL_NAMES[idx[1]]}", value)
    if other_kind == "obstacle":
        return Contact("obstacle", body, f"obstacle {idx[1]}", value)
    i, j = sorted(idx)
    return Contact(other_kind, f"{body_kind} {i}", f"{other_kind} {j}", value)


def contact_from_kernels(model, x: np.ndarray) -> Contact:
    """Name the smallest gap of state x with the compiled model (any n)."""
    gaps, where = model.gaps_where(x)
    k = int(np.argmin(gaps))
    body_kind, other_kind = CLEARANCE_KINDS[k].split("_")
    i, j = int(where[k, 0]), int(where[k, 1])
    value = float(gaps[k])
    if other_kind == "wall":
        return Contact("wall", f"{body_kind} {i}", f"wall {_WALL_NAMES[j]}", value)
    if other_kind == "obstacle":
        return Contact("obstacle", f"{body_kind} {i}", f"obstacle {j}", value)
    i, j = sorted((i, j))
    return Contact(other_kind, f"{body_kind} {i}", f"{other_kind} {j}", value)


def just_before_contact(
    t_hit: float, x_hit: np.ndarray, t_lo: float, state_at, gap
) -> tuple[float, np.ndarray]:
    """(t, x): (t_hit, x_hit) if its gap is not exactly 0, else the latest state_at(t) tried
    in [t_lo, t_hit] whose gap is not.

    Exactly touching gives L = inf, so a run stopped at a contact reports a state just
    before it. Steps back from t_hit by 1, 2, 4 ... ulps of t_hit: a position changes by
    less than one of its own ulps per ulp of t when the speed is below |x| / |t|.
    """
    t, x = t_hit, x_hit
    back = np.spacing(t_hit)
    while gap(x) == 0.0 and t_hit - back >= t_lo:
        t = t_hit - back
        x = state_at(t)
        back *= 2.0
    return t, x


def min_gap(x: np.ndarray, params: Params) -> float:
    """The smallest surface gap of state x over walls, obstacles and other bodies (m)."""
    return float(min(np.min(a) for a in pt.clearances(x, params) if a.size))


@dataclass
class IntegrationOutput:
    """What a back-end returns; :func:`uavland.simulate` turns it into a Result."""

    t: np.ndarray  # (T,)
    y: np.ndarray  # (T, 12 n)
    interpolants: list  # dense output of each step, or empty
    step_times: np.ndarray  # (steps + 1,) boundaries of the steps the interpolants cover
    success: bool
    message: str
    contact: Contact | None = None
    contact_time: float | None = None
    steps: int = 0
    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    stats: dict = field(default_factory=dict)
    dense: object | None = None  # callable t -> state, when ``interpolants`` is empty


def integrate(
    x0: np.ndarray,
    params: Params,
    law: ControlLaw,
    t_end: float,
    *,
    solver: str = "cvode",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    t_eval: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
    max_points: int | None = None,
    interaction_radius: float | None = None,
) -> IntegrationOutput:
    """Integrate the closed loop from t = 0 to t_end with the chosen back-end.

    ``t_eval`` None keeps every accepted step (or at most ``max_points`` of them, evenly
    thinned); otherwise the state is sampled at those times from the solver's interpolation
    (the last sample is the event time if the run stops early). ``interaction_radius``
    (metres) cuts the pair repulsion smoothly beyond that centre distance (compiled laws
    only; see :mod:`uavland.model.kernels`).
    """
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; choose one of {list(SOLVERS)}")
    if max_points is not None and int(max_points) < 2:
        raise ValueError(f"max_points: must be at least 2, got {max_points}")
    model = compiled_model(params, law, interaction_radius)
    if solver == "cvode" and model is None:
        # A user-defined law has no compiled kernel: the default runs it on scipy's Radau with
        # the law's own force_jacobian (Result.stats.solver says "radau").
        solver = "radau"
    if solver.startswith("cvode"):
        if model is None:
            raise ValueError(f"solver {solver!r}: law {law.name!r} has no compiled kernel")
        from uavland.backends.cvode import integrate_cvode

        linear = {"cvode-dense": "dense", "cvode-krylov": "krylov"}.get(solver)
        if linear is None:
            linear = "dense" if params.n < KRYLOV_MIN_N else "krylov"
        out = integrate_cvode(
            x0,
            model,
            t_end,
            linear=linear,
            rtol=rtol,
            atol=atol,
            t_eval=t_eval,
            max_points=max_points,
            progress=progress,
        )
    else:
        out = _integrate_scipy(
            x0, params, law, t_end, solver, rtol, atol, t_eval, progress, max_points, model
        )
    out.stats["solver"] = solver  # the back-end that ran
    return out


def compiled_model(params: Params, law: ControlLaw, interaction_radius: float | None = None):
    """The compiled kernels for this law, or None if the law has none (a user-defined law)."""
    from uavland.model.control import ExactGradientLaw, PaperLaw
    from uavland.model.kernels import Kernels

    if type(law) not in (ExactGradientLaw, PaperLaw):
        if interaction_radius is not None:
            raise ValueError("interaction_radius: only the built-in 'exact' and 'paper' laws")
        return None
    return Kernels(params, law.name, interaction_radius)


def _block_sparse_jacobian(model, x: np.ndarray):
    """The per-pair diagonal blocks of the Jacobian as a CSR matrix (12 n, 12 n)."""
    from scipy.sparse import bsr_matrix

    blocks = model.block_jacobian(x)
    n = blocks.shape[0]
    return bsr_matrix((blocks, np.arange(n), np.arange(n + 1)), shape=(12 * n, 12 * n)).tocsc()


def _integrate_scipy(
    x0, params, law, t_end, solver, rtol, atol, t_eval, progress, max_points, model
) -> IntegrationOutput:
    method = SCIPY_SOLVERS[solver]
    if model is not None:
        kern = model

        def fun(_t, x):
            return kern.rhs(x)

        if solver == "bdf-sparse":

            def jac(_t, x):
                return _block_sparse_jacobian(kern, x)

        else:

            def jac(_t, x):
                return kern.jacobian(x)

        def gap(x):
            return kern.event_gap(x)

    else:
        if solver == "bdf-sparse":
            raise ValueError(f"solver 'bdf-sparse': law {law.name!r} has no compiled kernel")

        def fun(_t, x):
            return closed_loop_rhs(x, params, law)

        def jac(_t, x):
            return closed_loop_jacobian(x, params, law)

        def gap(x):
            return min_gap(x, params)

    from uavland.backends._record import Recorder

    ode = method(fun, 0.0, np.asarray(x0, dtype=float), t_end, rtol=rtol, atol=atol, jac=jac)
    rec = Recorder(ode.y, t_eval, max_points)
    interpolants, step_times = [], [0.0]
    steps, contact, contact_time, message = 0, None, None, ""
    success = True
    while ode.status == "running":
        t_old = ode.t
        step_message = ode.step()
        if ode.status == "failed":
            success, message = False, f"solver failed at t = {ode.t:.6g}: {step_message}"
            break
        steps += 1
        if not np.all(np.isfinite(ode.y)):
            success, message = False, f"non-finite state at t = {ode.t:.6g}"
            break
        dense = ode.dense_output()
        # Collision and boundary check on this step (never integrate through one).
        checks = [t_old + f * (ode.t - t_old) for f in _INTERIOR_CHECKS] + [ode.t]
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
                find_contact(x_hit, params) if model is None else contact_from_kernels(model, x_hit)
            )
            t_stop = contact_time
        if max_points is None:  # each step's dense output is kept unless thinning
            interpolants.append(dense)
            step_times.append(ode.t)
        y_stop = x_hit if crossed_at is not None else ode.y.copy()
        rec.step(t_old, t_stop, y_stop, lambda ts, d=dense: d(ts).T, stopped=crossed_at is not None)
        if progress is not None:
            progress(t_stop)
        if crossed_at is not None:
            message = f"{contact.describe()} at t = {contact_time:.6g}"
            break
    if success and contact is None:
        message = "reached t_end"
    t, y = rec.arrays()
    return IntegrationOutput(
        t=t,
        y=y,
        interpolants=interpolants,
        step_times=np.asarray(step_times),
        success=success,
        message=message,
        contact=contact,
        contact_time=contact_time,
        steps=steps,
        nfev=int(ode.nfev),
        njev=int(ode.njev),
        nlu=int(ode.nlu),
    )
