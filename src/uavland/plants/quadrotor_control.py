"""Numba kernels of the quadrotor's low-level controller and of one control interval
(:func:`fly_interval`): flatness thrust vector with limits, RotorPy ``SE3Control``'s attitude law
and rotor allocation. :mod:`uavland.plants.quadrotor` is the place to import from.
"""

from __future__ import annotations

import math

import numpy as np

from uavland.compiled.jit import jit
from uavland.plants.quadrotor_dynamics import (
    GRAVITY,
    NS,
    NUM_ROTORS,
    P_INERTIA,
    P_K_ETA,
    P_MASS,
    P_TM_TO_F,
    S_ROTOR,
    S_V,
    S_W,
    S_WIND,
    _clip_rotor_cmd,
    _copy,
    _post_step,
    _rk4,
    _rotation,
    tilt_angle,
)

__all__ = [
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
    "fly_interval_work",
    "interval_work",
]


# Packed low-level controller settings (LowLevelSettings.pack(params)).
C_KP_ATT = 0  # 1/s^2, SE3Control's kp_att
C_KD_ATT = 1  # 1/s, SE3Control's kd_att
C_TAN_MAX_TILT = 2  # tan(max_tilt)
C_FLOOR = 3  # m/s^2, least vertical specific thrust commanded
C_THRUST_MAX = 4  # m/s^2, most specific thrust (all rotors at rotor_speed_max) / mass
C_INNER_RATE = 5  # Hz, attitude loop rate inside fly_interval
C_MAX_STEP = 6  # s, largest RK4 step
C_ROTORPY = 7  # the run's RotorPy fleet flying the UAVs (uavland.plants.rotorpy_loop); 0: compiled
NC = 8

# Limit flags (bits of rotor_command's return value).
LIMIT_FLOOR = 1  # vertical command below the floor: a downward command the thrust cannot give
LIMIT_TILT = 2  # thrust direction beyond max_tilt: horizontal part shortened
LIMIT_THRUST_MAX = 4  # thrust beyond the rotors' maximum: horizontal part, then vertical, cut
LIMIT_ROTOR = 8  # a rotor command outside [rotor_speed_min, rotor_speed_max]: clipped

# fly_interval's status codes.
STATUS_OK = 0
STATUS_NONFINITE = 1  # a state component became inf/NaN; the state returned is the last finite one
STATUS_FLIPPED = 2  # the body z axis points below the horizon (tilt > 90 deg)
STATUS_NAMES = {STATUS_OK: "ok", STATUS_NONFINITE: "nonfinite", STATUS_FLIPPED: "flipped"}

# fly_interval's report slots (IntervalReport reads them).
R_TIME = 0  # s flown (tau unless a status stopped it)
R_MAX_TILT = 1  # rad, largest tilt at the inner steps' ends (and the start)
R_T_FLOOR = 2  # s with LIMIT_FLOOR
R_T_TILT = 3  # s with LIMIT_TILT
R_T_THRUST_MAX = 4  # s with LIMIT_THRUST_MAX
R_T_ROTOR = 5  # s with LIMIT_ROTOR
R_PEAK_ROTOR = 6  # rad/s, largest rotor speed
R_MAX_CMD = 7  # rad/s, largest rotor command before clipping
R_PEAK_SPEED = 8  # m/s, largest |v| component (RotorPy's safety_exit: over 20 is OVER_SPEED)
R_PEAK_RATE = 9  # rad/s, largest |w| component (RotorPy's safety_exit: over 100 is OVER_SPIN)
R_A_DES = 10  # (3,) m/s^2, the acceleration the last inner step commanded after the limits
R_THRUST = 13  # N, the collective thrust the last inner step commanded
R_INNER_STEPS = 14  # inner steps taken
R_MIN_CMD = 15  # rad/s, smallest rotor command before clipping (below zero: reverse thrust asked)
NREP = 16


