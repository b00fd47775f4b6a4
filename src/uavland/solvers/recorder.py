"""Sample storage shared by the back-ends (what :class:`~uavland.solvers.base.SaveAt` asks
for: every step, ``t_eval`` times, or at most ``max_points`` samples, decimated as the run
goes), plus Hermite dense output through stored samples."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["Recorder", "HermiteDense"]


class HermiteDense:
    """Piecewise Hermite interpolant through samples (t_k, y_k, y'_k[, y''_k]).

    Quintic when second derivatives are given (error O(h^6) per step), cubic otherwise.
    ``__call__(t)``: scalar t -> (m,), array t (k,) -> (m, k), like scipy's OdeSolution.
    """

    def __init__(self, t: np.ndarray, y: np.ndarray, yp: np.ndarray, ypp: np.ndarray | None):
        self.t = np.asarray(t, dtype=float)
        self.y, self.yp, self.ypp = y, yp, ypp

    def _one(self, tq: float) -> np.ndarray:
        t = self.t
        k = int(np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2))
        if t.size == 1:
            return self.y[0].copy()
        h = t[k + 1] - t[k]
        s = (tq - t[k]) / h
        y0, y1, d0, d1 = self.y[k], self.y[k + 1], self.yp[k], self.yp[k + 1]
        if self.ypp is None:
            h00 = (1 + 2 * s) * (1 - s) ** 2
            h10 = s * (1 - s) ** 2
            h01 = s * s * (3 - 2 * s)
            h11 = s * s * (s - 1)
            return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1
        s2, s3 = s * s, s * s * s
        s4, s5 = s3 * s, s3 * s2
        b0 = 1 - 10 * s3 + 15 * s4 - 6 * s5
        b1 = s - 6 * s3 + 8 * s4 - 3 * s5
        b2 = 0.5 * (s2 - 3 * s3 + 3 * s4 - s5)
        b3 = 10 * s3 - 15 * s4 + 6 * s5
        b4 = -4 * s3 + 7 * s4 - 3 * s5
        b5 = 0.5 * (s3 - 2 * s4 + s5)
        a0, a1 = self.ypp[k], self.ypp[k + 1]
        return b0 * y0 + b1 * h * d0 + b2 * h * h * a0 + b3 * y1 + b4 * h * d1 + b5 * h * h * a1

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        if t.ndim == 0:
            return self._one(float(t))
        return np.stack([self._one(float(tq)) for tq in t], axis=1)


class Recorder:
    """Collects the samples a run keeps (it keeps the arrays it is given: pass fresh ones).

    save: a :class:`~uavland.solvers.base.SaveAt`.
    t_eval None: every accepted step, thinned to at most ``max_points`` samples (when full,
    every second stored sample is dropped and the stride doubles, so the kept steps stay
    evenly spread over the step count; the first and the last state are always kept).
    t_eval given: exactly those times (from the solver's interpolation), plus the stop time
    if the run ends early.
    """

    def __init__(self, x0: np.ndarray, save):
        t_eval = save.t_eval
        self.t_eval = None if t_eval is None else np.asarray(t_eval, dtype=float)
        self.max_points = max_points = save.max_points
        self.stride = 1
        self.count = 0  # steps seen
        self.ts: list[float] = []
        self.ys: list[np.ndarray] = []
        self.every_step = self.t_eval is None and max_points is None
        self.m = np.size(x0)
        if self.t_eval is None or (self.t_eval.size and self.t_eval[0] <= 0.0):
            self.ts.append(0.0)
            self.ys.append(np.array(x0, dtype=float))
        if self.t_eval is not None:
            self.t_eval = self.t_eval[self.t_eval > 0.0]
        self._pending: tuple[float, np.ndarray] | None = None

    def step(
        self,
        t_old: float,
        t_new: float,
        y_new: np.ndarray,
        interpolate: Callable[[np.ndarray], np.ndarray],
        stopped: bool = False,
    ) -> None:
        """Record one accepted step (t_old, t_new]; interpolate(ts) -> (len(ts), m)."""
        if self.t_eval is not None:
            take = self.t_eval[(self.t_eval > t_old) & (self.t_eval <= t_new)]
            if take.size:
                self.ts.extend(take.tolist())
                self.ys.extend(np.atleast_2d(interpolate(take)))
            if stopped and (not self.ts or self.ts[-1] < t_new):
                self.ts.append(t_new)
                self.ys.append(np.asarray(y_new, dtype=float))
            return
        self.count += 1
        if self.max_points is None:
            self.ts.append(t_new)
            self.ys.append(np.asarray(y_new, dtype=float))
            return
        self._pending = (t_new, np.asarray(y_new, dtype=float))
        if self.count % self.stride == 0:
            self.ts.append(t_new)
            self.ys.append(self._pending[1])
            self._pending = None
            if len(self.ts) >= self.max_points:
                newest = (self.ts[-1], self.ys[-1])
                keep = list(range(0, len(self.ts), 2))
                self.ts = [self.ts[k] for k in keep]
                self.ys = [self.ys[k] for k in keep]
                self.stride *= 2
                if self.ts[-1] < newest[0]:  # dropped: kept until a later step replaces it
                    self._pending = newest

    def end(self, t: float, y: np.ndarray) -> None:
        """The run stopped early (a failure) at t with its last good state y: kept as the
        stop time's sample when ``t_eval`` is given (the other modes hold it already)."""
        if self.t_eval is not None and (not self.ts or self.ts[-1] < t):
            self.ts.append(float(t))
            self.ys.append(np.asarray(y, dtype=float))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(t (T,), y (T, m)) with the last state always included."""
        if self._pending is not None and (not self.ts or self.ts[-1] < self._pending[0]):
            self.ts.append(self._pending[0])
            self.ys.append(self._pending[1])
            self._pending = None
        return np.asarray(self.ts, dtype=float), np.asarray(self.ys, dtype=float).reshape(
            -1, self.m
        )
