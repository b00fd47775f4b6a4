"""Compiled (numba) sampled-data loop: a digital controller with a zero-order hold.

At t_k = k h the law is evaluated from the measured state (true state + sensor noise; with a
delay, the state measured delay seconds earlier: see :func:`run_samples`), saturated, sent
through a lossy link (a lost sample keeps the last command), and the command that arrives is
held until t_{k+1}. Every sample also goes into the metrics' tracker
(:mod:`~uavland.solvers.tracking`). Between samples every body obeys

    dv/dt = b - kd v,    b = command / mass_ratio + drag * wind  (drag and wind: UAVs only)

with b and kd constant over the interval (the gust is held too), which has the exact solution

    v(t) = v0 e^z + b t phi1(z),   p(t) = p0 + v0 t phi1(z) + b t^2 phi2(z),   z = -kd t,

phi1(z) = (e^z - 1) / z, phi2(z) = (e^z - 1 - z) / z^2 (series near 0; kd = 0 gives the double
integrator p0 + v0 t + b t^2 / 2).

Contacts between samples: a body's displacement over the interval is at most
|v0| t + |b| t^2 / 2 (kd >= 0), so only the walls, obstacles and bodies within that reach are
examined: every contact kind of the continuous run's event (UAV-UAV, platform-platform, a UAV
against another pair's platform, and against its own platform off the top cap: the sphere
contact located as below, then kept only if the UAV centre is below LANDING_CAP (rp + rv) over
the platform centre there). For kd = 0 the squared gap along the interval is a polynomial in t
of degree <= 4: its minima lie at the real roots of its derivative (``np.roots`` of a cubic), so
evaluating it at 0, at those roots and at the interval's end brackets the first crossing
exactly, which bisection then locates to rounding. With drag (kd > 0) the gap is bracketed on
32 sub-intervals instead.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavland.compiled.bundles import PLATFORM, UAV
from uavland.compiled.forces import (
    NO_ROWS,
    force_parts_into,
    force_with_work,
    relative_kinetic,
    rhs_row,
    rhs_row_relative,
)
from uavland.compiled.gaps import LANDING_CAP
from uavland.compiled.jit import inline, jit
from uavland.compiled.pairs import max_move2
from uavland.loop.estimation import E_ACC, E_NEES, E_POS, E_VEL, TRACKING, sense_and_estimate
from uavland.plants.quadrotor_dynamics import tilt_angle, translational_state
from uavland.plants.track import track_state
from uavland.solvers import plant_loop as pl
from uavland.solvers import touchdown as tdk
from uavland.solvers import tracking as tr

__all__ = [
    "LawInputs",
    "Geometry",
    "Plant",
    "Link",
    "LoopState",
    "Draws",
    "Record",
    "Deck",
    "Motion",
    "Landing",
    "Plants",
    "PlantState",
    "Estimation",
    "run_samples",
    "observe_final",
    "REBUILD",
    "FILTER",
    "Hook",
    "propagate",
    "ALL_LANDED",
    "CONTACT",
    "DIVERGED",
    "HARD_LANDING",
    "MISSED_DECK",
    "PLANT_FAILED",
    "PLANT_SATURATED",
    "RUNNING",
]


class LawInputs(NamedTuple):
    """The law's evaluation: law code, the model's arrays, the pair list, the cut, delta
    (2 n, 3), held (platforms' z command zero); with an interaction radius the state the pair
    lists were built at, ``reference`` (12 n,), and the squared move that makes them stale."""

    code: int
    args: tuple
    pairs: tuple
    cut: np.ndarray
    delta: np.ndarray
    held: bool
    reference: np.ndarray
    move_limit: float


class Geometry(NamedTuple):
    """Radii rp, rv (n,) m, workspace eta (3,) m, obstacles oc (q, 3), ro (q,) m, and the
    (UAV i, platform j != i) pairs whose contact is checked, cross (K, 2)."""

    rp: np.ndarray
    rv: np.ndarray
    eta: np.ndarray
    oc: np.ndarray
    ro: np.ndarray
    cross: np.ndarray


class Plant(NamedTuple):
    """The point-mass plant per body (2 n,): 1 / mass ratio, damping kd (1/s); the wind on the
    UAVs: drag (1/s), mean (3,) m/s, the gust's one-sample decay and step; the sensor noise
    std per body (2 n,) of position (m) and velocity (m/s)."""

    inv_ratio: np.ndarray
    kd: np.ndarray
    drag: float
    wind_mean: np.ndarray
    gust_phi: float
    gust_step: float
    pos_std: np.ndarray
    vel_std: np.ndarray


class Link(NamedTuple):
    """Saturation amax (2 n,) m/s^2 (inf: none), delay in whole samples and the fraction of
    one more, dropout probability."""

    amax: np.ndarray
    delay_samples: int
    delay_fraction: float
    dropout: float


class LoopState(NamedTuple):
    """What the loop carries from sample to sample (updated in place): commands in flight
    (delay + 1, 2 n, 3), past interval starts (slots, 12 n) and forcings (slots, 2 n, 3), the
    held command (2 n, 3), the gust velocity (3,)."""

    buffer: np.ndarray
    history_x: np.ndarray
    history_f: np.ndarray
    applied: np.ndarray
    gust: np.ndarray


class Draws(NamedTuple):
    """One chunk's random numbers (rows from its first sample): sensor noise (K, 2 n, 6), gust
    (K, 3), dropout uniforms (K, 2 n); empty where the disturbance is off."""

    noise: np.ndarray
    gust_noise: np.ndarray
    drop_u: np.ndarray


class Deck(NamedTuple):
    """Touchdown mode: on or off; per pair the deck's radius and the largest soft offset (n,)
    m; the soft limits (4,) (vertical, horizontal m/s, tilt rad), the descent (5,) and the
    quiescent deck's limits (3,) of :mod:`~uavland.solvers.touchdown`; stop: end the run at
    the last pair's soft touchdown (``landing.stop: touchdown``)."""

    touchdown: bool
    deck_radius: np.ndarray
    max_offset: np.ndarray
    limits: np.ndarray
    descent: np.ndarray
    quiet: np.ndarray
    stop: bool


class Motion(NamedTuple):
    """Platforms with their own motion: own (n,) bool, their tracks (n, T, 15), track i on the
    grid t0[i] + k dt[i] (:mod:`uavland.plants.track`; the others' rows unused)."""

    own: np.ndarray
    tracks: np.ndarray
    t0: np.ndarray
    dt: np.ndarray


class Landing(NamedTuple):
    """What the loop carries of the touchdowns (updated in place): each pair's phase (n,),
    the landed UAVs' offsets from their platform's centre (n, 3) m, and the touchdown records
    (n, RECORD_WIDTH) of :mod:`~uavland.solvers.touchdown` (time -1: none)."""

    phase: np.ndarray
    held_offset: np.ndarray
    records: np.ndarray


class Plants(NamedTuple):
    """The plants beyond the point mass (:mod:`~uavland.solvers.plant_loop`): quadrotor UAVs
    (on or off; the vehicle (NP,) and low-level controller (NC,) vectors of
    :mod:`uavland.plants.quadrotor`; how long the thrust may stay at its limit, s) and car
    platforms (on or off; their parameters (8,))."""

    quads: bool
    vehicle: np.ndarray
    controller: np.ndarray
    max_saturation: float
    cars: bool
    car: np.ndarray


class PlantState(NamedTuple):
    """The plants' states (updated in place): quadrotors (n, NS) and their ends over an
    interval, their interval reports (n, NREP); cars (n, 5) and their ends, their interval
    counts (n, PLANT_WIDTH); the run's report per body (2 n, PLANT_WIDTH); each car's mean
    acceleration over the last interval (n, 3) m/s^2 (what its UAV knows of its deck); the
    quadrotors' work arrays (:func:`~uavland.plants.quadrotor_control.interval_work`, made once
    a run, overwritten by every interval flown)."""

    quads: np.ndarray
    quads_next: np.ndarray
    quad_reports: np.ndarray
    cars: np.ndarray
    cars_next: np.ndarray
    car_reports: np.ndarray
    report: np.ndarray
    car_accel: np.ndarray
    quad_work: tuple


class Estimation(NamedTuple):
    """Each UAV's estimate of its platform (``sensing:``): on or off; the sensor bank's and the
    filters' arrays of :mod:`uavland.loop.sensing` and :mod:`uavland.loop.estimation` (refilled
    in place between chunks); the acceleration each body held over the last interval (2 n, 3);
    per pair the estimate's error sums (n, ESTIMATE_WIDTH)."""

    on: bool
    sp: np.ndarray
    ss: np.ndarray
    dn: np.ndarray
    du: np.ndarray
    ring: np.ndarray
    out: np.ndarray
    own_par: np.ndarray
    own_draws: np.ndarray
    own_err: np.ndarray
    own_est: np.ndarray
    fp: np.ndarray
    fv: np.ndarray
    fm: np.ndarray
    win: np.ndarray
    fs: np.ndarray
    est: np.ndarray
    decisions: np.ndarray
    held: np.ndarray
    stats: np.ndarray


class Hook(NamedTuple):
    """The safety filter's and the decentralised views' exchange with Python (``on``; updated
    in place): k (1,) the sample whose commands are in ``command`` (-1: none); command (2 n, 3)
    the law's commands (after the landing commands, before saturation) on the way out, the
    commands to send on the way back (Python saturates them); true_law (2 n, 3), state (12 n,)
    the measured state the law read, scalars (2,): L there and 1.0 (measured)."""

    on: bool
    k: np.ndarray
    command: np.ndarray
    true_law: np.ndarray
    state: np.ndarray
    scalars: np.ndarray


# estimate error sums per pair: |position error|^2, |velocity error|^2, samples, NEES while
# tracking, samples tracking, time not tracking (s)
S_POS2, S_VEL2, S_COUNT, S_NEES, S_TRACKED, S_BLIND = range(6)
ESTIMATE_WIDTH = 6


class Record(NamedTuple):
    """Recorded rows: states Y (R, 12 n), held commands A (R, 2 n, 3), rate_fix (R,), the
    plants' rows P (R, 2 n, 3) of :func:`~uavland.solvers.plant_loop.plant_row` (no rows for
    point masses); every sample below ``head``, then every ``stride``-th."""

    Y: np.ndarray
    A: np.ndarray
    rate_fix: np.ndarray
    head: int
    stride: int
    P: np.ndarray


RUNNING, CONTACT, DIVERGED = 0, 1, 2
PLANT_FAILED, PLANT_SATURATED = 7, 8  # a 6-DoF plant flipped or diverged; held at full thrust
REBUILD = 3  # the interaction radius's pair lists are stale: rebuild them, then go on
FILTER = 9  # sample k's commands are in the Hook: filter them in Python, then go on from k
HARD_LANDING, MISSED_DECK = 4, 5  # a touchdown outside the soft limits, or beside the deck
DECK = 6  # an interval's event: a deck crossing (never returned)
ALL_LANDED = 10  # landing.stop: touchdown, and the last pair touched down softly: stopped there
_BRACKETS = 32  # sub-intervals of the bracketed search with drag
_BISECTIONS = 80


@inline
def _body_base(b, n):
    """Index of body b's position in the state: UAV i = b < n, platform i = b - n."""
    return 12 * b if b < n else 12 * (b - n) + 6


@jit
def propagate(x, n, forcing, kd, t, out):
    """out = the state x (12 n,) after t seconds of held forcing (2 n, 3) with damping kd (2 n,)."""
    for b in range(2 * n):
        base = _body_base(b, n)
        p1, p2 = tdk.phi(-kd[b] * t)
        decay = 1.0 + (-kd[b] * t) * p1  # e^z
        for a in range(3):
            p0 = x[base + a]
            v0 = x[base + 3 + a]
            out[base + a] = p0 + v0 * t * p1 + forcing[b, a] * t * t * p2
            out[base + 3 + a] = v0 * decay + forcing[b, a] * t * p1


@inline
def _moved(x, base, forcing, b, a, kd, t):
    """Position component a of the body at x[base] after t (the formula of ``propagate``)."""
    p1, p2 = tdk.phi(-kd * t)
    return x[base + a] + x[base + 3 + a] * t * p1 + forcing[b, a] * t * t * p2


@inline
def _reach(x, base, forcing, b, t):
    """Bound on the body's displacement over [0, t]: |v0| t + |b| t^2 / 2 (valid for kd >= 0)."""
    v2 = 0.0
    f2 = 0.0
    for a in range(3):
        v2 += x[base + 3 + a] ** 2
        f2 += forcing[b, a] ** 2
    return np.sqrt(v2) * t + 0.5 * np.sqrt(f2) * t * t


@inline
def _gap_sq(x, n, forcing, kd, t, b, other, centre, reach):
    """Squared centre distance minus reach^2 at time t for body b against another body
    (``other`` >= 0) or a fixed centre (``other`` < 0)."""
    base = _body_base(b, n)
    s = 0.0
    for a in range(3):
        d = _moved(x, base, forcing, b, a, kd[b], t)
        if other >= 0:
            d -= _moved(x, _body_base(other, n), forcing, other, a, kd[other], t)
        else:
            d -= centre[a]
        s += d * d
    return s - reach * reach


@inline
def _wall_gap(x, n, forcing, kd, t, b, a, side, r, eta):
    p = _moved(x, _body_base(b, n), forcing, b, a, kd[b], t)
    return p - r if side == 0 else eta[a] - p - r


@jit
def _gap_at(x, n, forcing, kd, t, b, other, wall, centre, reach, eta):
    """The gap function of one candidate (wall >= 0: wall index a + 3 side)."""
    if wall >= 0:
        return _wall_gap(x, n, forcing, kd, t, b, wall % 3, wall // 3, reach, eta)
    return _gap_sq(x, n, forcing, kd, t, b, other, centre, reach)


@jit
def _poly_coefficients(x, n, forcing, b, other, wall, centre, reach, eta):
    """Ascending coefficients (5,) of the gap along the interval when kd = 0 (exact)."""
    c = np.zeros(5)
    base = _body_base(b, n)
    if wall >= 0:
        a, side = wall % 3, wall // 3
        sign = 1.0 if side == 0 else -1.0
        c[0] = sign * x[base + a] - reach + (0.0 if side == 0 else eta[a])
        c[1] = sign * x[base + 3 + a]
        c[2] = sign * 0.5 * forcing[b, a]
        return c
    d0 = np.empty(3)
    dv = np.empty(3)
    db = np.empty(3)
    for a in range(3):
        d0[a] = x[base + a]
        dv[a] = x[base + 3 + a]
        db[a] = 0.5 * forcing[b, a]
        if other >= 0:
            ob = _body_base(other, n)
            d0[a] -= x[ob + a]
            dv[a] -= x[ob + 3 + a]
            db[a] -= 0.5 * forcing[other, a]
        else:
            d0[a] -= centre[a]
    # |d0 + dv t + db t^2|^2 - reach^2
    for a in range(3):
        c[0] += d0[a] * d0[a]
        c[1] += 2.0 * d0[a] * dv[a]
        c[2] += dv[a] * dv[a] + 2.0 * d0[a] * db[a]
        c[3] += 2.0 * dv[a] * db[a]
        c[4] += db[a] * db[a]
    c[0] -= reach * reach
    return c


@inline
def _horner(c, t):
    return c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * c[4])))