@jit
def thrust_vector(a_cmd, c, f):
    """Specific thrust f (3,) m/s^2 (thrust / mass, world frame) for the commanded acceleration
    a_cmd (3,) m/s^2 by differential flatness, f = a_cmd + g e_z, then limited in this order:

    1. the vertical part at least the floor c[C_FLOOR] (LIMIT_FLOOR: a downward command near or
       beyond 1 g, which thrust cannot give);
    2. the tilt at most max_tilt: horizontal part shortened to f_z tan(max_tilt) (LIMIT_TILT);
    3. |f| at most c[C_THRUST_MAX]: horizontal part shortened first, then the vertical part
       (LIMIT_THRUST_MAX).

    Returns the LIMIT_* bits that acted."""
    g = GRAVITY
    fx, fy, fz = a_cmd[0], a_cmd[1], a_cmd[2] + g
    flags = 0
    if fz < c[C_FLOOR]:
        fz = c[C_FLOOR]
        flags |= LIMIT_FLOOR
    h = math.sqrt(fx * fx + fy * fy)
    h_max = fz * c[C_TAN_MAX_TILT]
    if h > h_max:
        fx *= h_max / h
        fy *= h_max / h
        h = h_max
        flags |= LIMIT_TILT
    t_max = c[C_THRUST_MAX]
    if fz * fz + h * h > t_max * t_max:
        flags |= LIMIT_THRUST_MAX
        if fz >= t_max:
            fz = t_max
            fx = 0.0
            fy = 0.0
        else:
            scale = math.sqrt(t_max * t_max - fz * fz) / h
            fx *= scale
            fy *= scale
    f[0] = fx
    f[1] = fy
    f[2] = fz
    return flags


@jit
def attitude_control(s, f, yaw, p, c, tm):
    """SE3Control's thrust and attitude law (Lee et al.) for specific thrust f (3,) m/s^2 and
    yaw set-point yaw (rad), yaw rate set-point zero, at state s (NS,): tm (4,) = [collective
    thrust u1 (N), body moment u2 (3,) (N m)]:

        F = m f, u1 = F . b3, b3_des = F/|F|, b2_des = b3_des x c1/|.|, c1 = (cos yaw, sin yaw, 0),
        b1_des = b2_des x b3_des, e_R = vee(R_des^T R - R^T R_des)/2,
        u2 = J (-kp_att e_R - kd_att w) + w x J w.
    """
    _attitude_control(s, f, yaw, p, c, tm, np.empty((3, 3)))


@jit
def _attitude_control(s, f, yaw, p, c, tm, R):
    """:func:`attitude_control` with R (3, 3) work (overwritten): no allocation."""
    _rotation(s, R)
    m = p[P_MASS]
    Fx, Fy, Fz = m * f[0], m * f[1], m * f[2]
    u1 = Fx * R[0, 2] + Fy * R[1, 2] + Fz * R[2, 2]
    nF = math.sqrt(Fx * Fx + Fy * Fy + Fz * Fz)
    b3x, b3y, b3z = Fx / nF, Fy / nF, Fz / nF
    c1x, c1y = math.cos(yaw), math.sin(yaw)
    # b3_des x (c1x, c1y, 0)
    b2x = -b3z * c1y
    b2y = b3z * c1x
    b2z = b3x * c1y - b3y * c1x
    n2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
    b2x /= n2
    b2y /= n2
    b2z /= n2
    b1x = b2y * b3z - b2z * b3y
    b1y = b2z * b3x - b2x * b3z
    b1z = b2x * b3y - b2y * b3x
    # A = R_des^T R (R_des's columns b1, b2, b3): A[i, j] = b_i . R[:, j]; S = (A - A^T)/2;
    # e_R = (-S[1,2], S[0,2], -S[0,1])
    a01 = b1x * R[0, 1] + b1y * R[1, 1] + b1z * R[2, 1]
    a02 = b1x * R[0, 2] + b1y * R[1, 2] + b1z * R[2, 2]
    a10 = b2x * R[0, 0] + b2y * R[1, 0] + b2z * R[2, 0]
    a12 = b2x * R[0, 2] + b2y * R[1, 2] + b2z * R[2, 2]
    a20 = b3x * R[0, 0] + b3y * R[1, 0] + b3z * R[2, 0]
    a21 = b3x * R[0, 1] + b3y * R[1, 1] + b3z * R[2, 1]
    ex = -0.5 * (a12 - a21)
    ey = 0.5 * (a02 - a20)
    ez = -0.5 * (a01 - a10)
    wx, wy, wz = s[S_W], s[S_W + 1], s[S_W + 2]
    kp, kd = c[C_KP_ATT], c[C_KD_ATT]
    ax = -kp * ex - kd * wx
    ay = -kp * ey - kd * wy
    az = -kp * ez - kd * wz
    I = P_INERTIA  # noqa: E741
    jx = p[I] * wx + p[I + 1] * wy + p[I + 2] * wz
    jy = p[I + 3] * wx + p[I + 4] * wy + p[I + 5] * wz
    jz = p[I + 6] * wx + p[I + 7] * wy + p[I + 8] * wz
    tm[0] = u1
    tm[1] = (p[I] * ax + p[I + 1] * ay + p[I + 2] * az) + (wy * jz - wz * jy)
    tm[2] = (p[I + 3] * ax + p[I + 4] * ay + p[I + 5] * az) + (wz * jx - wx * jz)
    tm[3] = (p[I + 6] * ax + p[I + 7] * ay + p[I + 8] * az) + (wx * jy - wy * jx)


