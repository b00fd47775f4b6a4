"""A RotorPy quadrotor (6-DoF rigid body, rotor dynamics, drag) flying one UAV's plan.

RotorPy pieces used: ``rotorpy.vehicles.multirotor.Multirotor`` (the vehicle; it clips the
commanded rotor speeds to [rotor_speed_min, rotor_speed_max] and integrates one control period
with scipy's RK45), ``rotorpy.controllers.quadrotor_control.SE3Control`` (the geometric
controller of Lee et al.; its motor commands are not clipped), a shipped parameter set, and the
exit checks of ``rotorpy.simulate`` (``safety_exit``: any velocity component above 20 m/s ->
OVER_SPEED, any body rate above 100 rad/s -> OVER_SPIN; ``time_exit``). The loop is
``rotorpy.simulate.simulate``'s own order of calls (wind, vehicle step, trajectory, controller),
without its IMU, motion-capture and estimator calls and its per-step dict history, which this
use does not read (``benchmarks/fly.py`` measures both).

RotorPy is optional (``pip install "uavland[quadrotor]"``); :func:`require_rotorpy` says so in
one line when it is missing.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np

from uavland.flight.plan import PlanTrajectory, SampledPlan
from uavland.plants.quadrotor_params import ROTORPY_MODULES
from uavland.scenario.vehicle_file import is_parameter_file, read_quad_params

__all__ = [
    "VEHICLES",
    "INSTALL_HINT",
    "RotorPyMissing",
    "require_rotorpy",
    "Vehicle",
    "load_vehicle",
    "FlightStatus",
    "UavFlight",
    "fly_uav",
]

INSTALL_HINT = 'uavland fly needs RotorPy: pip install "uavland[quadrotor]"'

# Name -> RotorPy module holding ``quad_params``; thrust-to-weight of each (4 k_eta w_max^2 / m g,
# computed from the shipped sets of rotorpy 3.0.0): 1.95, 3.61, 10.2, 2.04.
VEHICLES = ROTORPY_MODULES


class RotorPyMissing(ImportError):
    """RotorPy is not installed; ``str(err)`` is the one-line install hint."""


def require_rotorpy() -> str:
    """RotorPy's version; :class:`RotorPyMissing` with the install hint when it is absent."""
    try:
        import rotorpy  # noqa: F401
    except ImportError:
        raise RotorPyMissing(INSTALL_HINT) from None
    from importlib.metadata import version

    return version("rotorpy")


@dataclass(frozen=True)
class Vehicle:
    """A RotorPy parameter set (``quad_params``) and the name it was chosen by."""

    name: str
    params: dict

    @property
    def mass(self) -> float:
        """kg"""
        return float(self.params["mass"])

    @property
    def max_thrust(self) -> float:
        """All rotors at rotor_speed_max, N (k_eta w^2 per rotor)."""
        p = self.params
        return float(p["num_rotors"] * p["k_eta"] * p["rotor_speed_max"] ** 2)

    @property
    def thrust_to_weight(self) -> float:
        return self.max_thrust / (self.mass * 9.81)

    @property
    def hover_rotor_speed(self) -> float:
        """rad/s"""
        p = self.params
        return float(np.sqrt(self.mass * 9.81 / (p["num_rotors"] * p["k_eta"])))


def load_vehicle(spec: str) -> Vehicle:
    """A vehicle by name (:data:`VEHICLES`) or from a YAML/JSON file of RotorPy ``quad_params``.

    A file is read by :func:`uavland.scenario.vehicle_file.read_quad_params` (the reader of
    ``plant.uav.vehicle`` too): ``rotor_pos`` maps rotor names to [x, y, z] (m),
    ``rotor_directions`` is a list of +-1, every other key a number (or a list, for RotorPy's
    vectors such as ``rI``), as in ``rotorpy/vehicles/*_params.py``. ValueError (one line,
    naming the key or file) on anything else.
    """
    if spec in VEHICLES:
        require_rotorpy()
        params = dict(importlib.import_module(VEHICLES[spec]).quad_params)
        return Vehicle(spec, params)
    if not is_parameter_file(spec):
        raise ValueError(
            f"unknown vehicle {spec!r}: choose {', '.join(VEHICLES)} or a .yaml/.json file"
        )
    path = Path(spec)
    params = read_quad_params(path)
    require_rotorpy()
    return Vehicle(path.stem, params)