@jit
def _first_crossing(x, n, forcing, kd, tau, b, other, wall, centre, reach, eta):
    """The latest time t in [0, tau] before the candidate's gap first reaches 0, or -1 if it
    stays positive over the interval (its gap at 0 is positive)."""
    poly = kd[b] == 0.0 and (other < 0 or kd[other] == 0.0)
    points = np.empty(_BRACKETS + 5)
    m = 0
    points[m] = 0.0
    m += 1
    if poly:
        c = _poly_coefficients(x, n, forcing, b, other, wall, centre, reach, eta)
        deriv = np.array([4.0 * c[4], 3.0 * c[3], 2.0 * c[2], c[1]], dtype=np.complex128)
        crit = np.roots(deriv)
        real = np.sort(np.array([r.real for r in crit if abs(r.imag) <= 1e-12 * (1 + abs(r))]))
        for r in real:
            if 0.0 < r < tau:
                points[m] = r
                m += 1
    else:
        for k in range(1, _BRACKETS):
            points[m] = tau * k / _BRACKETS
            m += 1
    points[m] = tau
    m += 1
    lo = 0.0
    for k in range(1, m):
        hi = points[k]
        if _gap_at(x, n, forcing, kd, hi, b, other, wall, centre, reach, eta) <= 0.0:
            for _ in range(_BISECTIONS):
                mid = 0.5 * (lo + hi)
                if mid <= lo or mid >= hi:
                    break
                if _gap_at(x, n, forcing, kd, mid, b, other, wall, centre, reach, eta) <= 0.0:
                    hi = mid
                else:
                    lo = mid
            return lo
        lo = hi
    return -1.0


