"""Control laws of eq. (15): acceleration = -(delta * velocity + f(positions)).

A law is one small class: subclass :class:`ControlLaw`, give it a ``name``, implement
``force`` (f for every body, shape (2 n, 3)) and, for speed, ``force_jacobian``; decorate it
with :func:`register_law` and ``simulate(..., law="name")`` finds it.

Three laws ship:

* ``"exact"`` (default): f = gradient of the potential part of L (eq. 14), cross terms from the
  other bodies' potentials included, so dL/dt = -sum(delta v^2) exactly.
* ``"paper"``: the component laws f_i1..f_i6 of section IV-B as printed. docs/model.md lists how
  they differ from the gradient and what that does to dL/dt.
* ``"relative"``: not in the paper. The UAV is damped on its velocity relative to its platform
  and fed the platform's acceleration, so it matches the platform's velocity instead of lagging
  it (docs/model.md, "The relative law"). Its Lyapunov function is
  L_rel = P + 1/2 |w|^2 + 1/2 |u - w|^2, with
  dL_rel/dt = -sum(delta_v w^2) - sum(delta_p (u - w)^2).

A law whose closed loop is not -(delta * velocity + f) overrides :meth:`ControlLaw.accelerations`
and :meth:`ControlLaw.acceleration_jacobian`; a law whose Lyapunov function is not L (eq. 14)
overrides :meth:`ControlLaw.lyapunov_breakdown`, :meth:`ControlLaw.lyapunov_rate` and
:meth:`ControlLaw.dissipation` (the default ones are those of L).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

import numpy as np

from uavland.model import potentials as pt
from uavland.model.params import Params
from uavland.model.planar import constrain_accelerations, constrain_rhs, law_refused
from uavland.model.state import unpack

__all__ = [
    "ControlLaw",
    "ExactGradientLaw",
    "PaperLaw",
    "RelativeLaw",
    "AccelerationJacobian",
    "LAWS",
    "register_law",
    "get_law",
    "closed_loop_rhs",
    "rhs_from_accelerations",
    "accelerations",
    "check_planar",
]

LAWS: dict[str, type[ControlLaw]] = {}


def register_law(cls: type[ControlLaw]) -> type[ControlLaw]:
    """Class decorator: make a law selectable by its ``name``."""
    LAWS[cls.name] = cls
    return cls


def get_law(law: str | ControlLaw) -> ControlLaw:
    """A law instance from its name (or the instance itself)."""
    if isinstance(law, ControlLaw):
        return law
    try:
        return LAWS[law]()
    except KeyError:
        raise ValueError(f"unknown law {law!r}; choose one of {sorted(LAWS)}") from None


class AccelerationJacobian(NamedTuple):
    """d sigma / d x of every body's acceleration sigma (2 n, 3), split by what it depends on.

    position: (2 n, 2 n, 3, 3) [body, body', axis, axis'] = d sigma_body,axis / d q_body',axis';
    velocity: (2 n, 2 n, 3, 3) the same for the velocities (1/s).
    """

    position: np.ndarray
    velocity: np.ndarray


def _velocities(x: np.ndarray) -> np.ndarray:
    """(2 n, 3) velocities of every body: UAV rows, then platform rows (m/s)."""
    s = unpack(x)
    return np.concatenate([s.uav_vel, s.platform_vel], axis=0)


class ControlLaw(ABC):
    """f(positions) of eq. (15); damping -delta * velocity is added by the closed loop.

    ``lyapunov_function`` names the function that ``Result.lyapunov`` holds for this law.
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    lyapunov_function: ClassVar[str] = "L (eq. 14)"

    def accelerations(self, x: np.ndarray, params: Params) -> np.ndarray:
        """sigma of every body, shape (2 n, 3), m/s^2: -(delta * velocity + f) (eq. 15)."""
        return -(params.delta * _velocities(x) + self.force(x, params))

    def acceleration_jacobian(self, x: np.ndarray, params: Params) -> AccelerationJacobian:
        """d sigma / d x: -df/dq for the positions, -diag(delta) for the velocities."""
        n = params.n
        velocity = np.zeros((2 * n, 2 * n, 3, 3))
        body = np.arange(2 * n)
        velocity[body, body] = -params.delta[:, :, None] * np.eye(3)
        return AccelerationJacobian(-self.force_jacobian(x, params), velocity)

    def lyapunov_breakdown(self, x: np.ndarray, params: Params) -> dict[str, float]:
        """This law's Lyapunov function split into ``BREAKDOWN_KEYS`` (default: L, eq. 14)."""
        return pt.lyapunov_breakdown(x, params)

    def lyapunov(self, x: np.ndarray, params: Params) -> float:
        """This law's Lyapunov function at x (12 n,) (default: L of eq. 14)."""
        return float(sum(self.lyapunov_breakdown(x, params).values()))

    def lyapunov_rate(self, x: np.ndarray, params: Params) -> float:
        """d/dt of :meth:`lyapunov` along this law's closed loop: its exact gradient . xdot."""
        vel = _velocities(x)
        return float(
            np.sum(pt.gradient(x, params) * vel) + np.sum(vel * self.accelerations(x, params))
        )

    def dissipation(self, x: np.ndarray, params: Params) -> float:
        """The rate the stability argument predicts: -sum(delta v^2) for L (eq. 14)."""
        return float(-np.sum(params.delta * _velocities(x) ** 2))

    @abstractmethod
    def force(self, x: np.ndarray, params: Params) -> np.ndarray:
        """f for every body, shape (2 n, 3): rows 0..n-1 UAVs, n..2n-1 platforms."""

    def force_jacobian(self, x: np.ndarray, params: Params) -> np.ndarray:
        """d f / d positions, shape (2 n, 2 n, 3, 3). Default: central differences.

        Override with an analytic form: a finite-difference Jacobian makes a stiff solver
        take many more steps.
        """
        s = unpack(x)
        n = params.n
        jac = np.zeros((2 * n, 2 * n, 3, 3))
        for body in range(2 * n):
            for axis in range(3):
                slot = s.uav_pos if body < n else s.platform_pos
                i = body % n
                h = 1e-6 * max(1.0, abs(slot[i, axis]))
                xp, xm = np.array(x, dtype=float), np.array(x, dtype=float)
                unpack(xp)[0 if body < n else 2][i, axis] += h
                unpack(xm)[0 if body < n else 2][i, axis] -= h
                jac[:, body, :, axis] = (self.force(xp, params) - self.force(xm, params)) / (2 * h)
        return jac


