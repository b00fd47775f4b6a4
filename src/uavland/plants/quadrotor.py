"""A compiled 6-DoF quadrotor equal to RotorPy's ``Multirotor``, and its low-level controller.

The plant is RotorPy 3.0.0's ``rotorpy.vehicles.multirotor.Multirotor`` (``_s_dot_fn``,
``compute_body_wrench``, ``step``) written as numba kernels (in ``quadrotor_dynamics``); the
low-level controller (in ``quadrotor_control``) turns a commanded translational acceleration into
rotor speeds by differential flatness (the thrust along ``a_cmd + g e_z``), RotorPy
``SE3Control``'s attitude law and its rotor allocation (``TM_to_f``). This module re-exports both
and holds the Python side: parameters, settings, the report, state helpers and the same interval
flown by RotorPy. docs/practice.md, "Closed loop on vehicle dynamics", gives the equations.

State vector ``s`` (:data:`NS` = 20 float64), RotorPy's ``Multirotor._pack_state`` layout::

    s[0:3]   x      position, world frame, m
    s[3:6]   v      velocity, world frame, m/s
    s[6:10]  q      attitude quaternion body -> world, [i, j, k, w] (scalar last, as RotorPy)
    s[10:13] w      body rates, body frame, rad/s
    s[13:16] wind   wind velocity, world frame, m/s (held: its derivative is zero, as RotorPy)
    s[16:20] rotor  rotor speeds, rad/s

:func:`pack_state` and :func:`unpack_state` convert it from/to named arrays. Kernels take the
vehicle as a packed parameter vector (``QuadrotorParams.pack()``, (:data:`NP`,) float64) and the
low-level controller as another (``LowLevelSettings.pack(params)``, (:data:`NC`,) float64); the
``P_*`` and ``C_*`` constants name their slots. Only four-rotor vehicles (RotorPy's own
``_pack_state`` and ``TM_to_f`` assume four).

Kernels for the engine (numba ``njit``, ``nogil``, callable from other numba kernels; arrays
float64 and C-contiguous; an output array may be the input state itself):

* :func:`fly_interval` one control interval with ``a_cmd`` held: the inner attitude loop at a
  fixed rate, RK4 dynamics, a report, a :data:`STATUS_OK` / :data:`STATUS_NONFINITE` /
  :data:`STATUS_FLIPPED` code.
* :func:`translational_state` position, velocity and acceleration now, for contacts.
* :func:`state_derivative`, :func:`step` the plant alone (RotorPy's ``_s_dot_fn`` and
  ``Multirotor.step`` with its clipping and renormalisation, RK4 in place of RK45).
* :func:`thrust_vector`, :func:`attitude_control`, :func:`allocate_rotors`,
  :func:`rotor_command` the low-level controller's three stages and their composition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavland.plants.quadrotor_control import (
    C_FLOOR,
    C_INNER_RATE,
    C_KD_ATT,
    C_KP_ATT,
    C_MAX_STEP,
    C_ROTORPY,
    C_TAN_MAX_TILT,
    C_THRUST_MAX,
    LIMIT_FLOOR,
    LIMIT_ROTOR,
    LIMIT_THRUST_MAX,
    LIMIT_TILT,
    NC,
    NREP,
    R_A_DES,
    R_INNER_STEPS,
    R_MAX_CMD,
    R_MAX_TILT,
    R_MIN_CMD,
    R_PEAK_RATE,
    R_PEAK_ROTOR,
    R_PEAK_SPEED,
    R_T_FLOOR,
    R_T_ROTOR,
    R_T_THRUST_MAX,
    R_T_TILT,
    R_THRUST,
    R_TIME,
    STATUS_FLIPPED,
    STATUS_NAMES,
    STATUS_NONFINITE,
    STATUS_OK,
    allocate_rotors,
    attitude_control,
    fly_interval,
    rotor_command,
    thrust_vector,
)
from uavland.plants.quadrotor_dynamics import (
    GRAVITY,
    NP,
    NS,
    NUM_ROTORS,
    P_AERO,
    P_CD,
    P_G,
    P_INERTIA,
    P_INV_INERTIA,
    P_K_D,
    P_K_ETA,
    P_K_FLAP,
    P_K_H,
    P_K_M,
    P_K_Z,
    P_MASS,
    P_ROTOR_DIR,
    P_ROTOR_POS,
    P_TAU_M,
    P_TM_TO_F,
    P_W_MAX,
    P_W_MIN,
    S_Q,
    S_ROTOR,
    S_V,
    S_W,
    S_WIND,
    S_X,
    state_derivative,
    step,
    tilt_angle,
    translational_state,
)
from uavland.plants.quadrotor_params import force_to_wrench

__all__ = [
    "QuadrotorParams",
    "LowLevelSettings",
    "IntervalReport",
    "pack_state",
    "unpack_state",
    "hover_state",
    "rotorpy_pair",
    "fly_interval_rotorpy",
    "fly_interval_rotorpy_into",
    "GRAVITY",
    "NUM_ROTORS",
    "S_X",
    "S_V",
    "S_Q",
    "S_W",
    "S_WIND",
    "S_ROTOR",
    "NS",
    "P_MASS",
    "P_G",
    "P_INERTIA",
    "P_INV_INERTIA",
    "P_CD",
    "P_ROTOR_POS",
    "P_ROTOR_DIR",
    "P_K_ETA",
    "P_K_M",
    "P_K_D",
    "P_K_Z",
    "P_K_H",
    "P_K_FLAP",
    "P_TAU_M",
    "P_W_MIN",
    "P_W_MAX",
    "P_AERO",
    "P_TM_TO_F",
    "NP",
    "state_derivative",
    "step",
    "tilt_angle",
    "translational_state",
    "C_KP_ATT",
    "C_KD_ATT",
    "C_TAN_MAX_TILT",
    "C_FLOOR",
    "C_THRUST_MAX",
    "C_INNER_RATE",
    "C_MAX_STEP",
    "C_ROTORPY",
    "NC",
    "LIMIT_FLOOR",
    "LIMIT_TILT",
    "LIMIT_THRUST_MAX",
    "LIMIT_ROTOR",
    "STATUS_OK",
    "STATUS_NONFINITE",
    "STATUS_FLIPPED",
    "STATUS_NAMES",
    "R_TIME",
    "R_MAX_TILT",
    "R_T_FLOOR",
    "R_T_TILT",
    "R_T_THRUST_MAX",
    "R_T_ROTOR",
    "R_PEAK_ROTOR",
    "R_MAX_CMD",
    "R_PEAK_SPEED",
    "R_PEAK_RATE",
    "R_A_DES",
    "R_THRUST",
    "R_INNER_STEPS",
    "R_MIN_CMD",
    "NREP",
    "thrust_vector",
    "attitude_control",
    "allocate_rotors",
    "rotor_command",
    "fly_interval",
]


@dataclass(frozen=True, eq=False)
class QuadrotorParams:
    """A RotorPy ``quad_params`` set as the plant reads it (SI units, body frame).

    ``inertia`` (3, 3) kg m^2; ``drag`` (3,) c_Dx, c_Dy, c_Dz, N/(m/s)^2; ``rotor_pos`` (4, 3) m;
    ``rotor_dir`` (4,) +-1; ``tm_to_f`` (4, 4): [thrust, moment x, y, z] -> rotor forces, the
    inverse of RotorPy's ``f_to_TM``. ``aero`` is RotorPy's ``Multirotor(aero=...)``.
    Build with :meth:`from_quad_params`.
    """

    name: str
    mass: float
    inertia: np.ndarray
    inv_inertia: np.ndarray
    drag: np.ndarray
    rotor_pos: np.ndarray
    rotor_dir: np.ndarray
    k_eta: float
    k_m: float
    k_d: float
    k_z: float
    k_h: float
    k_flap: float
    tau_m: float
    rotor_speed_min: float
    rotor_speed_max: float
    tm_to_f: np.ndarray
    kp_att: float
    kd_att: float
    aero: bool = True
    g: float = GRAVITY

    @classmethod
    def from_quad_params(
        cls, quad_params: dict, *, aero: bool = True, name: str = ""
    ) -> QuadrotorParams:
        """From a RotorPy-style dict; defaults as ``Multirotor.__init__`` (c_D*, k_d, k_z, k_h,
        k_flap 0) and ``SE3Control`` (kp_att 310, kd_att 57). ValueError on a missing key or a
        vehicle that is not four-rotor."""
        qp = quad_params
        try:
            n = int(qp["num_rotors"])
            if n != NUM_ROTORS or len(qp["rotor_pos"]) != n or np.size(qp["rotor_directions"]) != n:
                raise ValueError(f"only {NUM_ROTORS}-rotor vehicles are supported (got {n})")
            inertia = np.array(
                [
                    [qp["Ixx"], qp["Ixy"], qp["Ixz"]],
                    [qp["Ixy"], qp["Iyy"], qp["Iyz"]],
                    [qp["Ixz"], qp["Iyz"], qp["Izz"]],
                ],
                dtype=float,
            )
            rotor_pos = np.array([np.asarray(r, dtype=float) for r in qp["rotor_pos"].values()])
            rotor_dir = np.asarray(qp["rotor_directions"], dtype=float).reshape(n)
            k_eta, k_m = float(qp["k_eta"]), float(qp["k_m"])
            f_to_tm = force_to_wrench(rotor_pos, rotor_dir, k_eta, k_m)
            fields = dict(
                mass=float(qp["mass"]),
                tau_m=float(qp["tau_m"]),
                rotor_speed_min=float(qp["rotor_speed_min"]),
                rotor_speed_max=float(qp["rotor_speed_max"]),
            )
        except KeyError as exc:
            raise ValueError(f"quad_params: missing {exc.args[0]!r}") from None
        for key, value in (("k_eta", k_eta), *fields.items()):
            if key != "rotor_speed_min" and not value > 0:
                raise ValueError(f"quad_params: {key} must be positive, got {value}")
        if not 0 <= fields["rotor_speed_min"] < fields["rotor_speed_max"]:
            raise ValueError("quad_params: need 0 <= rotor_speed_min < rotor_speed_max")
        arrays = dict(
            inertia=inertia,
            inv_inertia=np.linalg.inv(inertia),
            drag=np.array([qp.get("c_Dx", 0.0), qp.get("c_Dy", 0.0), qp.get("c_Dz", 0.0)], float),
            rotor_pos=rotor_pos,
            rotor_dir=rotor_dir,
            tm_to_f=np.linalg.inv(f_to_tm),
        )
        for a in arrays.values():
            a.setflags(write=False)
        return cls(
            name=name,
            k_eta=k_eta,
            k_m=k_m,
            k_d=float(qp.get("k_d", 0.0)),
            k_z=float(qp.get("k_z", 0.0)),
            k_h=float(qp.get("k_h", 0.0)),
            k_flap=float(qp.get("k_flap", 0.0)),
            kp_att=float(qp.get("kp_att", 310.0)),
            kd_att=float(qp.get("kd_att", 57.0)),
            aero=bool(aero),
            **fields,
            **arrays,
        )

    @classmethod
    def shipped(cls, name: str, *, aero: bool = True) -> QuadrotorParams:
        """A shipped set by its uavland name (``crazyflie``, ``hummingbird``, ...)."""
        from uavland.plants.quadrotor_params import quad_params

        return cls.from_quad_params(quad_params(name), aero=aero, name=name)

    @property
    def max_thrust(self) -> float:
        """N, all rotors at rotor_speed_max."""
        return NUM_ROTORS * self.k_eta * self.rotor_speed_max**2

    @property
    def min_thrust(self) -> float:
        """N, all rotors at rotor_speed_min."""
        return NUM_ROTORS * self.k_eta * self.rotor_speed_min**2

    @property
    def hover_rotor_speed(self) -> float:
        """rad/s, the rotor speed whose thrust equals the weight (still air)."""
        return math.sqrt(self.mass * self.g / (NUM_ROTORS * self.k_eta))

    def pack(self) -> np.ndarray:
        """(NP,) float64, the kernels' parameter vector (slots ``P_*``)."""
        p = np.zeros(NP)
        p[P_MASS] = self.mass
        p[P_G] = self.g
        p[P_INERTIA : P_INERTIA + 9] = self.inertia.ravel()
        p[P_INV_INERTIA : P_INV_INERTIA + 9] = self.inv_inertia.ravel()
        p[P_CD : P_CD + 3] = self.drag
        p[P_ROTOR_POS : P_ROTOR_POS + 12] = self.rotor_pos.ravel()
        p[P_ROTOR_DIR : P_ROTOR_DIR + 4] = self.rotor_dir
        p[P_K_ETA] = self.k_eta
        p[P_K_M] = self.k_m
        p[P_K_D] = self.k_d
        p[P_K_Z] = self.k_z
        p[P_K_H] = self.k_h
        p[P_K_FLAP] = self.k_flap
        p[P_TAU_M] = self.tau_m
        p[P_W_MIN] = self.rotor_speed_min
        p[P_W_MAX] = self.rotor_speed_max
        p[P_AERO] = 1.0 if self.aero else 0.0
        p[P_TM_TO_F : P_TM_TO_F + 16] = self.tm_to_f.ravel()
        return p