@jit
def _earliest_contact(x, n, forcing, kd, tau, rp, rv, eta, oc, ro, reach_of):
    """The latest time before the first contact in (0, tau], or -1 if none in this interval
    (reach_of: (2 n,) scratch)."""
    best = -1.0
    for b in range(2 * n):
        reach_of[b] = _reach(x, _body_base(b, n), forcing, b, tau)
    none = np.zeros(3)  # the unused centre argument of walls and pairs
    for b in range(2 * n):
        r = rp[b] if b < n else rv[b - n]
        base = _body_base(b, n)
        move = reach_of[b]
        for a in range(3):
            for side in range(2):
                g0 = x[base + a] - r if side == 0 else eta[a] - x[base + a] - r
                if g0 <= move:
                    t = _first_crossing(x, n, forcing, kd, tau, b, -1, a + 3 * side, none, r, eta)
                    if t >= 0.0 and (best < 0.0 or t < best):
                        best = t
        for o in range(oc.shape[0]):
            h2 = 0.0
            for a in range(3):
                h2 += (x[base + a] - oc[o, a]) ** 2
            near = r + ro[o] + move
            if h2 <= near * near:
                t = _first_crossing(x, n, forcing, kd, tau, b, -1, -1, oc[o], r + ro[o], eta)
                if t >= 0.0 and (best < 0.0 or t < best):
                    best = t
        # the other bodies of the same kind (UAV-UAV, platform-platform)
        last = n if b < n else 2 * n
        for c in range(b + 1, last):
            rc = rp[c] if c < n else rv[c - n]
            cb = _body_base(c, n)
            h2 = 0.0
            for a in range(3):
                h2 += (x[base + a] - x[cb + a]) ** 2
            near = r + rc + move + reach_of[c]
            if h2 <= near * near:  # centre distance - radii <= both reaches: may touch
                t = _first_crossing(x, n, forcing, kd, tau, b, c, -1, none, r + rc, eta)
                if t >= 0.0 and (best < 0.0 or t < best):
                    best = t
        if b >= n:
            continue
        # UAV b against every platform (the contact kinds uav_platform and, off the top cap
        # only, uav_own_platform: a UAV on its own platform's cap has landed)
        for c in range(n, 2 * n):
            rc = rv[c - n]
            cb = _body_base(c, n)
            reach = r + rc
            both = move + reach_of[c]
            if c - n == b and x[base + 2] - x[cb + 2] - both >= LANDING_CAP * reach:
                continue  # above the cap for the whole interval: at most a landing
            h2 = 0.0
            for a in range(3):
                h2 += (x[base + a] - x[cb + a]) ** 2
            near = reach + both
            if h2 <= near * near:
                t = _first_crossing(x, n, forcing, kd, tau, b, c, -1, none, reach, eta)
                if t >= 0.0 and c - n == b:  # own platform: where on it did it touch?
                    dz = _moved(x, base, forcing, b, 2, kd[b], t)
                    dz -= _moved(x, cb, forcing, c, 2, kd[c], t)
                    if dz >= LANDING_CAP * reach:
                        t = -1.0
                if t >= 0.0 and (best < 0.0 or t < best):
                    best = t
    return best