@register_law
class ExactGradientLaw(ControlLaw):
    """f = dL/d(position): the law for which the stability proof of section V holds."""

    name = "exact"
    description = "exact gradient of L (eq. 14), cross terms included; dL/dt = -sum(delta v^2)"

    def force(self, x, params):
        return pt.gradient(x, params)

    def force_jacobian(self, x, params):
        return pt.hessian(x, params)


@register_law
class PaperLaw(ControlLaw):
    """f_i1..f_i6 of section IV-B, as printed.

    Read term by term, the printed laws are the gradient of eq. (14) with three changes:
    1. a pair term zeta_ij / Mp_ij (psi_ij / Mv_ij) pushes only its owner i, with a factor 2,
       instead of pushing i with weight Gp_i and j with weight Gp_i (so UAV i feels
       2 Gp_i zeta / M^2 where the gradient has (Gp_i + Gp_j) zeta / M^2);
    2. in f_i6 the avoidance sum of UAV i multiplies (zp_i - zv_i), not the landing offset
       (zp_i - zv_i - rv_i - rp_i): an extra force -Ap_i (rv_i + rp_i) on platform z, where
       Ap_i = sum beta/Wp + sum alpha/Fp + sum zeta/Mp;
    3. f_i1..f_i5 otherwise agree with the gradient (f_i3 and f_i6 only regroup terms).
    """

    name = "paper"
    description = "the printed component laws f_i1..f_i6 of section IV-B, literally"

    @staticmethod
    def _owner_terms(fam: pt.TermFamily, aux: pt.Aux, params: Params):
        G, gb, gg, gh = pt.owner_g(fam, aux, params.n)
        gg_printed = gg.copy()
        if fam.owner == "uav":
            # f_i4..f_i6 weigh the UAV's avoidance sum by (xp - xv, yp - yv, zp - zv): the
            # platform-side gradient of Gp_i loses its z offset rv_i + rp_i (change 2).
            gg_printed[:, 1, 2] -= (params.platform_radius + params.uav_radius)[fam.pair]
        multiplicity = 2.0 if fam.h_bodies.shape[1] == 2 else 1.0  # change 1
        return G, gb, gg, gh, gg_printed, multiplicity

    def force(self, x, params):
        if params.attraction is not None:
            raise ValueError("attraction: the printed law (paper) has no attraction shaping")
        s = unpack(x)
        p, v = np.array(s.uav_pos, dtype=float), np.array(s.platform_pos, dtype=float)
        n = params.n
        aux = pt.auxiliary(p, v, params)
        f = pt.attraction_gradient(aux, n)
        for fam in pt.term_families(p, v, params):
            G, gb, _, _, gg_printed, m = self._owner_terms(fam, aux, params)
            w = fam.coef / fam.H
            np.add.at(f, gb.reshape(-1), (w[:, None, None] * gg_printed).reshape(-1, 3))
            np.add.at(f, fam.h_bodies[:, 0], (-m * w * G / fam.H)[:, None] * fam.h_grad[:, 0])
        return f

    def force_jacobian(self, x, params):
        s = unpack(x)
        p, v = np.array(s.uav_pos, dtype=float), np.array(s.platform_pos, dtype=float)
        n = params.n
        aux = pt.auxiliary(p, v, params)
        jac = pt.attraction_hessian(n)
        eye = np.eye(3)
        for fam in pt.term_families(p, v, params):
            G, gb, gg, gh, gg_printed, m = self._owner_terms(fam, aux, params)
            c, H, hb, hg, hh = fam.coef, fam.H, fam.h_bodies, fam.h_grad, fam.h_hess
            k = (slice(None), None, None, None, None)
            # d/dx of (c / H) * gg_printed, delivered to the owner G's bodies
            pt._scatter_blocks(jac, gb, gb, (c / H)[k] * gh[..., None, None] * eye)
            pt._scatter_blocks(
                jac, gb, hb, (-c / H**2)[k] * np.einsum("kai,kbj->kabij", gg_printed, hg)
            )
            # d/dx of -m c G dH_owner / H^2, delivered to the owner body only
            own = hb[:, :1]
            hg0 = hg[:, :1]
            pt._scatter_blocks(
                jac, own, gb, (-m * c / H**2)[k] * np.einsum("kai,kbj->kabij", hg0, gg)
            )
            curv = (-m * c * G / H**2)[k] * hh[:1, :, None, None] * eye
            outer = (2 * m * c * G / H**3)[k] * np.einsum("kai,kbj->kabij", hg0, hg)
            pt._scatter_blocks(jac, own, hb, curv + outer)
        return jac