@dataclass(frozen=True)
class LowLevelSettings:
    """The low-level controller between the law's acceleration command and the rotors.

    ``max_tilt`` rad, in (0, pi/2): the thrust direction's largest angle from the vertical.
    ``floor_fraction``: the least vertical thrust commanded, as a fraction of the weight (kept
    above zero so that the attitude stays controlled and the thrust direction defined; never
    below the thrust at rotor_speed_min). ``inner_rate`` Hz: the attitude loop inside
    :func:`fly_interval`. ``max_step`` s: the largest RK4 step (None: a fifth of the motor time
    constant ``tau_m``, see docs/practice.md, "Closed loop on vehicle dynamics"). ``kp_att``
    1/s^2, ``kd_att`` 1/s: None takes the vehicle's (SE3Control's defaults).
    """

    max_tilt: float = math.radians(45.0)
    floor_fraction: float = 0.1
    inner_rate: float = 500.0
    max_step: float | None = None
    kp_att: float | None = None
    kd_att: float | None = None

    def __post_init__(self):
        if not 0.0 < self.max_tilt < 0.5 * math.pi:
            raise ValueError(f"max_tilt must be in (0, pi/2) rad, got {self.max_tilt}")
        if not 0.0 < self.floor_fraction < 1.0:
            raise ValueError(f"floor_fraction must be in (0, 1), got {self.floor_fraction}")
        if not self.inner_rate > 0:
            raise ValueError(f"inner_rate must be positive, got {self.inner_rate}")
        if self.max_step is not None and not self.max_step > 0:
            raise ValueError(f"max_step must be positive, got {self.max_step}")

    def pack(self, params: QuadrotorParams) -> np.ndarray:
        """(NC,) float64, the kernels' controller vector (slots ``C_*``) for ``params``."""
        c = np.zeros(NC)
        c[C_KP_ATT] = params.kp_att if self.kp_att is None else self.kp_att
        c[C_KD_ATT] = params.kd_att if self.kd_att is None else self.kd_att
        c[C_TAN_MAX_TILT] = math.tan(self.max_tilt)
        c[C_FLOOR] = max(self.floor_fraction * params.g, params.min_thrust / params.mass)
        c[C_THRUST_MAX] = params.max_thrust / params.mass
        c[C_INNER_RATE] = self.inner_rate
        c[C_MAX_STEP] = params.tau_m / 5.0 if self.max_step is None else self.max_step
        return c