@jit
def _law(x, n, code, args, pairs, cut, delta, xdot, out, held, work):
    """The commanded acceleration -(delta v + f) (2 n, 3) at state x, written to out: the
    velocity slots of the continuous closed loop's right-hand side (the arithmetic of
    ``forces.rhs_into``, which CVODE integrates). Returns L(x) (L_rel for the relative law),
    from the parts that come with f (f is bitwise the same with or without them).
    held (``platform_motion: planar``): the platforms' z command is zero. xdot (12 n,) and
    work (:func:`~uavland.compiled.forces.force_with_work`) are overwritten: made once a run."""
    relative = code == 2
    force_parts_into(
        x, n, 0 if relative else code, args[0], args[1], args[2], args[3], args[4], args[5],
        args[6], args[7], args[8], args[9], args[10], args[11], pairs, cut, True, NO_ROWS, work,
    )  # fmt: skip
    f, parts = work[0], work[1]
    for i in range(n):
        if relative:
            rhs_row_relative(x, xdot, i, n, delta, f)
        else:
            rhs_row(x, xdot, i, n, delta, f)
    for b in range(2 * n):
        base = _body_base(b, n) + 3
        for a in range(3):
            out[b, a] = xdot[base + a]
    if held:
        for b in range(n, 2 * n):
            out[b, 2] = 0.0
    if relative:
        relative_kinetic(x, n, parts)
    return parts.sum()


@inline
def _row(k, head, stride):
    """The recorded row of sample k, or -1: every sample below ``head``, then every
    ``stride``-th."""
    if k < head:
        return k
    if (k - head) % stride == 0:
        return head + (k - head) // stride
    return -1


