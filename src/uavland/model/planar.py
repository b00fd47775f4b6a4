"""Platforms on the ground (``platform_motion: planar``, not the paper): the constraint.

With ``Params.planar`` every platform keeps its initial height: its z position and z velocity
are held, z_v' = 0 and mu_v' = 0, and the law acts on x, y only. The closed loop is the paper's
(eq. 15) with the platform z rows of dx/dt set to zero, which is the gradient law of L restricted
to the constraint manifold {z_v = z_v(0), mu_v = 0}: there dL/dt = -sum(delta v^2) still holds
(proof in docs/model.md, "Platforms on the ground"), and delta_i6 (the platforms' z damping)
multiplies a velocity that is zero, so it has no effect.

The constraint is applied to the closed loop's output only (dx/dt, the commanded accelerations,
the rows of the Jacobian), so any law whose closed loop is -(delta v + f) gets it unchanged. A law
with its own closed loop (the relative law: its UAV is fed its platform's acceleration) is
refused, since its L_rel identity would need that feed-forward constrained too.
"""

from __future__ import annotations

import numpy as np

from uavland.model.params import Params
from uavland.model.state import PLATFORM_POS, PLATFORM_VEL

__all__ = [
    "planar_rows",
    "law_refused",
    "constrain_rhs",
    "constrain_accelerations",
    "constrain_jacobian",
]

_Z = 2  # the z axis of a (.., 3) slot


def planar_rows(n: int) -> np.ndarray:
    """State indices (2 n,) that the constraint holds: platform z position, then z velocity."""
    pair = np.arange(n) * 12
    return np.concatenate([pair + 3 * PLATFORM_POS + _Z, pair + 3 * PLATFORM_VEL + _Z])


def law_refused(name: str) -> str:
    """The one-line error for a law with its own closed loop under the constraint."""
    return (
        f"platform_motion: planar needs a law whose closed loop is -(delta v + f) "
        f"(exact, paper or a force law), not {name!r}"
    )


def constrain_rhs(xdot: np.ndarray, params: Params) -> np.ndarray:
    """xdot (..., 12 n) with the platform z rows zeroed when planar (in place; returned)."""
    if params.planar:
        xdot[..., planar_rows(params.n)] = 0.0
    return xdot


def constrain_accelerations(acc: np.ndarray, params: Params) -> np.ndarray:
    """acc (2 n, 3), rows n..2 n - 1 the platforms, with their z zeroed when planar (in place)."""
    if params.planar:
        acc[params.n :, _Z] = 0.0
    return acc


def constrain_jacobian(jac: np.ndarray, params: Params) -> np.ndarray:
    """The closed-loop Jacobian (12 n, 12 n) with the held rows zeroed when planar (in place).

    Only rows: the held rows of dx/dt are zero everywhere, so their derivatives are; the other
    rows keep their columns for z (a platform's x, y force depends on its height), which makes
    this the exact Jacobian of the constrained right-hand side (FD-tested).
    """
    if params.planar:
        jac[planar_rows(params.n), :] = 0.0
    return jac
