"""Dense output rebuilt from a solver's accepted steps."""

from __future__ import annotations

import numpy as np

__all__ = ["StepLagrange"]


class StepLagrange:
    """Dense output from the solver's accepted steps alone: on [t_k, t_k+1] the Lagrange
    polynomial through the ``degree + 1`` stored steps around it (k - 2 .. k + 3 for degree 5).

    A BDF method of order q represents its solution by the polynomial through its last q + 1
    steps, so this interpolant is accurate to the method's own local error while it needs no
    derivative data: the RHS of the stiff components is a difference of large terms, and a
    Hermite interpolant built on it amplifies their rounding by delta * h.
    ``__call__(t)``: scalar t -> (m,), array t (k,) -> (m, k), like scipy's OdeSolution.
    """

    def __init__(self, t: np.ndarray, y: np.ndarray, degree: int = 5):
        self.t = np.asarray(t, dtype=float)
        self.y = y
        self.degree = min(degree, self.t.size - 1)

    def _one(self, tq: float) -> np.ndarray:
        t = self.t
        if t.size == 1:
            return self.y[0].copy()
        k = int(np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2))
        lo = int(np.clip(k - (self.degree - 1) // 2, 0, t.size - 1 - self.degree))
        nodes = t[lo : lo + self.degree + 1]
        diff = tq - nodes
        exact = np.nonzero(diff == 0.0)[0]
        if exact.size:
            return self.y[lo + exact[0]].copy()
        w = np.array(
            [np.prod([(tq - nodes[m]) / (nodes[j] - nodes[m]) for m in range(nodes.size) if m != j])
             for j in range(nodes.size)]
        )  # fmt: skip
        return w @ self.y[lo : lo + nodes.size]

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        if t.ndim == 0:
            return self._one(float(t))
        return np.stack([self._one(float(tq)) for tq in t], axis=1)