@jit
def run_samples(x, k0, k1, chunk_start, h, t_end, n, law, geometry, plant, link, state, draws,
                record, track, deck, motion, landing, plants, plant_state,
                estimation, hook):  # fmt: skip
    """Advance the loop over the intervals k0 <= k < k1 (in place: x, ``state``, ``landing``,
    track).

    The inputs come grouped (:class:`LawInputs`, :class:`Geometry`, :class:`Plant`,
    :class:`Link`, :class:`LoopState`, :class:`Draws`, :class:`Record`, :class:`Deck`,
    :class:`Motion`, :class:`Landing`). x (12 n,) true state at t_{k0}; applied (2 n, 3) the
    held command; gust (3,) the gust velocity; noise (K, 2 n, 6), gust_noise (K, 3), drop_u
    (K, 2 n) the random numbers of the chunk that starts at sample ``chunk_start`` (row
    k - chunk_start; empty when the matching disturbance is off). pairs, cross: the pair lists
    of the law and the gaps; with an interaction radius they hold the pairs within R + skin of
    ``reference`` (12 n,), and it returns (REBUILD, k, t_k) before sample k once the true or
    the measured state has a body (skin / 2)^2 = ``move_limit`` or more from there (nothing of
    sample k done yet).

    The delay is delay_samples + delay_fraction samples. A whole number (delay_fraction = 0):
    the command computed at t_k arrives at t_{k + delay_samples}, through buffer
    (delay_samples + 1, 2 n, 3) (commands in flight). With a fraction f in (0, 1), the command
    applied from t_k is computed from the state at t_k - delay, which lies in the interval
    starting at t_j, j = k - delay_samples - 1: the exact solution from history_x[j % slots]
    (12 n,) under history_f[j % slots] (2 n, 3) for (1 - f) h (``slots`` = delay_samples + 2
    rows of past interval starts and forcings); zero command until t_k - delay >= 0.

    Platforms with their own motion (``motion.own[i]``) are set to their track at every
    sample and driven over the interval by the track's acceleration there (their law command
    is dropped); with the relative law their UAV's feed-forward is the track's acceleration.
    In touchdown mode (``deck.touchdown``) each pair goes through the phases of
    :mod:`~uavland.solvers.touchdown`; a deck crossing inside an interval is located exactly,
    and a soft touchdown holds the UAV on its deck for the rest of the run.

    Sample k is recorded in row ``_row(k, head, stride)`` (if any): Y the state at t_k,
    A the command applied from t_k, rate_fix dL/dt at t_k+ minus the continuous closed loop's
    there. Every sample, command and interval goes into ``track``
    (:mod:`~uavland.solvers.tracking`) whether recorded or not. Returns (status,
    last k, t reached); on a contact or a failed touchdown x is the state there.
    """
    code, args, pairs, cut, delta, held, reference, move_limit = law
    rp, rv, eta, oc, ro, cross = geometry
    inv_ratio, kd, drag, wind_mean, gust_phi, gust_step, pos_std, vel_std = plant
    amax, delay_samples, delay_fraction, dropout = link
    buffer, history_x, history_f, applied, gust = state
    noise, gust_noise, drop_u = draws
    Y, A, rate_fix, head, stride, P = record
    touch, deck_radius, max_offset, limits, descent, quiet, stop = deck
    own, tracks, track_t0, track_dt = motion
    phase, held_offset, touchdowns = landing
    quads, q_vehicle, q_control, max_saturation, cars_on, car = plants
    S, S_next, rep_q, cars, cars_next, rep_c, plant_report, car_accel, _ = plant_state
    plants_on = quads or cars_on
    deck_accel = np.zeros((n, 3))
    sensed = estimation.on
    tracking = np.ones(n, dtype=np.bool_)
    xv = np.empty_like(x)
    view_cmd = np.empty((2 * n, 3))
    wind_row = np.empty((1, 3))
    now9 = np.empty(9)
    m = 2 * n
    command = np.empty((m, 3))
    true_law = np.empty((m, 3))
    forcing = np.empty((m, 3))
    kd_eff = kd.copy()
    xm = np.empty_like(x)
    nxt = np.empty_like(x)
    xdot = np.empty_like(x)
    work = force_with_work(n)
    reach_of = np.empty(m)
    noisy = noise.shape[0] > 0
    fractional = delay_fraction > 0.0
    slots = delay_samples + 1
    past = history_x.shape[0]
    pairs_u = pairs[UAV]
    pairs_v = pairs[PLATFORM]
    moving = False
    for i in range(n):
        moving = moving or own[i]
    special = touch or moving or plants_on or sensed
    normals = np.zeros((n, 3))
    att = np.zeros((n, 3))
    heave = np.zeros(n)
    known_accel = np.zeros((n, 3))
    row15 = np.empty(15)
    rim = np.empty(n)
    for i in range(n):
        normals[i, 2] = 1.0
        rim[i] = deck_radius[i] + rp[i]
    L = 0.0
    cut_lists = move_limit < np.inf
    for k in range(k0, k1):
        j = k - chunk_start
        t_k = k * h
        tau = min((k + 1) * h, t_end) - t_k
        if special:
            _set_platforms(x, n, t_k, own, tracks, track_t0, track_dt, row15, normals, att,
                           heave, known_accel, phase, held_offset)  # fmt: skip
        # the safety filter / decentralised views (hook.on): the law's commands of sample k go
        # to Python (FILTER), which writes back what to send (saturated) and resumes at k
        resumed = hook.on and hook.k[0] == k
        if resumed:
            measured = hook.scalars[1] > 0.0
            L = hook.scalars[0]
            command[:] = hook.command
            true_law[:] = hook.true_law
        else:
            # measure (sensor noise) and evaluate the law
            measured = True
            if fractional:
                src = k - delay_samples - 1  # t_k - delay lies in [t_src, t_src + h)
                measured = src >= 0
                if measured:
                    row = src % past
                    propagate(history_x[row], n, history_f[row], kd, (1.0 - delay_fraction) * h, xm)
            else:
                xm[:] = x
            if noisy and measured:
                for b in range(m):
                    at = _body_base(b, n)
                    for a in range(3):
                        xm[at + a] += pos_std[b] * noise[j, b, a]
                        xm[at + 3 + a] += vel_std[b] * noise[j, b, 3 + a]
            if cut_lists and (
                max_move2(x, reference) >= move_limit
                or (measured and max_move2(xm, reference) >= move_limit)
            ):
                return REBUILD, k, t_k
            if measured:
                L = _law(xm, n, code, args, pairs, cut, delta, xdot, command, held, work)
            if sensed and measured:
                _estimated_commands(x, xm, xv, n, t_k, j, estimation, tracking, known_accel, own,
                                    code, args, pairs, cut, delta, held, xdot, work, view_cmd,
                                    command, h)  # fmt: skip
            if noisy or fractional:
                L = _law(x, n, code, args, pairs, cut, delta, xdot, true_law, held, work)
            else:
                true_law[:] = command
            if special and measured:
                _landing_commands(xm, n, t_k, code, command, own, known_accel, cars_on,
                                  car_accel, deck_accel, phase, normals, att, heave, rp, rv, rim,
                                  descent, quiet, touchdowns, touch, sensed, estimation.est,
                                  estimation.own_est, tracking)  # fmt: skip
            if hook.on and measured:
                hook.k[0] = k
                hook.command[:] = command
                hook.true_law[:] = true_law
                hook.state[:] = xm
                hook.scalars[0] = L
                hook.scalars[1] = 1.0
                return FILTER, k, t_k
            if measured:
                for b in range(m):  # saturation: clip the magnitude, keep the direction
                    if b >= n and own[b - n]:
                        continue
                    norm = np.sqrt(command[b, 0] ** 2 + command[b, 1] ** 2 + command[b, 2] ** 2)
                    if norm > amax[b]:
                        for a in range(3):
                            command[b, a] *= amax[b] / norm
        # the link: delay (a ring of slots) and dropout (a lost sample keeps the last command)
        arrives = measured
        if not fractional:
            buffer[k % slots] = command
            arrives = k >= delay_samples
            if arrives:
                command[:] = buffer[(k - delay_samples) % slots]
        if arrives:
            for b in range(m):
                if dropout > 0.0 and drop_u[j, b] < dropout:
                    continue
                for a in range(3):
                    applied[b, a] = command[b, a]
        # the plant over [t_k, t_k + tau]
        for b in range(m):
            for a in range(3):
                forcing[b, a] = applied[b, a] * inv_ratio[b]
                if b < n:
                    forcing[b, a] += drag * (wind_mean[a] + gust[a])
        if special:
            _carried(n, own, known_accel, phase, kd, kd_eff, applied, forcing)
        if fractional:
            history_x[k % past] = x
            history_f[k % past] = forcing
        r = _row(k, head, stride)
        if r >= 0:  # dL/dt's sampling term, for the recorded rows only
            fix = 0.0
            for b in range(m):
                base = _body_base(b, n) + 3
                now = b < n and quads and phase[b] != tdk.LANDED  # a quadrotor's dv/dt now
                if now:
                    translational_state(S[b], q_vehicle, now9)
                for a in range(3):
                    v = x[base + a]
                    acc = now9[6 + a] if now else forcing[b, a] - kd_eff[b] * v
                    fix += v * (acc - true_law[b, a])
            Y[r] = x
            rate_fix[r] = fix
            A[r] = applied
            if P.shape[0] > 0:
                pl.plant_row(n, quads, S, q_vehicle, cars_on, cars, own, phase, P[r])
        if touch:
            for i in range(n):
                if phase[i] != tdk.APPROACH:
                    tr.landing_phase(track, t_k)
        tr.observe(x, k, t_k, L, n, rp, rv, eta, oc, ro, pairs_u, pairs_v, cross, track)
        t_in = 0.0
        first = True
        while True:
            rest = tau - t_in
            if plants_on:
                for a in range(3):
                    wind_row[0, a] = wind_mean[a] + gust[a]
                failed = _fly(x, n, rest, applied, wind_row, plants, plant_state, own, phase,
                              forcing, kd_eff)  # fmt: skip
                if failed >= 0:
                    return PLANT_FAILED, k, t_k + t_in
            t_hit = _earliest_contact(x, n, forcing, kd_eff, rest, rp, rv, eta, oc, ro, reach_of)
            event = CONTACT if t_hit >= 0.0 else RUNNING
            who = -1
            if touch:
                window = rest if t_hit < 0.0 else t_hit
                t_deck, who = tdk.earliest_deck(x, n, forcing, kd_eff, window, rp, rv, phase,
                                                normals, rim)  # fmt: skip
                if t_deck >= 0.0:
                    t_hit, event = t_deck, DECK
            span = rest if t_hit < 0.0 else t_hit
            if plants_on and event == DECK and span < rest:  # the plants flown to the event only
                _fly(x, n, span, applied, wind_row, plants, plant_state, own, phase, forcing,
                     kd_eff)  # fmt: skip
            if first:
                tr.landing_segments(track, k, x, forcing, n, t_k, span)
                first = False
            tr.hold(applied, span, track)
            propagate(x, n, forcing, kd_eff, span, nxt)
            tr.interval_end(x, nxt, forcing, n, t_k + t_in, span, k + 1, rp, rv, track)
            x[:] = nxt
            if plants_on and event != CONTACT:
                held_full = plant_commit(x, n, span, plants, plant_state, own, phase)
                if cars_on:
                    for i in range(n):
                        for a in range(3):
                            car_accel[i, a] = forcing[n + i, a]
                if held_full >= 0 and event == RUNNING:
                    return PLANT_SATURATED, k, t_k + t_in + span
            t_in += span
            if event == CONTACT:
                return CONTACT, k, t_k + t_in
            if event != DECK:
                break
            tilt = tilt_angle(S[who]) if quads else 0.0
            kind = tdk.classify_touchdown(
                x, n, who, normals[who], att[who], heave[who], deck_radius[who],
                max_offset[who], limits, quiet, tilt, touchdowns[who],
            )  # fmt: skip
            touchdowns[who, tdk.R_TIME] = t_k + t_in
            if kind == tdk.HARD:
                return HARD_LANDING, k, t_k + t_in
            if kind == tdk.MISSED:
                return MISSED_DECK, k, t_k + t_in
            _land(x, n, who, phase, held_offset, applied, forcing, kd_eff)
            tr.landing_phase(track, t_k + t_in)
            if stop and _all_landed(phase, n):
                return ALL_LANDED, k, t_k + t_in
            if t_in >= tau:
                break
        if sensed:
            for b in range(m):
                for a in range(3):
                    estimation.held[b, a] = forcing[b, a] - kd_eff[b] * x[_body_base(b, n) + 3 + a]
        for i in range(x.shape[0]):
            if not np.isfinite(x[i]):
                return DIVERGED, k, t_k + tau
        if gust_noise.shape[0] > 0:
            for a in range(3):
                gust[a] = gust[a] * gust_phi + gust_step * gust_noise[j, a]
    return RUNNING, k1 - 1, min(k1 * h, t_end)


