"""The mathematics of the paper and nothing else: potentials, control laws, Jacobian."""

from uavland.model.control import LAWS, ControlLaw, closed_loop_rhs, get_law, register_law
from uavland.model.jacobian import closed_loop_jacobian
from uavland.model.potentials import (
    clearances,
    gradient,
    hessian,
    lyapunov,
    lyapunov_breakdown,
    potential,
)
from uavland.model.state import State, pack, unpack

__all__ = [
    "LAWS",
    "ControlLaw",
    "State",
    "clearances",
    "closed_loop_jacobian",
    "closed_loop_rhs",
    "get_law",
    "gradient",
    "hessian",
    "lyapunov",
    "lyapunov_breakdown",
    "pack",
    "potential",
    "register_law",
    "unpack",
]
