"""Named kernel arguments: the model arrays (a NamedTuple, unpacked before each call) and the
slots of a pair list."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "ModelArrays",
    "pair_list",
    "UAV",
    "UAV_GAIN",
    "PLATFORM",
    "PLATFORM_GAIN",
    "ZETA_T",
    "PSI_T",
    "CROSS",
    "CROSS_GAIN",
]


class ModelArrays(NamedTuple):
    """The scenario's arrays in the order the kernels take them (see model.params.Params)."""

    uav_radius: np.ndarray  # (n,) m
    platform_radius: np.ndarray  # (n,) m
    target: np.ndarray  # (n, 3) m
    workspace: np.ndarray  # (3,) m
    obstacle_center: np.ndarray  # (q, 3) m
    obstacle_radius: np.ndarray  # (q,) m
    beta: np.ndarray  # (n, 6)
    gamma: np.ndarray  # (n, 6)
    alpha: np.ndarray  # (n, q)
    varsigma: np.ndarray  # (n, q)
    zeta: np.ndarray  # (n, n)
    psi: np.ndarray  # (n, n)


# A pair list is a plain 8-tuple, its slots named by these constants (numba folds them, so
# ``pairs[UAV]`` costs what ``pairs[0]`` does). Not a NamedTuple: numba types a NamedTuple
# argument in Python on every call, about 1 us more per RHS call (measured, Table I bound
# RHS 5.3 -> 6.4 us), and a run makes thousands of them.
#   UAV, PLATFORM: (K, 2) int64 pair indices i < j of each body kind;
#   UAV_GAIN, PLATFORM_GAIN: (K, 2) float64 (zeta_ij, zeta_ji) and (psi_ij, psi_ji);
#   ZETA_T, PSI_T: zeta^T and psi^T for the all-pairs loop (no cut), else (1, 1) placeholders;
#   CROSS: (K, 2) int64 ordered (UAV i, platform j != i) pairs of the avoid_other_platforms
#   terms Gp_i kappa_ij / Mpv_ij (all n (n - 1), or those within the cut's list; (0, 2) with
#   the option off, the paper, so that those loops do nothing); CROSS_GAIN: (K,) kappa_ij.
UAV, UAV_GAIN, PLATFORM, PLATFORM_GAIN, ZETA_T, PSI_T, CROSS, CROSS_GAIN = range(8)


def pair_list(uav, uav_gain, platform, platform_gain, zeta_t, psi_t, cross, cross_gain) -> tuple:
    """A pair list (the slots above) as the plain tuple the kernels take."""
    return (uav, uav_gain, platform, platform_gain, zeta_t, psi_t, cross, cross_gain)
