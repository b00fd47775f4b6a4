"""Analytic Jacobian of the closed-loop right-hand side (dense, (12 n, 12 n)).

With body positions q and velocities u, the closed loop is q' = u, u' = -(delta u + f(q)), so

    d q'/d u = I,   d u'/d u = -diag(delta),   d u'/d q = -df/dq,

and df/dq is the law's ``force_jacobian`` (the Hessian of L for the exact law). A law with its
own closed loop (``"relative"``) gives both d u'/d q and d u'/d u by ``acceleration_jacobian``.
"""

from __future__ import annotations

import numpy as np

from uavland.model.control import ControlLaw, check_planar
from uavland.model.params import Params
from uavland.model.planar import constrain_jacobian
from uavland.model.state import PLATFORM_POS, PLATFORM_VEL, UAV_POS, UAV_VEL, state_index

__all__ = ["closed_loop_jacobian", "body_index"]


def body_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    """State indices (2 n, 3) of the position and of the velocity of every body."""
    pos = np.concatenate([state_index(n, UAV_POS), state_index(n, PLATFORM_POS)])
    vel = np.concatenate([state_index(n, UAV_VEL), state_index(n, PLATFORM_VEL)])
    return pos, vel


def closed_loop_jacobian(x: np.ndarray, params: Params, law: ControlLaw) -> np.ndarray:
    """d(dx/dt)/dx, shape (12 n, 12 n), dense (platform z rows zero when planar)."""
    check_planar(law, params)
    n = params.n
    pos, vel = body_index(n)
    jac = np.zeros((12 * n, 12 * n))
    jac[pos.ravel(), vel.ravel()] = 1.0
    dacc = law.acceleration_jacobian(x, params)  # (2n, 2n, 3, 3) each: [body, body', axis, axis']
    jac[np.ix_(vel.ravel(), vel.ravel())] = dacc.velocity.transpose(0, 2, 1, 3).reshape(6 * n, -1)
    jac[np.ix_(vel.ravel(), pos.ravel())] = dacc.position.transpose(0, 2, 1, 3).reshape(6 * n, -1)
    return constrain_jacobian(jac, params)