@jit
def _fly(x, n, tau, command, wind, plants, plant_state, own, phase, forcing, kd_eff):
    """The plants over tau with the held commands: quadrotors and cars to their ends, their
    rows of forcing and kd_eff to the mean acceleration over tau. Returns a failed UAV, or -1."""
    quads, q_vehicle, q_control, _, cars_on, car = plants
    S, S_next, rep_q, cars, cars_next, rep_c, _, _, quad_work = plant_state
    if quads:
        status, who = pl.fly_quads(x, n, tau, command, wind, q_vehicle, q_control, S, S_next,
                                   phase, forcing, kd_eff, rep_q, quad_work)  # fmt: skip
        if status != 0:
            return who
    if cars_on:
        pl.drive_cars(x, n, tau, command, car, cars, cars_next, own, forcing, kd_eff, rep_c)
    return -1


@jit
def plant_commit(x, n, tau, plants, plant_state, own, phase):
    """:func:`~uavland.solvers.plant_loop.commit_plants` of the grouped inputs: the UAV held at
    full thrust too long, or -1."""
    quads, _, _, max_saturation, cars_on, _ = plants
    S, S_next, rep_q, cars, cars_next, rep_c, report, _, _ = plant_state
    return pl.commit_plants(x, n, tau, quads, S, S_next, rep_q, not cars_on, cars, cars_next,
                            rep_c, own, phase, report, max_saturation)  # fmt: skip


