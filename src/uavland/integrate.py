"""The dispatcher: one function that runs a registered solver back-end on the closed loop.

The system is stiff (delta_i6 = 1e6 against O(1)-O(100) dynamics elsewhere), so only implicit
methods with an analytic Jacobian are offered. Every back-end follows the contract of
:mod:`uavland.backends.base` (events checked on every step, the run stops at a contact, one
output type with one dense-output form) and is found by name in its registry:

* ``"cvode"`` (default): SUNDIALS CVODE BDF (scikit-sundae) on the compiled model
  (:mod:`uavland.model.kernels`): ``"cvode-dense"`` (dense LU of the analytic Jacobian) for
  n < ``KRYLOV_MIN_N``, ``"cvode-krylov"`` (GMRES, per-pair block preconditioner) from there,
  ``"cvode-blocks"`` (the Newton systems solved on those blocks alone) for threaded models;
  collision and boundary events are a CVODE root function (see :mod:`uavland.backends.cvode`);
* ``"radau"``, ``"bdf"``, ``"lsoda"``: scipy's steppers (:mod:`uavland.backends.scipy_steppers`)
  with the dense analytic Jacobian (compiled when the law has a kernel, numpy otherwise);
* ``"bdf-sparse"``: scipy BDF with the per-pair block-diagonal part of the Jacobian as a
  sparse matrix (an approximate Newton matrix for large n; measured in docs/performance.md).
* ``"radau-jit"``: scipy's Radau IIA 5 ported to numba, the whole step loop one compiled call
  (:mod:`uavland.backends.radau_jit`; the compiled model without a cut, shaping or threads).

An unknown name, or a kernel-only back-end asked for a law without a compiled kernel, is a
ValueError: nothing is substituted here (``simulate`` documents its one rule for user laws).
benchmarks/ and docs/performance.md give the measurements behind the default.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from uavland.backends import cvode as _cvode  # registers the cvode back-ends first
from uavland.backends import radau_jit as _radau_jit  # noqa: F401  (registers radau-jit)
from uavland.backends import scipy_steppers as _scipy  # noqa: F401  (registers scipy's)
from uavland.backends.base import BACKENDS, Problem, RunOutput, SaveAt, get_backend
from uavland.model.contact import Contact, contact_from_kernels, find_contact
from uavland.model.control import ControlLaw
from uavland.model.params import Params

if TYPE_CHECKING:  # numba loads with the first run, not with `import uavland`
    from uavland.model.kernels import Kernels

__all__ = [
    "Contact",
    "RunOutput",
    "IntegrationOutput",
    "SaveAt",
    "integrate",
    "find_contact",
    "contact_from_kernels",
    "SOLVERS",
    "KRYLOV_MIN_N",
]

SOLVERS = tuple(BACKENDS)
KRYLOV_MIN_N = _cvode.KRYLOV_MIN_N
IntegrationOutput = RunOutput  # the name before the back-end contract

_NO_MODEL = object()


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
    save: SaveAt | None = None,
    model: Kernels | None | object = _NO_MODEL,
) -> RunOutput:
    """Integrate the closed loop from t = 0 to t_end with the back-end named ``solver``.

    What is stored: ``save`` (:class:`~uavland.backends.base.SaveAt`), or built from
    ``t_eval`` / ``max_points``: t_eval None keeps every accepted step (or at most
    ``max_points`` of them, evenly thinned); otherwise the state is sampled at those times
    from the solver's interpolation (the last sample is the event time if the run stops
    early). ``interaction_radius`` (metres) cuts the pair repulsion smoothly beyond that centre
    distance (compiled laws only; see :mod:`uavland.model.kernels`). ``model``: the compiled
    kernels to run on when the caller has them already (simulate builds one per run); by
    default built here from (params, law, interaction_radius).
    """
    backend = get_backend(solver)
    if save is None:
        save = SaveAt(t_eval=t_eval, max_points=max_points)
    if model is _NO_MODEL:
        from uavland.model.kernels import compiled_model

        model = compiled_model(params, law, interaction_radius)
    problem = Problem(
        x0=np.asarray(x0, dtype=float),
        params=params,
        law=law,
        model=model,
        t_end=t_end,
        rtol=rtol,
        atol=atol,
        save=save,
        progress=progress,
    )
    return backend.run(problem)


def compiled_model(params: Params, law: ControlLaw, interaction_radius: float | None = None):
    """:func:`uavland.model.kernels.compiled_model` (its old home; kept for callers)."""
    from uavland.model.kernels import compiled_model as build

    return build(params, law, interaction_radius)


__all__ += ["compiled_model"]