class FlightStatus(str, Enum):
    """How one vehicle did on its plan."""

    TRACKED = "tracked"  # to the end, error within tolerance, never at an actuator limit
    SATURATED = "saturated"  # to the end, error within tolerance, but at a limit some of the time
    LOST = "lost"  # to the end, but the error exceeded the tolerance
    FAILED = "failed"  # the simulator stopped it (RotorPy: OVER_SPEED, OVER_SPIN, NAN ...)

    @property
    def ok(self) -> bool:
        return self in (FlightStatus.TRACKED, FlightStatus.SATURATED)


@dataclass(frozen=True)
class UavFlight:
    """One quadrotor's flight of UAV ``uav``'s plan.

    Arrays (K samples, one per control period): ``t`` (K,) s; ``position``, ``plan_position``
    (K, 3) m; ``error`` (K,) m = |position - plan_position|; ``tilt`` (K,) rad, angle of the
    body z axis from the vertical; ``at_limit`` (K,) bool, a commanded rotor speed outside
    [rotor_speed_min, rotor_speed_max] (the vehicle clipped it).
    """

    uav: int
    status: FlightStatus
    exit_status: str  # RotorPy's ExitStatus name: TIMEOUT (flew to the end), OVER_SPEED, ...
    message: str
    t: np.ndarray
    position: np.ndarray
    plan_position: np.ndarray
    error: np.ndarray
    tilt: np.ndarray
    at_limit: np.ndarray
    tolerance: float
    wall_time_s: float
    plan_peak_accel: float = float("nan")  # m/s^2, largest |acceleration| the plan asks
    plan_peak_speed: float = float("nan")  # m/s, largest |velocity component| of the plan

    @property
    def rms_error(self) -> float:
        """m"""
        return float(np.sqrt(np.mean(self.error**2)))

    @property
    def max_error(self) -> float:
        """m"""
        return float(np.max(self.error))

    @property
    def limit_fraction(self) -> float:
        """Fraction of control periods with a rotor at its speed limit."""
        return float(np.mean(self.at_limit))

    @property
    def peak_tilt_deg(self) -> float:
        return float(np.degrees(np.max(self.tilt)))

    @property
    def breakdown_time(self) -> float | None:
        """First time the error exceeded the tolerance (s), or None."""
        over = np.flatnonzero(self.error > self.tolerance)
        return float(self.t[over[0]]) if over.size else None

    @property
    def recovery_time(self) -> float | None:
        """Time from which the error stayed within the tolerance to the end (s); None if it
        never exceeded it or never came back."""
        over = np.flatnonzero(self.error > self.tolerance)
        if not over.size or over[-1] + 1 >= self.t.size:
            return None
        return float(self.t[over[-1] + 1])

    @property
    def first_limit_time(self) -> float | None:
        """First time a rotor was at its speed limit (s), or None."""
        hit = np.flatnonzero(self.at_limit)
        return float(self.t[hit[0]]) if hit.size else None

    def summary(self) -> dict:
        """The numbers of flight.json (no arrays)."""
        k = np.flatnonzero(self.error > self.tolerance)
        where = None if not k.size else self.plan_position[k[0]].tolist()
        return {
            "uav": self.uav,
            "status": self.status.value,
            "rotorpy_exit_status": self.exit_status,
            "message": self.message,
            "t_flown": float(self.t[-1]),
            "rms_error_m": self.rms_error,
            "max_error_m": self.max_error,
            "final_error_m": float(self.error[-1]),
            "tolerance_m": self.tolerance,
            "breakdown_time_s": self.breakdown_time,
            "breakdown_plan_position_m": where,
            "back_within_tolerance_s": self.recovery_time,
            "rotor_limit_fraction": self.limit_fraction,
            "first_rotor_limit_time_s": self.first_limit_time,
            "peak_tilt_deg": self.peak_tilt_deg,
            "plan_peak_accel_g": self.plan_peak_accel / 9.81,
            "plan_peak_speed_component_m_s": self.plan_peak_speed,
            "wall_time_s": self.wall_time_s,
        }


def _tilt(q: np.ndarray) -> float:
    """Angle (rad) between the body z axis and the world z axis; q = [i, j, k, w]."""
    x, y = q[0], q[1]
    r22 = 1.0 - 2.0 * (x * x + y * y)  # R[2, 2] of a unit quaternion
    return float(np.arccos(np.clip(r22, -1.0, 1.0)))