@register_law
class RelativeLaw(ControlLaw):
    """Velocity matching: the UAV is damped relative to its platform (not in the paper).

    With P the potential part of L (eq. 14), g_p = dP/dp_i and g_v = dP/dv_i its exact
    gradient at UAV i and platform i, u, w their velocities::

        sigma_v = -(delta_v w + g_v + g_p)
        sigma_p = sigma_v - delta_p (u - w) - g_p

    so f_uav = 2 g_p + g_v, f_platform = g_p + g_v, and the UAV's damping is
    delta_p u + (delta_v - delta_p) w. Its Lyapunov function is
    L_rel = P + 1/2 |w|^2 + 1/2 |u - w|^2 with
    dL_rel/dt = -sum(delta_v w^2) - sum(delta_p (u - w)^2) (docs/model.md).
    """

    name = "relative"
    description = (
        "velocity matching: UAV damped relative to its platform; "
        "L_rel = P + |w|^2/2 + |u-w|^2/2, dL_rel/dt = -sum(delta_v w^2) - sum(delta_p (u-w)^2)"
    )
    lyapunov_function = "L_rel = P + 1/2 |w|^2 + 1/2 |u - w|^2"

    def force(self, x, params):
        g = pt.gradient(x, params)
        n = params.n
        gp, gv = g[:n], g[n:]
        return np.concatenate([2.0 * gp + gv, gp + gv], axis=0)

    def force_jacobian(self, x, params):
        h = pt.hessian(x, params)
        n = params.n
        hp, hv = h[:n], h[n:]
        return np.concatenate([2.0 * hp + hv, hp + hv], axis=0)

    def accelerations(self, x, params):
        s = unpack(x)
        n = params.n
        dp, dv = params.delta[:n], params.delta[n:]
        f = self.force(x, params)
        uav = -(dp * s.uav_vel + (dv - dp) * s.platform_vel + f[:n])
        platform = -(dv * s.platform_vel + f[n:])
        return np.concatenate([uav, platform], axis=0)

    def acceleration_jacobian(self, x, params):
        n = params.n
        dp, dv = params.delta[:n], params.delta[n:]
        velocity = np.zeros((2 * n, 2 * n, 3, 3))
        i = np.arange(n)
        eye = np.eye(3)
        velocity[i, i] = -dp[:, :, None] * eye
        velocity[i, n + i] = -(dv - dp)[:, :, None] * eye
        velocity[n + i, n + i] = -dv[:, :, None] * eye
        return AccelerationJacobian(-self.force_jacobian(x, params), velocity)

    def lyapunov_breakdown(self, x, params):
        # L's parts with the kinetic terms of L_rel: 1/2 |u - w|^2 in uav_attraction
        s = unpack(x)
        parts = pt.lyapunov_breakdown(x, params)
        rel = s.uav_vel - s.platform_vel
        parts["uav_attraction"] += 0.5 * float(np.sum(rel**2) - np.sum(s.uav_vel**2))
        return parts

    def lyapunov_rate(self, x, params):
        # dL_rel/dx . xdot: dL_rel/du = u - w, dL_rel/dw = w - (u - w)
        s = unpack(x)
        n = params.n
        g = pt.gradient(x, params)
        acc = self.accelerations(x, params)
        rel = s.uav_vel - s.platform_vel
        power = np.sum(g[:n] * s.uav_vel) + np.sum(g[n:] * s.platform_vel)
        return float(power + np.sum(rel * acc[:n]) + np.sum((s.platform_vel - rel) * acc[n:]))

    def dissipation(self, x, params):
        s = unpack(x)
        n = params.n
        dp, dv = params.delta[:n], params.delta[n:]
        rel = s.uav_vel - s.platform_vel
        return float(-np.sum(dv * s.platform_vel**2) - np.sum(dp * rel**2))