@jit
def _set_platforms(x, n, t, own, tracks, t0, dt, row, normals, att, heave, known_accel, phase,
                   held_offset):  # fmt: skip
    """At a sample: every own-motion platform on its track (position, velocity; its normal,
    attitude and acceleration), every deck's vertical speed, every landed UAV on its deck."""
    for i in range(n):
        bp = 12 * i + 6
        if own[i]:
            track_state(tracks[i], t0[i], dt[i], t, row)
            for a in range(3):
                x[bp + a] = row[a]
                x[bp + 3 + a] = row[3 + a]
                known_accel[i, a] = row[6 + a]
                att[i, a] = row[9 + a]
            tdk.deck_normal(att[i], normals[i])
        heave[i] = x[bp + 5]
        if phase[i] == tdk.LANDED:
            bu = 12 * i
            for a in range(3):
                x[bu + a] = x[bp + a] + held_offset[i, a]
                x[bu + 3 + a] = x[bp + 3 + a]


@jit
def _landing_commands(xm, n, t, code, command, own, known_accel, cars_on, car_accel, deck_accel,
                      phase, normals, att, heave, rp, rv, rim, descent, quiet, touchdowns,
                      touch, sensed, est, own_est, tracking):  # fmt: skip
    """The law's commands (2 n, 3) turned into what the vehicles are sent: an own-motion
    platform's is its track's acceleration (and under the relative law its UAV's feed-forward
    is that acceleration, not the law's platform command); in touchdown mode the phases are
    updated and a UAV aligning or descending gets its landing command, whose feed-forward is
    its deck's acceleration as the UAV knows it (deck_accel (n, 3): an own-motion platform's
    track's, a car's over the last interval, else the platform's command)."""
    for i in range(n):
        if own[i]:
            if code == 2 and not sensed:  # relative law: the track's acceleration as feed-forward
                for a in range(3):
                    command[i, a] += known_accel[i, a] - command[n + i, a]
            for a in range(3):
                command[n + i, a] = known_accel[i, a]
    if not touch:
        return
    for i in range(n):
        for a in range(3):
            if sensed:
                deck_accel[i, a] = est[i, E_ACC + a]
            elif own[i]:
                deck_accel[i, a] = known_accel[i, a]
            elif cars_on:
                deck_accel[i, a] = car_accel[i, a]
            else:
                deck_accel[i, a] = command[n + i, a]
    view = xm
    if sensed:  # each UAV's view of itself and its platform: its estimates
        view = xm.copy()
        for i in range(n):
            bu, bp = 12 * i, 12 * i + 6
            for a in range(3):
                view[bu + a] = own_est[i, a]
                view[bu + 3 + a] = own_est[i, 3 + a]
                view[bp + a] = est[i, E_POS + a]
                view[bp + 3 + a] = est[i, E_VEL + a]
    tdk.update_phases(view, n, t, phase, normals, att, heave, rp, rv, rim, descent, quiet,
                      touchdowns, tracking)  # fmt: skip
    for i in range(n):
        if phase[i] == tdk.DESCENT:
            tdk.descent_command(view, n, i, normals[i], deck_accel[i], descent, command)
        elif phase[i] == tdk.ALIGN:
            tdk.hold_command(view, n, i, normals[i], deck_accel[i], rp[i], rv[i], descent,
                             command)  # fmt: skip


