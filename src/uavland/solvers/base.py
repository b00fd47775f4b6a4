"""The back-end contract: what every solver back-end takes, returns and must guarantee.

Modelled on scipy's :class:`scipy.integrate.OdeSolver`: a back-end is a small class with a
``name``, registered with :func:`register_backend` so that ``simulate(..., solver=name)``
finds it, and one method, :meth:`Backend.run`, that integrates a :class:`Problem` and returns
a :class:`RunOutput`. The registry (``BACKENDS``) is the only place names are resolved; an
unknown name, or a back-end that cannot run this problem (a law without a compiled kernel on a
kernel-only back-end), is a ``ValueError`` naming the problem, never a silent substitute.

What a back-end must do
-----------------------
* Integrate the closed loop from t = 0 towards ``problem.t_end`` one accepted step at a time
  (or with an equivalent in-solver event function), so that a contact is never integrated
  through: after each step the surface gap is checked; where it reaches zero the run stops at
  the contact (:func:`just_before_contact` gives the state just before an exact touch) and the
  output names it (:class:`uavland.model.contact.Contact`).
* Store the samples that ``problem.save`` (:class:`SaveAt`) asks for, through
  :class:`uavland.solvers.recorder.Recorder`.
* Return its dense output in one form: ``RunOutput.dense``, a callable ``t -> state`` (scalar t
  gives (12 n,), an array of k times gives (12 n, k), like scipy's ``OdeSolution``), or None
  when the samples were thinned and the back-end keeps no interpolant.
* Count its cost (steps, RHS and Jacobian evaluations, LU factorisations) in the output.
* Say how it ended with an :class:`Outcome` code (the role of diffrax's ``RESULTS``): the
  caller classifies the run from that code, never from the message text.

Attributes of a back-end class
------------------------------
name : str
    The ``solver=`` name.
needs_kernels : bool
    True if it runs only on the compiled model (:class:`uavland.compiled.Kernels`).
dense_from_steps : bool
    True if its dense output is the polynomial through its accepted steps
    (:class:`~uavland.solvers.step_dense.StepLagrange`), so that a saved run that kept every
    step gets the same ``at()`` back.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import ClassVar

import numpy as np

from uavland.model.contact import Contact
from uavland.model.control import ControlLaw
from uavland.model.params import Params

__all__ = [
    "Outcome",
    "SolverStats",
    "SaveAt",
    "Problem",
    "RunOutput",
    "Backend",
    "BACKENDS",
    "register_backend",
    "get_backend",
    "just_before_contact",
    "INTERIOR_CHECKS",
]

# Interior points of each step at which step-by-step back-ends check the gaps (fractions).
INTERIOR_CHECKS = (0.25, 0.5, 0.75)


class Outcome(str, Enum):
    """How a back-end's integration ended."""

    REACHED_END = "reached_end"  # t_end reached
    ALL_LANDED = "all_landed"  # stopped at the last pair's soft touchdown (landing.stop)
    CONTACT = "contact"  # stopped at a contact; RunOutput.contact names it
    HARD_LANDING = "hard_landing"  # stopped at a touchdown outside the soft limits
    MISSED_DECK = "missed_deck"  # stopped where a UAV met its deck's plane beside the deck
    PLANT_FAILED = "plant_failed"  # a vehicle's plant flipped or diverged
    PLANT_SATURATED = "plant_saturated"  # a vehicle held at its thrust limit too long
    DIVERGED = "diverged"  # the state became non-finite
    SOLVER_FAILED = "solver_failed"  # the integrator gave up (step size, convergence)


@dataclass(frozen=True)
class SolverStats:
    """Cost of a run: accepted steps (control samples for the sampled loop), RHS, Jacobian
    evaluations, LU factorisations."""

    solver: str
    steps: int
    nfev: int
    njev: int
    nlu: int


@dataclass(frozen=True, eq=False)
class SaveAt:
    """Which samples a run stores (the role of diffrax's ``SaveAt``).

    ``SaveAt()``: every accepted step (and the dense output of all of them);
    ``SaveAt(t_eval=times)``: exactly those times (s, increasing, within [0, t_end]) from the
    solver's interpolation, plus the stop time if the run ends early;
    ``SaveAt(max_points=m)``: every accepted step, thinned evenly as the run goes to at most
    m samples (m >= 2; the first and last state always kept).
    """

    t_eval: np.ndarray | None = None
    max_points: int | None = None

    def __post_init__(self):
        if self.t_eval is not None and self.max_points is not None:
            raise ValueError("SaveAt: give t_eval or max_points, not both")
        if self.max_points is not None and int(self.max_points) < 2:
            raise ValueError(f"max_points: must be at least 2, got {self.max_points}")
        if self.t_eval is not None:
            object.__setattr__(self, "t_eval", np.asarray(self.t_eval, dtype=float))

    @property
    def every_step(self) -> bool:
        """True when every accepted step is stored (no t_eval, no thinning)."""
        return self.t_eval is None and self.max_points is None


