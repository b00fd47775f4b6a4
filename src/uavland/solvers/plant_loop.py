"""Compiled plants of the sampled loop: quadrotors and cars flying the held commands.

Over a control interval of tau seconds each flying quadrotor UAV flies its 6-DoF plant
(:func:`uavland.plants.quadrotor.fly_interval`: the attitude loop at its inner rate, RK4; with
``dynamics: rotorpy``, a controller vector whose ``C_ROTORPY`` slot names a RotorPy fleet, RotorPy's
own Multirotor and SE3Control through a ``numba.objmode`` block, :mod:`uavland.plants.rotorpy_loop`)
with the law's command held, and each car platform drives its kinematic bicycle in steps of
``car[CAR_STEP]`` with its own low-level loop (:func:`_drive`). For the loop's exact event
search (contacts, the deck) such a body's path over the interval is the quadratic through its
start state with its mean acceleration over the interval, (v_end - v_start) / tau; at the
interval's end its state is set to the plant's. :data:`Q_PATH_DEV` records how far that quadratic
ends from the plant's own end position (the event search's model error, reported per run).

Car low-level loop: the command a (3,) splits along the heading e and across it, q; the speed
follows a . e (within the acceleration and braking limits, forward only, up to the top speed);
the steering turns at no more than its rate limit towards atan(L a.q / v^2), within its angle
limit. What it cannot follow is counted: the time the lateral command differs from what the
steering gives by more than :data:`LATERAL_TOL`, and the vertical command (a car holds its
height).
"""

from __future__ import annotations

import math

import numba as nb

from uavland.compiled.jit import jit, njit
from uavland.plants.quadrotor_control import (
    C_ROTORPY,
    R_MAX_TILT,
    R_PEAK_RATE,
    R_PEAK_ROTOR,
    R_T_FLOOR,
    R_T_ROTOR,
    R_T_THRUST_MAX,
    R_T_TILT,
    STATUS_OK,
    fly_interval_work,
)
from uavland.plants.quadrotor_dynamics import (
    NS,
    NUM_ROTORS,
    P_W_MAX,
    S_Q,
    S_ROTOR,
    S_V,
    S_X,
    tilt_angle,
)
from uavland.plants.rotorpy_loop import fly_fleet_interval

__all__ = [
    "PLANT_WIDTH",
    "Q_T_FLOOR",
    "Q_T_TILT",
    "Q_T_THRUST",
    "Q_T_ROTOR",
    "Q_MAX_TILT",
    "Q_PEAK_ROTOR",
    "Q_SAT_RUN",
    "Q_SAT_MAX",
    "Q_PATH_DEV",
    "Q_PEAK_RATE",
    "C_T_LATERAL",
    "C_T_VERTICAL",
    "C_T_ACCEL",
    "C_T_STEER",
    "CAR_WIDTH",
    "ROW_TILT",
    "ROW_THRUST",
    "ROW_ROTOR",
    "ROW_ROLL",
    "ROW_PITCH",
    "ROW_STEER",
    "ROW_SPEED",
    "ROW_HEADING",
    "ROW_WIDTH",
    "fly_quads",
    "drive_cars",
    "commit_plants",
    "plant_row",
]

# per-body report (2 n, PLANT_WIDTH): quadrotor UAV rows, car platform rows
Q_T_FLOOR, Q_T_TILT, Q_T_THRUST, Q_T_ROTOR, Q_MAX_TILT, Q_PEAK_ROTOR = range(6)
Q_SAT_RUN, Q_SAT_MAX, Q_PATH_DEV, Q_PEAK_RATE = range(6, 10)
C_T_LATERAL, C_T_VERTICAL, C_T_ACCEL, C_T_STEER = range(10, 14)
PLANT_WIDTH = 14
# car state (n, CAR_WIDTH): x, y, heading, speed, steering angle
CAR_X, CAR_Y, CAR_HEADING, CAR_SPEED, CAR_STEER = range(5)
CAR_WIDTH = 5
# recorded plant rows (T, 2 n, w): columns 0-2 always; roll and pitch where w >= ROW_WIDTH
ROW_TILT, ROW_THRUST, ROW_ROTOR, ROW_ROLL, ROW_PITCH = range(5)
ROW_STEER, ROW_SPEED, ROW_HEADING = range(3)
ROW_WIDTH = 5
# car parameters (8,): wheelbase, max steer, max steer rate, max speed, max accel, max brake,
# step, unused
P_L, P_STEER, P_RATE, P_SPEED, P_ACCEL, P_BRAKE, P_STEP = range(7)
LATERAL_TOL = 0.05  # m/s^2 of lateral command a car may miss before it counts as not followed
_SLOW = 0.5  # m/s: below it the curvature is taken at this speed (a car barely moving)