def fly_uav(
    plan: SampledPlan,
    uav: int,
    vehicle: Vehicle,
    *,
    wind=None,
    tolerance: float = 1.0,
    aero: bool = True,
) -> UavFlight:
    """Fly UAV ``uav``'s plan with RotorPy's Multirotor + SE3Control, one step per ``plan.dt``.

    The quadrotor starts level at the plan's position and velocity at t = 0, rotors at hover
    speed. ``wind``: any object with ``update(t, position) -> (3,) m/s`` (RotorPy's winds,
    :class:`uavland.flight.GustWind`); None for still air. ``tolerance`` (m): the tracking error
    above which the flight counts as LOST (and the breakdown time is taken).
    """
    require_rotorpy()
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.simulate import ExitStatus, safety_exit
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import NoWind
    from rotorpy.world import World

    start = time.perf_counter()
    params = vehicle.params
    wind = NoWind() if wind is None else wind
    dt = plan.dt
    state = {
        "x": np.array(plan.uav_pos[0, uav], dtype=float),
        "v": np.array(plan.uav_vel[0, uav], dtype=float),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(params["num_rotors"], vehicle.hover_rotor_speed),
    }
    quad = Multirotor(params, initial_state=state, aero=aero)
    controller = SE3Control(params)
    trajectory = PlanTrajectory(plan, uav)
    world = World({})  # no blocks: uavland checks its own obstacles; RotorPy only its speeds
    w_min, w_max = params["rotor_speed_min"], params["rotor_speed_max"]

    K = plan.t.size
    pos = np.empty((K, 3))
    tilt = np.empty(K)
    at_limit = np.zeros(K, dtype=bool)
    state["wind"] = np.asarray(wind.update(0.0, state["x"]), dtype=float)
    flat = trajectory.update(0.0)
    control = controller.update(0.0, state, flat)
    k, t, exit_status = 0, 0.0, None
    while True:
        pos[k] = state["x"]
        tilt[k] = _tilt(state["q"])
        cmd = control["cmd_motor_speeds"]
        at_limit[k] = bool(np.any(cmd > w_max) or np.any(cmd < w_min))
        if not np.all(np.isfinite(cmd)):
            exit_status = ExitStatus.NAN_VALUE
        # rotorpy.simulate's safety check; reaching the plan's end is its TIMEOUT
        exit_status = exit_status or safety_exit(world, 0.0, state, flat, control)
        if exit_status or k + 1 >= K:
            exit_status = exit_status or ExitStatus.TIMEOUT
            break
        k += 1
        t = k * dt
        state["wind"] = np.asarray(wind.update(t, state["x"]), dtype=float)
        state = quad.step(state, control, dt)
        flat = trajectory.update(t)
        control = controller.update(t, state, flat)
    n = k + 1
    plan_pos = plan.uav_pos[:n, uav]
    error = np.linalg.norm(pos[:n] - plan_pos, axis=1)
    flown_to_end = exit_status is ExitStatus.TIMEOUT
    if not flown_to_end:
        status = FlightStatus.FAILED
        message = f"RotorPy stopped the flight at t = {t:.3f} s: {exit_status.name}"
    elif np.max(error) > tolerance:
        status = FlightStatus.LOST
        first = float(plan.t[np.flatnonzero(error > tolerance)[0]])
        message = (
            f"flew to t = {t:.1f} s but the error exceeded {tolerance:g} m from t = {first:.3f} s"
            f" (max {np.max(error):.3g} m)"
        )
    elif np.any(at_limit[:n]):
        status = FlightStatus.SATURATED
        message = (
            f"tracked within {tolerance:g} m (max {np.max(error):.3g} m), rotors at their limit"
            f" {100 * np.mean(at_limit[:n]):.2g}% of the time"
        )
    else:
        status = FlightStatus.TRACKED
        message = f"tracked within {tolerance:g} m (max {np.max(error):.3g} m)"
    return UavFlight(
        uav=uav,
        status=status,
        exit_status=exit_status.name,
        message=message,
        t=plan.t[:n].copy(),
        position=pos[:n].copy(),
        plan_position=plan_pos.copy(),
        error=error,
        tilt=tilt[:n].copy(),
        at_limit=at_limit[:n].copy(),
        tolerance=float(tolerance),
        wall_time_s=time.perf_counter() - start,
        plan_peak_accel=float(np.max(np.linalg.norm(plan.uav_acc[:, uav], axis=1))),
        plan_peak_speed=float(np.max(np.abs(plan.uav_vel[:, uav]))),
    )
