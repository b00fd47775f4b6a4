"""Compiled path of :func:`uavland.metrics.evaluate_trajectory` (one numba loop over samples)."""

from __future__ import annotations

import numpy as np

from uavland.model.kernels import BREAKDOWN_KEYS, Kernels

__all__ = ["compiled_diagnostics"]

# metrics.CLEARANCE_KINDS, in the order of kernels._gaps_arg
_KINDS = (
    "uav_wall",
    "uav_obstacle",
    "uav_uav",
    "platform_wall",
    "platform_obstacle",
    "platform_platform",
)


def compiled_diagnostics(y: np.ndarray, model: Kernels):
    """:class:`uavland.metrics.TrajectoryDiagnostics` for states y (T, 12 n).

    Same quantities and conventions as the numpy loop: kinds with nothing to measure
    (q = 0; n = 1 for the pair kinds) are NaN. With an interaction radius, L and its rate are
    those of the cut L, and the pair gaps cover the pairs within the radius (NaN if none).
    """
    from uavland.metrics import TrajectoryDiagnostics

    y = np.ascontiguousarray(np.atleast_2d(y), dtype=float)
    parts, rate, diss, gaps = model.diagnostics(y)
    gaps = np.where(np.isfinite(gaps), gaps, np.nan)
    breakdown = {key: parts[:, k].copy() for k, key in enumerate(BREAKDOWN_KEYS)}
    clearance = {kind: gaps[:, k].copy() for k, kind in enumerate(_KINDS)}
    return TrajectoryDiagnostics(parts.sum(axis=1), rate, diss, breakdown, clearance)
