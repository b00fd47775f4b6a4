"""Figures of a closed-loop run on vehicle dynamics (``plant:`` beyond the point mass).

Drawn from ``Result.plant_rows`` (T, 2 n, w) (:func:`uavland.solvers.plant_loop.plant_row`)
only: a quadrotor UAV's attitude (tilt against the plant's tilt limit; roll and pitch where the
run recorded them) and its thrust and rotor speeds as fractions of their maxima; a car
platform's steering angle and speed against its limits. :func:`plant_figure_names` lists the
ones a run has: none for a point-mass run. Each maker takes the figure helpers of
:mod:`uavland.output.plotting.figures` (a new figure, a time axis, the shared style), which
draws them as ``ResultPlotter`` methods.
"""

from __future__ import annotations

import math

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

from uavland.output.plotting.scene import PAIR_COLOURS, pair_colour

__all__ = ["PLANT_FIGURES", "plant_figure_names", "attitude", "thrust", "steering"]

# File stem -> (ResultPlotter method, report title); which of them a run has: plant_figure_names
PLANT_FIGURES = {
    "plant_attitude": ("plant_attitude", "Quadrotor attitude: tilt against the tilt limit"),
    "plant_thrust": ("plant_thrust", "Quadrotor thrust and rotor speeds against their maxima"),
    "car_steering": ("car_steering", "Car steering angle and speed against their limits"),
}
# the recorded row's columns (the ROW_ constants of uavland.solvers.plant_loop)
_TILT, _THRUST, _ROTOR, _ROLL, _PITCH = range(5)
_STEER, _SPEED = 0, 1


def plant_figure_names(result) -> dict[str, tuple[str, dict]]:
    """The plant figures of ``result`` as :data:`~uavland.output.plotting.FIGURE_NAMES` entries:
    attitude and thrust for quadrotor UAVs, steering for cars; {} without plant rows."""
    if getattr(result, "plant_rows", None) is None:
        return {}
    plant = result.scenario.plant
    stems = []
    if plant.uav.model == "quadrotor":
        stems += ["plant_attitude", "plant_thrust"]
    if plant.platform.model == "car":
        stems.append("car_steering")
    return {stem: (PLANT_FIGURES[stem][0], {}) for stem in stems}


def _flying(rows: np.ndarray) -> np.ndarray:
    """(T, n) bool: the UAV's plant flies (a landed UAV rides its deck: its row is zero)."""
    return np.any(rows[:, :, :3] != 0.0, axis=-1)


def _label(kind: str, i: int, n: int) -> str | None:
    return f"{kind} {i}" if n <= len(PAIR_COLOURS) else None


def attitude(result, new_figure, time_axis, style: dict) -> Figure:
    """Tilt of each quadrotor UAV (deg) against time with the tilt limit; roll and pitch (deg)
    in a second panel where the run recorded them."""

    r, n = result, result.n
    rows = r.plant_rows[:, :n]
    fly = _flying(rows)
    wide = rows.shape[-1] > _PITCH
    limit = r.scenario.plant.uav.max_tilt
    with mpl.rc_context(style):
        fig = new_figure(7.0, 5.6 if wide else 3.6)
        axes = fig.subplots(2, 1, sharex=True) if wide else [fig.subplots()]
        ax = axes[0]
        for i in range(n):
            tilt = np.where(fly[:, i], np.degrees(rows[:, i, _TILT]), np.nan)
            ax.plot(r.t, tilt, color=pair_colour(i), lw=1.2, label=_label("uav", i, n))
        ax.axhline(limit, color="k", ls="--", lw=1.0, label=f"tilt limit {limit:g} deg")
        peak = np.degrees(np.max(rows[:, :, _TILT], initial=0.0))
        ax.set_ylabel("tilt (deg)")
        ax.set_title(f"(a) tilt of the body z axis (peak {peak:.3g} deg)")
        if wide:
            ax_rp = axes[1]
            for i in range(n):
                for col, ls, name in ((_ROLL, "-", "roll"), (_PITCH, "--", "pitch")):
                    angle = np.where(fly[:, i], np.degrees(rows[:, i, col]), np.nan)
                    label = f"uav {i} {name}" if n <= 4 else None
                    ax_rp.plot(r.t, angle, color=pair_colour(i), ls=ls, lw=1.0, label=label)
            ax_rp.set_ylabel("angle (deg)")
            ax_rp.set_title("(b) roll (solid) and pitch (dashed), Z-Y-X Euler angles")
            ax_rp.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        else:
            ax.set_title(ax.get_title() + "; roll and pitch not recorded by this run")
        time_axis(axes[-1], r, True)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return fig