@dataclass(frozen=True)
class IntervalReport:
    """:func:`fly_interval`'s report, read from its (NREP,) array: times in s, angles in rad,
    rotor speeds in rad/s, ``a_des`` (3,) m/s^2 the acceleration commanded after the limits,
    ``thrust`` N."""

    status: int
    time: float
    max_tilt: float
    t_floor: float
    t_tilt: float
    t_thrust_max: float
    t_rotor: float
    peak_rotor_speed: float
    max_rotor_cmd: float
    min_rotor_cmd: float
    peak_speed: float
    peak_body_rate: float
    a_des: np.ndarray
    thrust: float
    inner_steps: int

    @classmethod
    def from_array(cls, status: int, report: np.ndarray) -> IntervalReport:
        r = report
        return cls(
            status=int(status),
            time=float(r[R_TIME]),
            max_tilt=float(r[R_MAX_TILT]),
            t_floor=float(r[R_T_FLOOR]),
            t_tilt=float(r[R_T_TILT]),
            t_thrust_max=float(r[R_T_THRUST_MAX]),
            t_rotor=float(r[R_T_ROTOR]),
            peak_rotor_speed=float(r[R_PEAK_ROTOR]),
            max_rotor_cmd=float(r[R_MAX_CMD]),
            min_rotor_cmd=float(r[R_MIN_CMD]),
            peak_speed=float(r[R_PEAK_SPEED]),
            peak_body_rate=float(r[R_PEAK_RATE]),
            a_des=np.array(r[R_A_DES : R_A_DES + 3]),
            thrust=float(r[R_THRUST]),
            inner_steps=int(r[R_INNER_STEPS]),
        )

    @property
    def status_name(self) -> str:
        return STATUS_NAMES[self.status]


