"""Compiled path of :func:`uavland.metrics.evaluate_trajectory` (one numba loop over samples)."""

from __future__ import annotations

import numpy as np

from uavland.metrics import (  # also the column order of kernels' gaps
    CLEARANCE_KINDS,
    TrajectoryDiagnostics,
)
from uavland.model.kernels import BREAKDOWN_KEYS, Kernels

__all__ = ["compiled_diagnostics"]


def compiled_diagnostics(y: np.ndarray, model: Kernels):
    """:class:`uavland.metrics.TrajectoryDiagnostics` for states y (T, 12 n).

    Same quantities and conventions as the numpy loop: kinds with nothing to measure
    (q = 0; n = 1 for the pair kinds) are NaN. With an interaction radius, L and its rate are
    those of the cut L, and the pair gaps cover the pairs within the radius (NaN if none).
    """
    y = np.ascontiguousarray(np.atleast_2d(y), dtype=float)
    parts, rate, diss, gaps = model.diagnostics(y)
    gaps = np.where(np.isfinite(gaps), gaps, np.nan)
    breakdown = {key: parts[:, k].copy() for k, key in enumerate(BREAKDOWN_KEYS)}
    clearance = {kind: gaps[:, k].copy() for k, kind in enumerate(CLEARANCE_KINDS)}
    return TrajectoryDiagnostics(parts.sum(axis=1), rate, diss, breakdown, clearance)