@jit
def allocate_rotors(tm, p, raw, cmd):
    """SE3Control's allocation: rotor forces TM_to_f @ tm (tm (4,) = [N, N m, N m, N m]), speeds
    raw (4,) = sign(f/k_eta) sqrt(|f/k_eta|) rad/s (SE3Control's ``cmd_motor_speeds``), cmd (4,)
    = raw clipped to [rotor_speed_min, rotor_speed_max] as ``Multirotor.step`` clips.
    Returns True where any was clipped."""
    T = P_TM_TO_F
    k_eta = p[P_K_ETA]
    for i in range(NUM_ROTORS):
        force = (
            p[T + 4 * i] * tm[0]
            + p[T + 4 * i + 1] * tm[1]
            + p[T + 4 * i + 2] * tm[2]
            + p[T + 4 * i + 3] * tm[3]
        )
        w2 = force / k_eta
        raw[i] = math.copysign(math.sqrt(abs(w2)), w2) if w2 != 0.0 else 0.0
    return _clip_rotor_cmd(raw, p, cmd)


@jit
def rotor_command(s, a_cmd, yaw, p, c, cmd, raw, f, tm):
    """The low-level controller: a_cmd (3,) m/s^2 and yaw (rad) at state s (NS,) -> rotor command
    cmd (4,) rad/s (clipped; raw (4,) before clipping), the limited specific thrust f (3,) m/s^2
    and [u1, u2] tm (4,). Returns the LIMIT_* bits that acted."""
    return _rotor_command(s, a_cmd, yaw, p, c, cmd, raw, f, tm, np.empty((3, 3)))


@jit
def _rotor_command(s, a_cmd, yaw, p, c, cmd, raw, f, tm, R):
    """:func:`rotor_command` with R (3, 3) work (overwritten): no allocation."""
    flags = thrust_vector(a_cmd, c, f)
    _attitude_control(s, f, yaw, p, c, tm, R)
    if allocate_rotors(tm, p, raw, cmd):
        flags |= LIMIT_ROTOR
    return flags


@jit
def _finite(s):
    for j in range(NS):
        if not math.isfinite(s[j]):
            return False
    return True


@jit
def fly_interval(s, a_cmd, yaw, tau, wind, p, c, out, report):
    """Fly one control interval of tau (s) with the commanded acceleration held.

    s (NS,) the state at the interval's start; a_cmd (3,) m/s^2; yaw (rad) the yaw set-point;
    wind (k, 3) m/s, k >= 1 samples over the interval, held: inner step i (of n) flies in
    wind[i * k // n]; p (NP,), c (NC,). The attitude loop runs n = max(1, round(tau *
    inner_rate)) times, each from the state then (:func:`rotor_command`), its rotor command held
    for tau / n s over ceil((tau / n) / max_step) RK4 steps, then the quaternion renormalised and
    the rotor speeds clipped as ``Multirotor.step`` does.

    out (NS,): the state at the end, or at the last inner step's end that was finite.
    report (NREP,): slots ``R_*`` (read with :meth:`IntervalReport.from_array`).
    Returns STATUS_OK, STATUS_NONFINITE (a state component inf/NaN; out holds the last finite
    state, or a copy of s if s itself is not finite) or STATUS_FLIPPED (tilt beyond 90 deg; out
    holds that state). The flight stops at the first inner step that ends in either; a tau not
    above zero flies nothing. out may be s.
    """
    return fly_interval_work(s, a_cmd, yaw, tau, wind, p, c, out, report, interval_work())


