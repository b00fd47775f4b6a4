"""Stiff solver back-ends behind one function, with collision and boundary events.

The system is stiff (delta_i6 = 1e6 against O(1)-O(100) dynamics elsewhere), so only implicit
methods with an analytic Jacobian are offered. Back-ends step one accepted step at a time so
that events are checked on every step and nothing is integrated through a collision:

* after every accepted step the surface gaps (:func:`uavland.model.potentials.clearances`) are
  evaluated at the step's end and at interior points of its dense output;
* if any gap is <= 0 the crossing time is located with Brent's method on the dense output, the
  run stops there with status COLLISION (body-obstacle or body-body) or OUT_OF_BOUNDS (a wall).

The integrator here is scipy's ``Radau`` / ``BDF`` / ``LSODA`` (``scipy.integrate``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import BDF, LSODA, Radau
from scipy.optimize import brentq

from uavland.model import potentials as pt
from uavland.model.control import ControlLaw, closed_loop_rhs
from uavland.model.jacobian import closed_loop_jacobian
from uavland.scenario import Params

__all__ = ["Contact", "IntegrationOutput", "integrate", "find_contact", "SOLVERS"]

SOLVERS = {"radau": Radau, "bdf": BDF, "lsoda": LSODA}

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


def integrate(
    x0: np.ndarray,
    params: Params,
    law: ControlLaw,
    t_end: float,
    *,
    solver: str = "radau",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    t_eval: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
) -> IntegrationOutput:
    """Integrate the closed loop from t = 0 to t_end with a scipy stiff solver.

    ``t_eval`` None keeps every accepted step; otherwise the state is sampled at those times
    from each step's dense output (the last sample is the event time if the run stops early).
    """
    try:
        method = SOLVERS[solver]
    except KeyError:
        raise ValueError(f"unknown solver {solver!r}; choose one of {sorted(SOLVERS)}") from None

    def fun(_t, x):
        return closed_loop_rhs(x, params, law)

    def jac(_t, x):
        return closed_loop_jacobian(x, params, law)

    ode = method(fun, 0.0, np.asarray(x0, dtype=float), t_end, rtol=rtol, atol=atol, jac=jac)
    ts, ys, interpolants, step_times = [0.0], [ode.y.copy()], [], [0.0]
    eval_times = None if t_eval is None else np.asarray(t_eval, dtype=float)
    if eval_times is not None:
        ts, ys = [], []
        if eval_times.size and eval_times[0] <= 0.0:
            ts.append(0.0)
            ys.append(ode.y.copy())
            eval_times = eval_times[eval_times > 0.0]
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
        crossed_at = next((tc for tc in checks if min_gap(dense(tc), params) <= 0.0), None)
        t_stop = ode.t
        if crossed_at is not None:
            contact_time = brentq(
                lambda tc, d=dense: min_gap(d(tc), params),
                t_old,
                crossed_at,
                xtol=1e-12,
                rtol=1e-12,
            )
            contact = find_contact(dense(contact_time), params)
            t_stop = contact_time
        interpolants.append(dense)
        step_times.append(ode.t)
        if eval_times is None:
            ts.append(t_stop)
            ys.append(dense(t_stop) if crossed_at is not None else ode.y.copy())
        else:
            take = eval_times[(eval_times > t_old) & (eval_times <= t_stop)]
            if take.size:
                ts.extend(take.tolist())
                ys.extend(np.atleast_2d(dense(take).T))
            if crossed_at is not None and (not ts or ts[-1] < t_stop):
                ts.append(t_stop)
                ys.append(dense(t_stop))
        if progress is not None:
            progress(t_stop)
        if crossed_at is not None:
            message = f"{contact.describe()} at t = {contact_time:.6g}"
            break
    if success and contact is None:
        message = "reached t_end"
    return IntegrationOutput(
        t=np.asarray(ts, dtype=float),
        y=np.asarray(ys, dtype=float).reshape(len(ts), -1),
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