@jit
def fly_quads(x, n, tau, command, wind, qp, qc, S, S_next, phase, forcing, kd_eff, rep, work):
    """Fly every quadrotor UAV not landed over tau with its command (2 n, 3) held.

    S (n, NS) the states at the interval's start; S_next (n, NS) their ends; forcing, kd_eff
    (2 n, 3), (2 n,): the UAV rows set to the mean acceleration over the interval, no damping;
    rep (n, NREP) each UAV's interval report (:mod:`uavland.plants.quadrotor_control`); work:
    :func:`~uavland.plants.quadrotor_control.interval_work`'s arrays (overwritten; made once by
    the caller, not once a control sample).
    Returns (status, UAV): STATUS_OK or the first UAV's failure (non-finite, flipped)."""
    for i in range(n):
        if phase[i] == 2:  # landed: carried with its deck, its plant at rest
            continue
        a = command[i]
        if qc[C_ROTORPY] > 0.0:  # dynamics: rotorpy
            status = _fly_rotorpy(qc[C_ROTORPY], i, S[i], a, tau, wind, qc, S_next[i], rep[i])
        else:
            status = fly_interval_work(S[i], a, 0.0, tau, wind, qp, qc, S_next[i], rep[i], work)
        if status != STATUS_OK:
            return status, i
        kd_eff[i] = 0.0
        for k in range(3):
            forcing[i, k] = (S_next[i, S_V + k] - S[i, S_V + k]) / tau
    return STATUS_OK, -1


@njit(error_model="numpy")  # not nogil: the block below runs Python, under the GIL
def _fly_rotorpy(fleet, i, s, a, tau, wind, qc, out, rep):
    """UAV i's interval flown by RotorPy's own Multirotor and SE3Control (its fleet's pair,
    :func:`uavland.plants.rotorpy_loop.fly_fleet_interval`): fly_interval's outputs."""
    with nb.objmode(status="int64"):
        status = fly_fleet_interval(fleet, i, s, a, tau, wind, qc, out, rep)
    return status


@jit
def _drive(state, a, car, tau, out, rep_row):
    """One car over tau with its command a (3,) held: its state (5,) -> out (5,); the times it
    could not follow added into rep_row."""
    L = car[P_L]
    steps = max(1, int(math.ceil(tau / car[P_STEP] - 1e-9)))
    dt = tau / steps
    xk, yk, th, v, de = state[0], state[1], state[2], state[3], state[4]
    e0, e1 = math.cos(th), math.sin(th)  # of the step's start heading (carried between steps)
    for _ in range(steps):
        a_lon = a[0] * e0 + a[1] * e1
        a_lat = -a[0] * e1 + a[1] * e0
        a_cmd = min(max(a_lon, -car[P_BRAKE]), car[P_ACCEL])
        if a_cmd != a_lon:
            rep_row[C_T_ACCEL] += dt
        speed = max(v, _SLOW)
        want = math.atan(L * a_lat / (speed * speed))
        if abs(want) > car[P_STEER]:
            rep_row[C_T_STEER] += dt
            want = math.copysign(car[P_STEER], want)
        turn = min(max(want - de, -car[P_RATE] * dt), car[P_RATE] * dt)
        de += turn
        v_new = min(max(v + a_cmd * dt, 0.0), car[P_SPEED])
        v_mid = 0.5 * (v + v_new)
        tan_de = math.tan(de)
        omega = v_mid * tan_de / L
        if abs(omega * dt) < 1e-9:
            xk += v_mid * dt * e0
            yk += v_mid * dt * e1
            th += omega * dt
            e0, e1 = math.cos(th), math.sin(th)
        else:  # the end heading's cos and sin are the next step's e0, e1
            th_end = th + omega * dt
            c_end, s_end = math.cos(th_end), math.sin(th_end)
            xk += v_mid / omega * (s_end - e1)
            yk -= v_mid / omega * (c_end - e0)
            th, e0, e1 = th_end, c_end, s_end
        v = v_new
        if abs(a_lat - v * v * tan_de / L) > LATERAL_TOL:
            rep_row[C_T_LATERAL] += dt
        if abs(a[2]) > LATERAL_TOL:
            rep_row[C_T_VERTICAL] += dt
    out[0], out[1], out[2], out[3], out[4] = xk, yk, th, v, de


@jit
def drive_cars(x, n, tau, command, car, cars, cars_next, own, forcing, kd_eff, rep_c):
    """Drive every car platform (not an own-motion one) over tau with its command held:
    cars (n, 5) at the interval's start, cars_next (n, 5) at its end; the platform rows of
    forcing and kd_eff set to the mean acceleration over the interval, no damping; rep_c
    (n, PLANT_WIDTH) this interval's counts."""
    for i in range(n):
        if own[i]:
            continue
        for j in range(PLANT_WIDTH):
            rep_c[i, j] = 0.0
        _drive(cars[i], command[n + i], car, tau, cars_next[i], rep_c[i])
        p = n + i
        kd_eff[p] = 0.0
        v0, v1 = cars[i, CAR_SPEED], cars_next[i, CAR_SPEED]
        th0, th1 = cars[i, CAR_HEADING], cars_next[i, CAR_HEADING]
        forcing[p, 0] = (v1 * math.cos(th1) - v0 * math.cos(th0)) / tau
        forcing[p, 1] = (v1 * math.sin(th1) - v0 * math.sin(th0)) / tau
        forcing[p, 2] = 0.0