@dataclass(frozen=True, eq=False)
class Problem:
    """One integration: the closed loop of ``law`` on ``params`` from ``x0`` to ``t_end``.

    x0: (12 n,) initial state; model: the compiled kernels of (params, law, interaction
    radius), or None for a law without one; rtol, atol: requested tolerances; save: which
    samples to store; progress: called with the simulated time after every accepted step;
    scenario: the validated scenario, for back-ends that read its sections (the sampled loop:
    ``control``, ``disturbances``, ``vehicles``); landing: its landing tolerances
    (:class:`uavland.scenario.landing.LandingCriteria`), which the sampled loop tracks.
    """

    x0: np.ndarray
    params: Params
    law: ControlLaw
    model: object | None  # uavland.compiled.Kernels
    t_end: float
    rtol: float = 1e-8
    atol: float = 1e-10
    save: SaveAt = SaveAt()
    progress: Callable[[float], None] | None = None
    scenario: object | None = None  # uavland.scenario.Scenario
    landing: object | None = None  # uavland.scenario.landing.LandingCriteria


@dataclass(frozen=True, eq=False)
class RunOutput:
    """What every back-end returns; :func:`uavland.simulate` turns it into a Result.

    t: (T,) s; y: (T, 12 n); dense: t -> state (see the module docstring) or None;
    outcome: how it ended; message: why it stopped, in words; contact, contact_time: the
    contact that stopped it (None if none); solver: the back-end that ran; steps, nfev, njev,
    nlu: its cost. A sampled run adds the command held from each kept sample, ``accel``
    (T, 2 n, 3) m/s^2, ``rate_fix`` (T,) (dL/dt at t_k+ minus the continuous closed loop's there)
    and ``sample_summary`` (what the metrics need from every control sample,
    :class:`~uavland.solvers.sampled_dense.SampleSummary`); with a ``plant:`` beyond the point
    mass, ``plant_rows`` (T, 2 n, ROW_WIDTH) (:func:`uavland.solvers.plant_loop.plant_row`).
    """

    t: np.ndarray
    y: np.ndarray
    dense: Callable | None
    outcome: Outcome
    message: str
    solver: str
    contact: Contact | None = None
    contact_time: float | None = None
    steps: int = 0
    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    accel: np.ndarray | None = None
    rate_fix: np.ndarray | None = None
    sample_summary: object | None = None
    plant_rows: np.ndarray | None = None

    @property
    def success(self) -> bool:
        """False if the solver failed or the state became non-finite."""
        return self.outcome not in (Outcome.DIVERGED, Outcome.SOLVER_FAILED)

    @property
    def stats(self) -> SolverStats:
        return SolverStats(self.solver, self.steps, self.nfev, self.njev, self.nlu)


class Backend(ABC):
    """Base class of the solver back-ends (see the module docstring for the contract)."""

    name: ClassVar[str]
    needs_kernels: ClassVar[bool] = False
    # True if its dense output is rebuilt exactly from every accepted step (a loaded Result
    # that kept every step rebuilds it: uavland.solvers.step_dense.StepLagrange)
    dense_from_steps: ClassVar[bool] = False

    def check(self, problem: Problem) -> None:
        """Raise ValueError if this back-end cannot run ``problem``."""
        if self.needs_kernels and problem.model is None:
            raise ValueError(
                f"solver {self.name!r}: law {problem.law.name!r} has no compiled kernel"
            )

    @abstractmethod
    def run(self, problem: Problem) -> RunOutput:
        """Integrate ``problem``; a collision or a failure is a returned value, not raised."""


BACKENDS: dict[str, type[Backend]] = {}


def register_backend(cls: type[Backend]) -> type[Backend]:
    """Class decorator: make a back-end selectable by its ``name``."""
    BACKENDS[cls.name] = cls
    return cls


def get_backend(name: str) -> Backend:
    """The back-end registered as ``name``; ValueError naming the choices otherwise."""
    try:
        return BACKENDS[name]()
    except KeyError:
        raise ValueError(f"unknown solver {name!r}; choose one of {list(BACKENDS)}") from None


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