@jit
def interval_work():
    """The work arrays of :func:`fly_interval_work` (R, the four RK4 / state vectors, the
    rotor command, its raw form, the specific thrust, [u1, u2]): made once, overwritten by each
    interval flown with them."""
    R = np.empty((3, 3))
    k, acc, tmp, state = np.empty(NS), np.empty(NS), np.empty(NS), np.empty(NS)
    cmd, raw, f, tm = np.empty(4), np.empty(4), np.empty(3), np.empty(4)
    return R, k, acc, tmp, state, cmd, raw, f, tm


@jit
def fly_interval_work(s, a_cmd, yaw, tau, wind, p, c, out, report, w):
    """:func:`fly_interval` with its work arrays w (:func:`interval_work`, overwritten) given:
    the plant loop makes them once rather than at every interval."""
    R, kk, acc, tmp, work, cmd, raw, f, tm = w
    for j in range(NREP):
        report[j] = 0.0
    _copy(s, out)
    if not _finite(s):
        return STATUS_NONFINITE
    if not tau > 0.0:
        return STATUS_OK
    n = max(1, int(round(tau * c[C_INNER_RATE])))
    h = tau / n
    n_sub = max(1, int(math.ceil(h / c[C_MAX_STEP] - 1e-9)))
    k = wind.shape[0]
    _copy(s, work)
    report[R_MAX_TILT] = tilt_angle(work)
    status = STATUS_OK
    if report[R_MAX_TILT] > 0.5 * math.pi:
        return STATUS_FLIPPED
    for i in range(n):
        row = (i * k) // n
        for j in range(3):
            work[S_WIND + j] = wind[row, j]
        flags = _rotor_command(work, a_cmd, yaw, p, c, cmd, raw, f, tm, R)
        if flags & LIMIT_FLOOR:
            report[R_T_FLOOR] += h
        if flags & LIMIT_TILT:
            report[R_T_TILT] += h
        if flags & LIMIT_THRUST_MAX:
            report[R_T_THRUST_MAX] += h
        if flags & LIMIT_ROTOR:
            report[R_T_ROTOR] += h
        for j in range(NUM_ROTORS):
            if i == 0 and j == 0:
                report[R_MAX_CMD] = raw[0]
                report[R_MIN_CMD] = raw[0]
            report[R_MAX_CMD] = max(report[R_MAX_CMD], raw[j])
            report[R_MIN_CMD] = min(report[R_MIN_CMD], raw[j])
        report[R_A_DES] = f[0]
        report[R_A_DES + 1] = f[1]
        report[R_A_DES + 2] = f[2] - GRAVITY
        report[R_THRUST] = tm[0]
        _rk4(work, cmd, h / n_sub, n_sub, p, R, kk, acc, tmp)
        _post_step(work, p)
        report[R_INNER_STEPS] = i + 1
        if not _finite(work):
            status = STATUS_NONFINITE
            break
        _copy(work, out)
        report[R_TIME] = (i + 1) * h
        tilt = tilt_angle(work)
        report[R_MAX_TILT] = max(report[R_MAX_TILT], tilt)
        for j in range(NUM_ROTORS):
            report[R_PEAK_ROTOR] = max(report[R_PEAK_ROTOR], work[S_ROTOR + j])
        for j in range(3):
            report[R_PEAK_SPEED] = max(report[R_PEAK_SPEED], abs(work[S_V + j]))
            report[R_PEAK_RATE] = max(report[R_PEAK_RATE], abs(work[S_W + j]))
        if tilt > 0.5 * math.pi:
            status = STATUS_FLIPPED
            break
    return status