@jit
def _estimated_commands(x, xm, xv, n, t, row, estimation, tracking, known_accel, own, code,
                        args, pairs, cut, delta, held, xdot, work, view_cmd, command,
                        h):  # fmt: skip
    """Each UAV's command from what it knows (``sensing:``): its own state as its navigation
    filter has it and its platform as its platform filter estimates it (the other bodies as
    measured), one law evaluation per UAV on that view; under the relative law the feed-forward
    of an own-motion platform is the estimate's acceleration. Updates the filters (from the true
    kinematics), ``tracking`` (n,) and the error sums."""
    (_, sp, ss, dn, du, ring, out, own_par, own_draws, own_err, own_est, fp, fv, fm, win, fs,
     est, decisions, held_accel, stats) = estimation  # fmt: skip
    uav_kin = np.empty((3, 3))
    plat_kin = np.empty((3, 3))
    for i in range(n):
        bu, bp = 12 * i, 12 * i + 6
        for a in range(3):
            uav_kin[0, a] = x[bu + a]
            uav_kin[1, a] = x[bu + 3 + a]
            uav_kin[2, a] = held_accel[i, a]
            plat_kin[0, a] = x[bp + a]
            plat_kin[1, a] = x[bp + 3 + a]
            plat_kin[2, a] = held_accel[n + i, a]
        status = sense_and_estimate(i, row, t, uav_kin, plat_kin, plat_kin, sp, ss, dn, du, ring,
                                    out, own_par, own_draws, own_err, own_est, fp, fv, fm, win,
                                    fs, est, decisions)  # fmt: skip
        tracking[i] = status == TRACKING
        xv[:] = xm
        for a in range(3):
            xv[bu + a] = own_est[i, a]
            xv[bu + 3 + a] = own_est[i, 3 + a]
            xv[bp + a] = est[i, E_POS + a]
            xv[bp + 3 + a] = est[i, E_VEL + a]
        _law(xv, n, code, args, pairs, cut, delta, xdot, view_cmd, held, work)
        for a in range(3):
            command[i, a] = view_cmd[i, a]
            if own[i] and code == 2:
                command[i, a] += est[i, E_ACC + a] - view_cmd[n + i, a]
        e_p = 0.0
        e_v = 0.0
        for a in range(3):
            e_p += (est[i, E_POS + a] - x[bp + a]) ** 2
            e_v += (est[i, E_VEL + a] - x[bp + 3 + a]) ** 2
        stats[i, S_POS2] += e_p
        stats[i, S_VEL2] += e_v
        stats[i, S_COUNT] += 1.0
        if tracking[i]:
            if np.isfinite(est[i, E_NEES]):
                stats[i, S_NEES] += est[i, E_NEES]
                stats[i, S_TRACKED] += 1.0
        else:
            stats[i, S_BLIND] += h


@jit
def _carried(n, own, known_accel, phase, kd, kd_eff, applied, forcing):
    """The forcing and damping of the interval for the bodies the law does not drive: an
    own-motion platform follows its track's acceleration (no damping); a landed UAV moves with
    its platform (no command of its own, no wind)."""
    for i in range(n):
        p = n + i
        kd_eff[p] = kd[p]
        if own[i]:
            kd_eff[p] = 0.0
            for a in range(3):
                applied[p, a] = known_accel[i, a]
                forcing[p, a] = known_accel[i, a]
        kd_eff[i] = kd[i]
        if phase[i] == tdk.LANDED:
            kd_eff[i] = kd_eff[p]
            for a in range(3):
                applied[i, a] = 0.0
                forcing[i, a] = forcing[p, a]


@jit
def _all_landed(phase, n):
    """Every pair's UAV held on its deck."""
    for i in range(n):
        if phase[i] != tdk.LANDED:
            return False
    return True


@jit
def _land(x, n, i, phase, held_offset, applied, forcing, kd_eff):
    """Pair i touched down softly at state x: hold its UAV where it touched, at its platform's
    velocity, moving with it for the rest of the interval and the run."""
    bu, bp = 12 * i, 12 * i + 6
    phase[i] = tdk.LANDED
    for a in range(3):
        held_offset[i, a] = x[bu + a] - x[bp + a]
        x[bu + 3 + a] = x[bp + 3 + a]
        applied[i, a] = 0.0
        forcing[i, a] = forcing[n + i, a]
    kd_eff[i] = kd_eff[n + i]


@jit
def observe_final(x, index, t, n, law, cross, track):
    """The final state x at time t (after the last interval) into ``track``."""
    code, args, pairs, cut, delta, held, _, _ = law
    xdot = np.empty_like(x)
    acc = np.empty((2 * n, 3))
    L = _law(x, n, code, args, pairs, cut, delta, xdot, acc, held, force_with_work(n))
    rp, rv, eta, oc, ro = args[0], args[1], args[3], args[4], args[5]
    tr.observe(x, index, t, L, n, rp, rv, eta, oc, ro, pairs[UAV], pairs[PLATFORM], cross, track)


@jit
def law_rows(Y, n, code, args, pairs, cut, delta, held):
    """The law's commanded acceleration (T, 2 n, 3) at every state row of Y (T, 12 n); held:
    the platforms' z command zero (``platform_motion: planar``)."""
    T = Y.shape[0]
    out = np.empty((T, 2 * n, 3))
    xdot = np.empty(Y.shape[1])
    acc = np.empty((2 * n, 3))
    work = force_with_work(n)
    for k in range(T):
        _law(Y[k], n, code, args, pairs, cut, delta, xdot, acc, held, work)
        out[k] = acc
    return out
