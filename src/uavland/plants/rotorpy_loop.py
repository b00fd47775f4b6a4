"""RotorPy itself flying the sampled loop's quadrotors (``plant.uav.dynamics: rotorpy``).

The compiled loop flies each UAV's control interval with
:func:`uavland.plants.quadrotor.fly_interval`; with ``dynamics: rotorpy`` it hands the interval
to :func:`fly_fleet_interval` instead (a ``numba.objmode`` block in
:mod:`uavland.solvers.plant_loop`), which flies it with RotorPy 3.0.0's own ``Multirotor`` and
``SE3Control`` (:func:`uavland.plants.quadrotor.fly_interval_rotorpy_into`: the same limits,
inner steps, wind samples, report and status). Everything else of the loop (the law, contacts,
touchdown, the report) is unchanged.

A *fleet* is one vehicle and controller pair per UAV, made once per run by :func:`attach_fleet`
and found by the number it writes into the low-level controller vector's ``C_ROTORPY`` slot; it
lives as long as that vector (a finalizer drops it). This module loads numba and RotorPy only
when a fleet is made (:func:`rotorpy_missing` is what scenario validation calls).
"""

from __future__ import annotations

import functools
import itertools
import weakref

import numpy as np

__all__ = ["INSTALL_HINT", "rotorpy_missing", "attach_fleet", "fleet", "fly_fleet_interval"]

INSTALL_HINT = 'needs RotorPy: pip install "uavland[quadrotor]"'

_FLEETS: dict[int, list] = {}
_NUMBERS = itertools.count(1)


@functools.cache
def rotorpy_missing() -> str | None:
    """None where RotorPy's ``Multirotor`` and ``SE3Control`` import, else why not (one line)."""
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control  # noqa: F401
        from rotorpy.vehicles.multirotor import Multirotor  # noqa: F401
    except ImportError as exc:
        return f"{INSTALL_HINT} ({exc})"
    return None


def attach_fleet(
    control: np.ndarray,
    quad_params: dict,
    settings,
    n: int,
    integrator_kwargs: dict | None = None,
) -> int:
    """Make n RotorPy vehicle and controller pairs (:func:`rotorpy_pair` of ``quad_params``
    with its motor noise off, as the compiled plant has none; ``integrator_kwargs`` for
    ``Multirotor``'s solve_ivp, None: RotorPy's RK45; ``settings`` a
    :class:`~uavland.plants.quadrotor.LowLevelSettings`) and write their fleet's number into
    ``control`` (NC,), the packed low-level controller the loop flies with. Returns it."""
    from uavland.plants.quadrotor import C_ROTORPY, rotorpy_pair

    params = dict(quad_params, motor_noise_std=0.0)
    pairs = [rotorpy_pair(params, settings, integrator_kwargs=integrator_kwargs) for _ in range(n)]
    number = next(_NUMBERS)
    _FLEETS[number] = pairs
    control[C_ROTORPY] = number
    weakref.finalize(control, _FLEETS.pop, number, None)
    return number


def fleet(number: float) -> list:
    """The (vehicle, controller) pairs of fleet ``number``, one per UAV."""
    try:
        return _FLEETS[int(number)]
    except KeyError:
        raise RuntimeError(f"no RotorPy fleet {number:g} (its controller vector is gone)") from None


def fly_fleet_interval(number, i, s, a_cmd, tau, wind, c, out, report) -> int:
    """UAV i of fleet ``number`` flies one control interval, yaw set-point 0, as
    :func:`uavland.plants.quadrotor.fly_interval` (the same arrays in and out, the same status).
    """
    from uavland.plants.quadrotor import fly_interval_rotorpy_into

    vehicle, controller = fleet(number)[int(i)]
    return fly_interval_rotorpy_into(vehicle, controller, s, a_cmd, 0.0, tau, wind, c, out, report)