def check_planar(law: ControlLaw, params: Params) -> None:
    """ValueError if ``platform_motion: planar`` is on and ``law`` has its own closed loop (the
    relative law): the constraint masks -(delta v + f) only (:mod:`uavland.model.planar`)."""
    if params.planar and type(law).accelerations is not ControlLaw.accelerations:
        raise ValueError(law_refused(law.name))


def accelerations(x: np.ndarray, params: Params, law: ControlLaw) -> np.ndarray:
    """sigma of eq. (15) (or of the law's own closed loop) for every body, shape (2 n, 3);
    the platforms' z zero with ``platform_motion: planar`` (:mod:`uavland.model.planar`)."""
    check_planar(law, params)
    return constrain_accelerations(law.accelerations(x, params), params)


def closed_loop_rhs(x: np.ndarray, params: Params, law: ControlLaw) -> np.ndarray:
    """dx/dt of system (3) under the law, shape (12 n,)."""
    xdot = rhs_from_accelerations(x, accelerations(x, params, law))
    return constrain_rhs(xdot, params)


def rhs_from_accelerations(x: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """The closed-loop xdot (..., 12 n) at states x (..., 12 n) with commanded accelerations
    acc (..., 2 n, 3) (UAVs, then platforms): the velocities in the position rows, acc in the
    velocity rows; no planar hold (``planar.constrain_rhs``)."""
    s = unpack(x)
    n = s.uav_pos.shape[-2]
    xdot = np.empty_like(np.asarray(x, dtype=float))
    d = unpack(xdot)
    d.uav_pos[...] = s.uav_vel
    d.platform_pos[...] = s.platform_vel
    d.uav_vel[...] = acc[..., :n, :]
    d.platform_vel[...] = acc[..., n:, :]
    return xdot