def pack_state(x, v, q=(0.0, 0.0, 0.0, 1.0), w=(0.0, 0.0, 0.0), rotor_speeds=None, wind=None):
    """(NS,) float64 state from position x (3,) m, velocity v (3,) m/s, quaternion q (4,)
    [i, j, k, w], body rates w (3,) rad/s, rotor_speeds (4,) rad/s (None: zeros), wind (3,) m/s
    (None: still air). Also takes RotorPy's state dict: ``pack_state(**state)`` with its keys."""
    s = np.zeros(NS)
    s[S_X : S_X + 3] = x
    s[S_V : S_V + 3] = v
    s[S_Q : S_Q + 4] = q
    s[S_W : S_W + 3] = w
    if wind is not None:
        s[S_WIND : S_WIND + 3] = wind
    if rotor_speeds is not None:
        s[S_ROTOR:NS] = rotor_speeds
    return s


def unpack_state(s: np.ndarray) -> dict:
    """RotorPy's state dict (keys x, v, q, w, wind, rotor_speeds; copies) of state ``s`` (NS,)."""
    s = np.asarray(s, dtype=float)
    return {
        "x": s[S_X : S_X + 3].copy(),
        "v": s[S_V : S_V + 3].copy(),
        "q": s[S_Q : S_Q + 4].copy(),
        "w": s[S_W : S_W + 3].copy(),
        "wind": s[S_WIND : S_WIND + 3].copy(),
        "rotor_speeds": s[S_ROTOR:NS].copy(),
    }