def thrust(result, new_figure, time_axis, style: dict) -> Figure:
    """Collective thrust and the fastest rotor of each quadrotor UAV as fractions of their
    maxima (all rotors at rotor_speed_max) against time, with hover and the limit; the time at
    the thrust limit from the run's plant report in the title."""
    from uavland.plants.quadrotor import NUM_ROTORS
    from uavland.solvers import plant_loop as pl

    r, n = result, result.n
    rows = r.plant_rows[:, :n]
    fly = _flying(rows)
    params = r.scenario.plant.uav.quadrotor_params()
    hover = params.mass * params.g / (NUM_ROTORS * params.k_eta * params.rotor_speed_max**2)
    summary = getattr(r, "sample_summary", None)
    report = getattr(summary, "plant_report", None)
    with mpl.rc_context(style):
        fig = new_figure(7.0, 5.6)
        ax_t, ax_w = fig.subplots(2, 1, sharex=True)
        for i in range(n):
            for ax, col in ((ax_t, _THRUST), (ax_w, _ROTOR)):
                value = np.where(fly[:, i], rows[:, i, col], np.nan)
                ax.plot(r.t, value, color=pair_colour(i), lw=1.1, label=_label("uav", i, n))
        ax_t.axhline(hover, color="k", ls=":", lw=1.0, label=f"hover {hover:.3g}")
        ax_w.axhline(math.sqrt(hover), color="k", ls=":", lw=1.0, label="hover")
        for ax in (ax_t, ax_w):
            ax.axhline(1.0, color="k", ls="--", lw=1.0, label="limit")
            ax.set_ylim(0.0, 1.05)
        at_limit = ""
        if report is not None:
            worst = float(np.max(report[:n, pl.Q_T_THRUST], initial=0.0))
            rotor = float(np.max(report[:n, pl.Q_T_ROTOR], initial=0.0))
            at_limit = f"; at the thrust limit {worst:.3g} s, a rotor clipped {rotor:.3g} s"
        ax_t.set_ylabel("thrust / max thrust")
        ax_t.set_title(f"(a) collective thrust{at_limit}")
        ax_w.set_ylabel("rotor speed / max")
        ax_w.set_title(f"(b) fastest rotor ({r.scenario.plant.uav.vehicle_name})")
        time_axis(ax_w, r, True)
        ax_t.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return fig


def steering(result, new_figure, time_axis, style: dict) -> Figure:
    """Steering angle (deg) and speed (m/s) of each car platform against time, with the car's
    angle and speed limits; the time it could not follow the law's lateral command in the
    title."""
    from uavland.solvers import plant_loop as pl

    r, n = result, result.n
    rows = r.plant_rows[:, n:]
    car = r.scenario.plant.platform.car
    summary = getattr(r, "sample_summary", None)
    report = getattr(summary, "plant_report", None)
    with mpl.rc_context(style):
        fig = new_figure(7.0, 5.6)
        ax_s, ax_v = fig.subplots(2, 1, sharex=True)
        for i in range(n):
            label = _label("platform", i, n)
            steer_i = np.degrees(rows[:, i, _STEER])
            ax_s.plot(r.t, steer_i, color=pair_colour(i), lw=1.1, label=label)
            ax_v.plot(r.t, rows[:, i, _SPEED], color=pair_colour(i), lw=1.1, label=label)
        steer = math.degrees(car.max_steer)
        ax_s.axhline(steer, color="k", ls="--", lw=1.0, label=f"limit ±{steer:.3g} deg")
        ax_s.axhline(-steer, color="k", ls="--", lw=1.0)
        speed_label = f"limit {car.max_speed:g} m/s"
        ax_v.axhline(car.max_speed, color="k", ls="--", lw=1.0, label=speed_label)
        missed = ""
        if report is not None:
            lateral = float(np.max(report[n:, pl.C_T_LATERAL], initial=0.0))
            missed = f"; lateral command not followed for up to {lateral:.3g} s"
        ax_s.set_ylabel("steering angle (deg)")
        ax_s.set_title(f"(a) steering angle{missed}")
        ax_v.set_ylabel("speed (m/s)")
        ax_v.set_title("(b) speed")
        time_axis(ax_v, r, True)
        ax_s.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return fig