@jit
def commit_plants(x, n, tau, quads, S, S_next, rep_q, carsoff, cars, cars_next, rep_c, own,
                  phase, report, dt_sat):  # fmt: skip
    """The interval [t, t + tau] is flown: the plants' ends become their states, the bodies'
    states in x (12 n,) are set to the plants' (after the quadratic model moved them), and
    the run's report (2 n, PLANT_WIDTH) takes the interval's. Returns the UAV whose thrust has
    been at its limit for longer than dt_sat s, or -1."""
    worst = -1
    for i in range(n):
        bu = 12 * i
        if quads and phase[i] != 2:
            r = report[i]
            dev = 0.0
            for k in range(3):
                dev += (x[bu + k] - S_next[i, S_X + k]) ** 2
            r[Q_PATH_DEV] = max(r[Q_PATH_DEV], math.sqrt(dev))
            for k in range(NS):
                S[i, k] = S_next[i, k]
            for k in range(3):
                x[bu + k] = S[i, S_X + k]
                x[bu + 3 + k] = S[i, S_V + k]
            q = rep_q[i]
            r[Q_T_FLOOR] += q[R_T_FLOOR]
            r[Q_T_TILT] += q[R_T_TILT]
            r[Q_T_THRUST] += q[R_T_THRUST_MAX]
            r[Q_T_ROTOR] += q[R_T_ROTOR]
            r[Q_MAX_TILT] = max(r[Q_MAX_TILT], q[R_MAX_TILT])
            r[Q_PEAK_ROTOR] = max(r[Q_PEAK_ROTOR], q[R_PEAK_ROTOR])
            r[Q_PEAK_RATE] = max(r[Q_PEAK_RATE], q[R_PEAK_RATE])
            if q[R_T_THRUST_MAX] >= tau * (1.0 - 1e-9):
                r[Q_SAT_RUN] += tau
            else:
                r[Q_SAT_RUN] = q[R_T_THRUST_MAX]
            r[Q_SAT_MAX] = max(r[Q_SAT_MAX], r[Q_SAT_RUN])
            if r[Q_SAT_RUN] > dt_sat and worst < 0:
                worst = i
        if not carsoff and not own[i]:
            bp = 12 * i + 6
            c = cars_next[i]
            for k in range(CAR_WIDTH):
                cars[i, k] = c[k]
            x[bp] = c[CAR_X]
            x[bp + 1] = c[CAR_Y]
            x[bp + 3] = c[CAR_SPEED] * math.cos(c[CAR_HEADING])
            x[bp + 4] = c[CAR_SPEED] * math.sin(c[CAR_HEADING])
            x[bp + 5] = 0.0
            r = report[n + i]
            for j in range(C_T_LATERAL, C_T_STEER + 1):
                r[j] += rep_c[i, j]
    return worst


@jit
def _roll_pitch(s):
    """(roll, pitch) rad of state s (NS,): the Z-Y-X (yaw, pitch, roll) Euler angles of its
    attitude, pitch in [-pi/2, pi/2]."""
    x, y, z, w = s[S_Q], s[S_Q + 1], s[S_Q + 2], s[S_Q + 3]
    q2 = x * x + y * y + z * z + w * w
    r20 = 2.0 * (x * z - w * y) / q2
    r21 = 2.0 * (y * z + w * x) / q2
    r22 = (-x * x - y * y + z * z + w * w) / q2
    return math.atan2(r21, r22), -math.asin(min(1.0, max(-1.0, r20)))


@jit
def plant_row(n, quads, S, qp, cars_on, cars, own, phase, out):
    """One recorded row of the plants, out (2 n, w), w >= 3: per quadrotor UAV its tilt (rad),
    its collective thrust and its fastest rotor as fractions of their maxima (all rotors at
    rotor_speed_max), then, where w >= ROW_WIDTH, its roll and pitch (rad, :func:`_roll_pitch`);
    per car platform its steering angle (rad), speed (m/s) and heading (rad); zeros elsewhere."""
    wide = out.shape[1] >= ROW_WIDTH
    for b in range(2 * n):
        for k in range(out.shape[1]):
            out[b, k] = 0.0
    if quads:
        w_max = qp[P_W_MAX]
        for i in range(n):
            if phase[i] == 2:
                continue
            s2 = 0.0
            top = 0.0
            for j in range(NUM_ROTORS):
                w = S[i, S_ROTOR + j]
                s2 += w * w
                top = max(top, abs(w))
            out[i, 0] = tilt_angle(S[i])
            out[i, 1] = s2 / (NUM_ROTORS * w_max * w_max)
            out[i, 2] = top / w_max
            if wide:
                out[i, ROW_ROLL], out[i, ROW_PITCH] = _roll_pitch(S[i])
    if cars_on:
        for i in range(n):
            if not own[i]:
                out[n + i, 0] = cars[i, CAR_STEER]
                out[n + i, 1] = cars[i, CAR_SPEED]
                out[n + i, 2] = cars[i, CAR_HEADING]
