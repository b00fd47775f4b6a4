"""The state vector: its layout is defined here and nowhere else.

For n pairs the state x has 12 n entries, pair by pair (so the Jacobian of pair i sits in one
12 x 12 diagonal block):

    x.reshape(n, 4, 3)[i] = [uav_pos_i, uav_vel_i, platform_pos_i, platform_vel_i]

i.e. (xp, yp, zp, nu_p, omega_p, mu_p, xv, yv, zv, nu_v, omega_v, mu_v) of eq. (3).
Leading batch dimensions are allowed: x of shape (..., 12 n).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["State", "unpack", "pack", "norms", "UAV_POS", "UAV_VEL", "PLATFORM_POS", "PLATFORM_VEL"]

# Slot of each quantity in the (n, 4, 3) view.
UAV_POS, UAV_VEL, PLATFORM_POS, PLATFORM_VEL = 0, 1, 2, 3


class State(NamedTuple):
    """Views into a state vector; each field has shape (..., n, 3)."""

    uav_pos: np.ndarray
    uav_vel: np.ndarray
    platform_pos: np.ndarray
    platform_vel: np.ndarray


def unpack(x: np.ndarray) -> State:
    """Split x (..., 12 n) into views of shape (..., n, 3) (no copy)."""
    x = np.asarray(x)
    blocks = x.reshape(*x.shape[:-1], -1, 4, 3)
    return State(
        blocks[..., UAV_POS, :],
        blocks[..., UAV_VEL, :],
        blocks[..., PLATFORM_POS, :],
        blocks[..., PLATFORM_VEL, :],
    )


def pack(
    uav_pos: np.ndarray, uav_vel: np.ndarray, platform_pos: np.ndarray, platform_vel: np.ndarray
) -> np.ndarray:
    """Inverse of :func:`unpack`: four (..., n, 3) arrays -> x (..., 12 n)."""
    blocks = np.stack([uav_pos, uav_vel, platform_pos, platform_vel], axis=-2)
    return blocks.reshape(*blocks.shape[:-3], -1).astype(float, copy=False)


def state_index(n: int, slot: int) -> np.ndarray:
    """Flat indices (n, 3) of one slot (UAV_POS ...) in a state vector of n pairs."""
    return (np.arange(n)[:, None] * 12 + slot * 3 + np.arange(3)[None, :]).astype(np.intp)


def norms(v: np.ndarray) -> np.ndarray:
    """(...,) Euclidean lengths of the 3-vectors v (..., 3).

    The same sum as ``np.linalg.norm(v, axis=-1)``, (v0^2 + v1^2) + v2^2, spelt out: numpy's
    reduction over a last axis of length 3 costs about 4x more (0.2 ms against 0.05 ms for
    (1938, 4, 3), a Table I run's accelerations).
    """
    v = np.asarray(v, dtype=float)
    return np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1] + v[..., 2] * v[..., 2])