def hover_state(params: QuadrotorParams, x, v=(0.0, 0.0, 0.0), yaw: float = 0.0) -> np.ndarray:
    """(NS,) float64: level at yaw (rad), at rest in its body rates, rotors at hover speed."""
    q = (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
    return pack_state(x, v, q, rotor_speeds=np.full(NUM_ROTORS, params.hover_rotor_speed))


# ----------------------------------------------------------------------------------------------
# The same interval flown by RotorPy itself (the reference path; needs RotorPy)


def rotorpy_pair(
    quad_params: dict,
    settings: LowLevelSettings | None = None,
    *,
    aero=True,
    integrator_kwargs: dict | None = None,
):
    """RotorPy's ``Multirotor`` (``aero``; ``integrator_kwargs`` for its solve_ivp, None: its
    RK45 default) and ``SE3Control`` for ``quad_params``, the controller's attitude gains set as
    ``settings`` (None: defaults) sets them. Returns (vehicle, controller)."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.multirotor import Multirotor

    params = QuadrotorParams.from_quad_params(quad_params, aero=aero)
    c = (settings or LowLevelSettings()).pack(params)
    vehicle = Multirotor(quad_params, aero=aero, integrator_kwargs=integrator_kwargs)
    controller = SE3Control(quad_params)
    controller.kp_att = float(c[C_KP_ATT])
    controller.kd_att = float(c[C_KD_ATT])
    return vehicle, controller


def fly_interval_rotorpy(
    vehicle, controller, state: dict, a_cmd, yaw: float, tau: float, wind, c: np.ndarray
) -> dict:
    """:func:`fly_interval` with RotorPy doing the work, on RotorPy's state dicts:
    :func:`fly_interval_rotorpy_into` from ``state`` (RotorPy's state dict), its end state
    returned as one. ``vehicle``, ``controller`` from :func:`rotorpy_pair`; ``wind`` (k, 3) m/s
    as in :func:`fly_interval`; ``c`` from ``LowLevelSettings.pack``."""
    out, report = np.empty(NS), np.empty(NREP)
    s = pack_state(**state)
    fly_interval_rotorpy_into(vehicle, controller, s, a_cmd, yaw, tau, wind, c, out, report)
    return unpack_state(out)


def fly_interval_rotorpy_into(
    vehicle, controller, s, a_cmd, yaw: float, tau: float, wind, c, out, report
) -> int:
    """:func:`fly_interval`'s contract (the same arguments but the vehicle and controller, the
    same ``out``, ``report`` and status) with RotorPy doing the work: at each inner step the
    limits of :func:`thrust_vector` (``c`` from ``LowLevelSettings.pack``), then
    ``SE3Control.update`` with flat outputs x = state x, x_dot = state v, x_ddot = the limited
    command (so its position and velocity terms vanish), then ``Multirotor.step`` over the inner
    step. The report's rotor limits are read from SE3Control's ``cmd_motor_speeds`` against the
    limits ``Multirotor.step`` clips them to, the thrust from its ``cmd_thrust``."""
    report[:] = 0.0
    out[:] = s
    if not np.all(np.isfinite(s)):
        return STATUS_NONFINITE
    if not tau > 0.0:
        return STATUS_OK
    n = max(1, int(round(tau * c[C_INNER_RATE])))
    h = tau / n
    wind = np.asarray(wind, dtype=float).reshape(-1, 3)
    f = np.empty(3)
    flags = thrust_vector(np.asarray(a_cmd, dtype=float), c, f)  # a_cmd is held, so are these
    x_ddot = f - np.array([0.0, 0.0, GRAVITY])
    report[R_MAX_TILT] = tilt_angle(s)
    if report[R_MAX_TILT] > 0.5 * math.pi:
        return STATUS_FLIPPED
    lo, hi = vehicle.rotor_speed_min, vehicle.rotor_speed_max
    work, status = np.array(s, dtype=float), STATUS_OK
    for i in range(n):
        state = unpack_state(work)
        state["wind"] = wind[(i * wind.shape[0]) // n].copy()
        flat = {"x": state["x"], "x_dot": state["v"], "x_ddot": x_ddot, "yaw": yaw, "yaw_dot": 0.0}
        control = controller.update(0.0, state, flat)
        raw = np.asarray(control["cmd_motor_speeds"], dtype=float)
        step_flags = flags | (LIMIT_ROTOR if np.any((raw < lo) | (raw > hi)) else 0)
        for bit, slot in _LIMIT_SLOTS:
            if step_flags & bit:
                report[slot] += h
        report[R_MAX_CMD] = raw.max() if i == 0 else max(report[R_MAX_CMD], raw.max())
        report[R_MIN_CMD] = raw.min() if i == 0 else min(report[R_MIN_CMD], raw.min())
        report[R_A_DES : R_A_DES + 3] = x_ddot
        report[R_THRUST] = float(control["cmd_thrust"])
        work = pack_state(**vehicle.step(state, control, h))
        report[R_INNER_STEPS] = i + 1
        if not np.all(np.isfinite(work)):
            status = STATUS_NONFINITE
            break
        out[:] = work
        report[R_TIME] = (i + 1) * h
        tilt = tilt_angle(work)
        report[R_MAX_TILT] = max(report[R_MAX_TILT], tilt)
        report[R_PEAK_ROTOR] = max(report[R_PEAK_ROTOR], work[S_ROTOR:NS].max())
        report[R_PEAK_SPEED] = max(report[R_PEAK_SPEED], np.abs(work[S_V : S_V + 3]).max())
        report[R_PEAK_RATE] = max(report[R_PEAK_RATE], np.abs(work[S_W : S_W + 3]).max())
        if tilt > 0.5 * math.pi:
            status = STATUS_FLIPPED
            break
    return status


# the limit bits of rotor_command and the report slot that times each
_LIMIT_SLOTS = (
    (LIMIT_FLOOR, R_T_FLOOR),
    (LIMIT_TILT, R_T_TILT),
    (LIMIT_THRUST_MAX, R_T_THRUST_MAX),
    (LIMIT_ROTOR, R_T_ROTOR),
)
