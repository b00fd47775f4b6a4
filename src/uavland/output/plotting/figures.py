"""Matplotlib figures of one run: the paper's Figures 1 and 2 and three diagnostics.

Figures are built as :class:`matplotlib.figure.Figure` objects directly (no ``pyplot``), so they
render with the Agg canvas, never open a window and never touch pyplot's global state. In
Jupyter they display like any Figure. Everything is drawn from the arrays stored in the
:class:`uavland.Result`; nothing is re-simulated.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib import patheffects
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from uavland.output.plotting import plant_figures
from uavland.output.plotting.scene import (
    BREAKDOWN_LABELS,
    BREAKDOWN_STYLE,
    CLEARANCE_LABELS,
    OBSTACLE_COLOUR,
    PAIR_COLOURS,
    TARGET_COLOUR,
    WALL_COLOUR,
    atomic_write,
    box_edges,
    pair_colour,
    positions_at,
    tint,
    unit_sphere,
)

__all__ = ["ResultPlotter", "write_figures", "FIGURE_NAMES", "figure_names", "figure_png"]

PAPER_TIMES = (0.0, 40.0, 410.0, 2200.0)
_FEW_PAIRS = 4  # up to this many pairs, Figure 1 names every pair in its legend and labels

# Style shared by every figure: sizes chosen so a 7-inch-wide figure stays readable when a
# journal prints it at column or page width.
_STYLE = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
}

# Figure 1 is 10 inches wide and is printed at about 7: larger type keeps it readable.
_STYLE_WIDE = {
    **_STYLE,
    "font.size": 11,
    "axes.titlesize": 12,
    "axes.labelsize": 11,
    "legend.fontsize": 10,
    "xtick.labelsize": 10,
    "ytick.labelsize": 10,
}

# File stem -> ResultPlotter method (and its keyword arguments) used by write_figures.
FIGURE_NAMES: dict[str, tuple[str, dict]] = {
    "figure1_trajectories": ("paper_figure1", {}),
    "figure2_lyapunov": ("lyapunov", {}),
    "figure2_lyapunov_logtime": ("lyapunov", {"log_time": True}),
    "landing_error": ("landing_error", {}),
    "clearance": ("clearance", {}),
    "lyapunov_breakdown": ("breakdown", {}),
    "envelope": ("envelope", {}),
}


# The figure files' resolution; the report embeds the same PNGs (a run folder renders each once).
FIGURE_DPI = 200


def figure_names(result) -> dict[str, tuple[str, dict]]:
    """:data:`FIGURE_NAMES` and, for a run on vehicle dynamics, its plant figures."""
    return {**FIGURE_NAMES, **plant_figures.plant_figure_names(result)}


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _time_axis(ax, result, log_time: bool) -> None:
    """Label a time axis; log_time gives a symlog axis, linear below 1 s, so t = 0 stays."""
    ax.set_xlabel("time t (s)")
    if log_time:
        ax.set_xscale("symlog", linthresh=1.0, linscale=0.5)
        ax.set_xlim(0.0, max(result.t_final, 1.0))
    else:
        ax.set_xlim(0.0, result.t_final)


def _clip_times(result, times: Sequence[float]) -> list[float]:
    """Snapshot times clipped to [0, t_final], sorted, duplicates removed."""
    clipped = sorted({float(np.clip(t, result.t[0], result.t_final)) for t in times})
    if not clipped:
        raise ValueError("times: give at least one snapshot time")
    return clipped


def _fmt_time(t: float) -> str:
    return f"{t:.0f}" if abs(t - round(t)) < 0.05 else f"{t:.1f}"


class ResultPlotter:
    """Figure makers for one :class:`uavland.Result`; ``result.plot`` returns one.

    Every method returns a new :class:`matplotlib.figure.Figure` (Agg canvas attached).
    """

    def __init__(self, result):
        self.result = result

    # -- Figure 1 ------------------------------------------------------------------------
    def paper_figure1(self, times: Sequence[float] = PAPER_TIMES) -> Figure:
        """Figure 1 of the paper: default 3-D view, bird's-eye (x-y) and front (x-z) views.

        Each view shows the workspace box, the obstacles (spheres / circles), the target
        spheres, every UAV path (solid) and platform path (dashed) in one colour per pair, and
        the bodies at their true radii at the snapshot ``times`` (s; clipped to the run's end,
        so a run stopped early shows its last state). Axes in metres, equal scales.
        """
        r = self.result
        times = _clip_times(r, times)
        with mpl.rc_context(_STYLE_WIDE):
            fig = _new_figure(10.0, 7.6)
            grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.0), height_ratios=(1.0, 0.86))
            ax3 = fig.add_subplot(grid[0, 0], projection="3d")
            ax_xy = fig.add_subplot(grid[0, 1])
            ax_xz = fig.add_subplot(grid[1, 0])
            ax_leg = fig.add_subplot(grid[1, 1])
            self._draw_3d(ax3, times)
            self._draw_2d(ax_xy, times, (0, 1))
            self._draw_2d(ax_xz, times, (0, 2))
            ax3.set_title("(a) default view")
            ax_xy.set_title("(b) bird's-eye view (x-y)")
            ax_xz.set_title("(c) front view (x-z)")
            self._legend_panel(ax_leg, times)
            fig.suptitle(f"Trajectories: {r.scenario.name}, {r.status.value}", fontsize=13)
        return fig

    def _legend_panel(self, ax, times: list[float]) -> None:
        r = self.result
        ax.set_axis_off()
        handles = []
        if r.n <= _FEW_PAIRS:
            for i in range(r.n):
                c = pair_colour(i)
                handles.append(Line2D([], [], color=c, lw=1.6, label=f"UAV {i} path"))
                handles.append(Line2D([], [], color=c, lw=1.4, ls="--", label=f"platform {i} path"))
        else:  # many pairs: one entry per colour, and the line styles once
            handles.append(Line2D([], [], color="#555555", lw=1.6, label="UAV path"))
            handles.append(Line2D([], [], color="#555555", lw=1.4, ls="--", label="platform path"))
            colours = min(r.n, len(PAIR_COLOURS))
            for i in range(colours):
                handles.append(Patch(fc=pair_colour(i), label=f"pair {i}"))
        handles += [
            Line2D(
                [], [], ls="", marker="o", ms=5, mfc="#555555", mec="k", label="UAV (true size)"
            ),
            Line2D(
                [],
                [],
                ls="",
                marker="o",
                ms=9,
                mfc="white",
                mec="#555555",
                mew=1.4,
                label="platform (true size)",
            ),
            Patch(fc=OBSTACLE_COLOUR, alpha=0.45, ec="k", label="obstacle"),
            Patch(fc=TARGET_COLOUR, alpha=0.35, ec=TARGET_COLOUR, label="target sphere"),
            Line2D([], [], color=WALL_COLOUR, lw=0.8, label="workspace boundary"),
        ]
        ncol = 2 if len(handles) <= 14 else 3
        leg = ax.legend(handles=handles, loc="upper center", ncol=ncol, frameon=False)
        leg.set_in_layout(False)
        snap = ", ".join(_fmt_time(t) for t in times)
        m = r.metrics
        if r.n <= 3:
            landed = "; ".join(
                f"pair {p.pair}: "
                + (f"landed at t = {p.landing_time:.0f} s" if p.landed else "not landed")
                for p in m.pairs
            )
        else:
            times_landed = [p.landing_time for p in m.pairs if p.landed]
            landed = f"{len(times_landed)} of {r.n} pairs landed"
            if times_landed:
                landed += f", the last at t = {max(times_landed):.0f} s"
        who = "the UAVs" if r.n <= _FEW_PAIRS else "UAV 1"
        if r.n > len(PAIR_COLOURS):
            landed = f"Colours repeat every {len(PAIR_COLOURS)} pairs.\n" + landed
        text = ax.text(
            0.5,
            0.44,
            f"Bodies drawn at t = {snap} s\n(grey numbers beside {who} give the time).\n"
            f"{landed}.\nL: {m.lyapunov_initial:.4g} -> {m.lyapunov_final:.4g}",
            transform=ax.transAxes,
            ha="center",
            va="top",
            fontsize=10,
            linespacing=1.4,
        )
        text.set_in_layout(False)

    def _draw_2d(self, ax, times: list[float], axes: tuple[int, int]) -> None:
        r = self.result
        p = r.scenario.params
        a, b = axes
        names = "xyz"
        eta = p.workspace
        ax.add_patch(
            mpl.patches.Rectangle((0, 0), eta[a], eta[b], fill=False, ec=WALL_COLOUR, lw=0.8)
        )
        for centre, radius in zip(p.obstacle_center, p.obstacle_radius, strict=True):
            ax.add_patch(Circle((centre[a], centre[b]), radius, fc=OBSTACLE_COLOUR, alpha=0.45))
            ax.add_patch(Circle((centre[a], centre[b]), radius, fill=False, ec="k", lw=0.6))
        for centre, radius in zip(p.target, p.target_radius, strict=True):
            ax.add_patch(
                Circle((centre[a], centre[b]), radius, fc=TARGET_COLOUR, alpha=0.35, ec="none")
            )
            # The outline goes above the platforms, which cover the target once they arrive.
            ax.add_patch(
                Circle(
                    (centre[a], centre[b]),
                    radius,
                    fill=False,
                    ec=TARGET_COLOUR,
                    lw=1.0,
                    ls=(0, (2, 1)),
                    zorder=4.5,
                )
            )
        for i in range(r.n):
            c = pair_colour(i)
            ax.plot(r.uav_pos[:, i, a], r.uav_pos[:, i, b], color=c, lw=1.4, zorder=3)
            ax.plot(
                r.platform_pos[:, i, a], r.platform_pos[:, i, b], color=c, lw=1.2, ls="--", zorder=3
            )
        uav, plat = positions_at(r, np.asarray(times))
        labelled: list[tuple[str, float, float]] = []
        near = 0.06 * float(max(eta[a], eta[b]))
        for k, t in enumerate(times):
            for i in range(r.n):
                c = pair_colour(i)
                ax.add_patch(
                    Circle(
                        (plat[k, i, a], plat[k, i, b]),
                        p.platform_radius[i],
                        fc="white",
                        ec=c,
                        lw=1.2,
                        alpha=0.9,
                        zorder=4,
                    )
                )
                ax.add_patch(
                    Circle(
                        (uav[k, i, a], uav[k, i, b]),
                        p.uav_radius[i],
                        fc=c,
                        ec="k",
                        lw=0.5,
                        zorder=5,
                    )
                )
                # Label each snapshot beside the UAV, once where several UAVs share a spot;
                # with many pairs, only beside UAV 1.
                text, u, v = _fmt_time(t), uav[k, i, a], uav[k, i, b]
                if i > 0 and r.n > _FEW_PAIRS:
                    continue
                if any(s == text and np.hypot(u - x, v - y) < near for s, x, y in labelled):
                    continue
                labelled.append((text, u, v))
                ax.annotate(
                    text,
                    (uav[k, i, a], uav[k, i, b]),
                    xytext=(4, 4),
                    textcoords="offset points",
                    fontsize=8.5,
                    color="#333333",
                    zorder=6,
                    path_effects=[patheffects.withStroke(linewidth=2.5, foreground="white")],
                )
        ax.set_xlim(0, eta[a])
        ax.set_ylim(0, eta[b])
        ax.set_aspect("equal")
        ax.set_xlabel(f"{names[a]} (m)")
        ax.set_ylabel(f"{names[b]} (m)")

    def _draw_3d(self, ax, times: list[float]) -> None:
        r = self.result
        p = r.scenario.params
        eta = p.workspace
        sx, sy, sz = unit_sphere(14, 28)
        small = unit_sphere(8, 16)
        # Workspace box edges.
        for xs, ys, zs in box_edges(eta):
            ax.plot(xs, ys, zs, color=WALL_COLOUR, lw=0.6)
        for centre, radius in zip(p.obstacle_center, p.obstacle_radius, strict=True):
            ax.plot_surface(
                centre[0] + radius * sx,
                centre[1] + radius * sy,
                centre[2] + radius * sz,
                color=OBSTACLE_COLOUR,
                alpha=0.35,
                linewidth=0,
                shade=True,
            )
        for centre, radius in zip(p.target, p.target_radius, strict=True):
            ax.plot_surface(
                centre[0] + radius * small[0],
                centre[1] + radius * small[1],
                centre[2] + radius * small[2],
                color=TARGET_COLOUR,
                alpha=0.35,
                linewidth=0,
            )
        for i in range(r.n):
            c = pair_colour(i)
            ax.plot(*r.uav_pos[:, i, :].T, color=c, lw=1.3)
            ax.plot(*r.platform_pos[:, i, :].T, color=c, lw=1.1, ls="--")
        uav, plat = positions_at(r, np.asarray(times))
        for k in range(len(times)):
            for i in range(r.n):
                c = pair_colour(i)
                rv, rp = p.platform_radius[i], p.uav_radius[i]
                ax.plot_surface(
                    plat[k, i, 0] + rv * small[0],
                    plat[k, i, 1] + rv * small[1],
                    plat[k, i, 2] + rv * small[2],
                    color=tint(c, 0.55),
                    linewidth=0,
                    alpha=0.9,
                )
                ax.plot_surface(
                    uav[k, i, 0] + rp * small[0],
                    uav[k, i, 1] + rp * small[1],
                    uav[k, i, 2] + rp * small[2],
                    color=c,
                    linewidth=0,
                )
        # A 1 m UAV is under a pixel in a 200 m box: a dot at its centre keeps it visible.
        ax.scatter(
            uav[..., 0].ravel(),
            uav[..., 1].ravel(),
            uav[..., 2].ravel(),
            s=9,
            c=[pair_colour(i) for _ in times for i in range(r.n)],
            edgecolors="k",
            linewidths=0.5,
            depthshade=False,
        )
        ax.set_xlim(0, eta[0])
        ax.set_ylim(0, eta[1])
        ax.set_zlim(0, eta[2])
        ax.set_box_aspect(tuple(eta), zoom=0.92)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(mpl.ticker.MaxNLocator(4))
        ax.set_xlabel("x (m)", labelpad=2)
        ax.set_ylabel("y (m)", labelpad=2)
        ax.set_zlabel("z (m)", labelpad=0)
        ax.tick_params(pad=0)

    # -- Figure 2 ------------------------------------------------------------------------
    def lyapunov(self, log_time: bool = False) -> Figure:
        """Figure 2 of the paper: (a) L(t) on a log scale, (b) dL/dt(t).

        dL/dt is the true rate (exact gradient of L dotted with the closed-loop velocity); for
        the "exact" law it equals -sum(delta v^2) and is never positive. ``log_time`` puts
        time on a symlog axis (linear below 1 s) so the fast early phase is visible.
        """
        r = self.result
        with mpl.rc_context(_STYLE):
            fig = _new_figure(7.0, 5.2)
            ax_l, ax_d = fig.subplots(2, 1, sharex=True)
            lyap = np.where(r.lyapunov > 0, r.lyapunov, np.nan)
            ax_l.plot(r.t, lyap, color="k", lw=1.3)
            ax_l.set_yscale("log")
            L = r.lyapunov_function.split(" ")[0]  # "L", or "L_rel" for the relative law
            ax_l.set_ylabel(L)
            ax_l.set_title(
                f"(a) Lyapunov function: {L}(0) = {r.lyapunov[0]:.4g}, "
                f"{L}(end) = {r.lyapunov[-1]:.4g}"
            )
            ax_d.plot(r.t, r.lyapunov_rate, color="#0072B2", lw=1.3, label=f"d{L}/dt")
            ax_d.axhline(0.0, color="k", lw=0.7)
            ax_d.set_ylabel(f"d{L}/dt (per s)")
            ax_d.set_title(
                f"(b) its time derivative d{L}/dt (largest value {np.max(r.lyapunov_rate):.3g})"
            )
            _symlog_rate_axis(ax_d, r.lyapunov_rate)
            _time_axis(ax_d, r, log_time)
            ax_l.set_xlabel("")
        return fig

    # -- diagnostics ----------------------------------------------------------------------
    def landing_error(self, log_time: bool = False) -> Figure:
        """Distance from each UAV to its landing point against time, with the tolerance."""
        r = self.result
        err = r.landing_error
        tol = r.landing.position_tol
        with mpl.rc_context(_STYLE):
            fig = _new_figure(7.0, 3.6)
            ax = fig.subplots()
            for i in range(r.n):
                # Past 8 pairs colours repeat and a legend entry per pair would not fit.
                label = f"pair {i}" if r.n <= len(PAIR_COLOURS) else None
                ax.plot(r.t, err[:, i], color=pair_colour(i), lw=1.3, label=label)
            for pm in r.metrics.pairs:
                if pm.landing_time is not None:
                    ax.axvline(pm.landing_time, color=pair_colour(pm.pair), lw=0.8, ls=":")
            ax.axhline(tol, color="k", lw=0.9, ls="--", label=f"tolerance {tol:g} m")
            ax.set_yscale("log")
            ax.set_ylabel("landing error (m)")
            ax.set_title("Distance from UAV centre to its landing point (dotted: landing time)")
            _time_axis(ax, r, log_time)
            ax.legend(loc="lower left")
        return fig

    def clearance(self, log_time: bool = False) -> Figure:
        """Smallest surface gap of each kind (UAV/platform to wall, obstacle, each other).

        A negative gap would be a contact; the zero line is drawn, and each curve's minimum
        is marked.
        """
        r = self.result
        styles = {
            "uav_wall": ("#0072B2", "-"),
            "uav_obstacle": ("#D55E00", "-"),
            "uav_uav": ("#009E73", "-"),
            "platform_wall": ("#0072B2", "--"),
            "platform_obstacle": ("#D55E00", "--"),
            "platform_platform": ("#009E73", "--"),
            "uav_platform": ("#CC79A7", "-"),
            "uav_own_platform": ("#CC79A7", ":"),
        }
        with mpl.rc_context(_STYLE):
            fig = _new_figure(7.0, 3.8)
            ax = fig.subplots()
            for kind, gap in r.clearance.items():
                if not np.any(np.isfinite(gap)):
                    continue  # e.g. one pair: no UAV-UAV gap
                colour, ls = styles.get(kind, ("k", ":"))
                k = int(np.nanargmin(gap))
                label = f"{CLEARANCE_LABELS.get(kind, kind)} (min {gap[k]:.3g} m)"
                ax.plot(r.t, gap, color=colour, ls=ls, lw=1.2, label=label)
                ax.plot(r.t[k], gap[k], "o", color=colour, ms=3.5)
            ax.axhline(0.0, color="k", lw=1.0)
            ax.set_ylabel("clearance (m)")
            ax.set_title("Smallest surface gap (0 = contact)")
            lo, hi = ax.get_ylim()
            ax.set_ylim(min(lo, -0.05 * hi), hi)
            _time_axis(ax, r, log_time)
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        return fig

    def breakdown(self, log_time: bool = False) -> Figure:
        """Each part of L (attractions and the six avoidance families) against time, log y."""
        r = self.result
        with mpl.rc_context(_STYLE):
            fig = _new_figure(7.0, 3.8)
            ax = fig.subplots()
            ax.plot(
                r.t,
                np.where(r.lyapunov > 0, r.lyapunov, np.nan),
                color="k",
                lw=1.8,
                label="L (total)",
            )
            for part, values in r.breakdown.items():
                colour, ls = BREAKDOWN_STYLE.get(part, ("#999999", ":"))
                positive = np.where(values > 0, values, np.nan)
                label = BREAKDOWN_LABELS.get(part, part)
                ax.plot(r.t, positive, color=colour, lw=1.1, ls=ls, label=label)
            ax.set_yscale("log")
            ax.set_ylabel("contribution to L")
            ax.set_title("Breakdown of the Lyapunov function by term")
            _time_axis(ax, r, log_time)
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        return fig

    def envelope(self) -> Figure:
        """Commanded |a| and speed |v| of every body against time (log axes), with the limits
        of the scenario's ``vehicles:`` section drawn (dashed) where set; time on a symlog
        axis (linear below 1 s) so the t = 0 peak is visible."""
        r, n = self.result, self.result.n
        acc = np.linalg.norm(r.accel, axis=-1)  # (T, 2 n): UAVs, then platforms
        speed = np.linalg.norm(np.concatenate([r.uav_vel, r.platform_vel], axis=1), axis=-1)
        vehicles = r.scenario.vehicles
        with mpl.rc_context(_STYLE):
            fig = _new_figure(7.0, 5.6)
            ax_a, ax_v = fig.subplots(2, 1, sharex=True)
            for kind, ls, first in (("uav", "-", 0), ("platform", "--", n)):
                limits = getattr(vehicles, kind)
                for i in range(n):
                    label = f"{kind} {i}" if n <= len(PAIR_COLOURS) else None
                    for ax, values in ((ax_a, acc), (ax_v, speed)):
                        v = np.where(values[:, first + i] > 0, values[:, first + i], np.nan)
                        ax.plot(r.t, v, color=pair_colour(i), ls=ls, lw=1.1, label=label)
                bounds = ((ax_a, limits.max_accel, "m/s^2"), (ax_v, limits.max_speed, "m/s"))
                for ax, limit, unit in bounds:
                    if limit is not None:
                        text = f"{kind} limit {limit:g} {unit}"
                        ax.axhline(limit, color="k", ls=ls, lw=1.0, label=text)
            axes = ((ax_a, acc, "|commanded a| (m/s^2)"), (ax_v, speed, "|v| (m/s)"))
            for ax, values, name in axes:
                ax.set_yscale("log")
                ax.set_ylabel(name)
                top = float(np.nanmax(values)) if np.any(values > 0) else 1.0
                ax.set_ylim(bottom=1e-6 * top)  # decades below that are rounding noise
            ok = "within the vehicle limits" if r.metrics.envelope_ok else "OVER the limits"
            state = ok if vehicles.limited else "no vehicle limits set"
            ax_a.set_title(f"(a) commanded acceleration ({state})")
            ax_v.set_title("(b) speed (solid: UAVs, dashed: platforms)")
            _time_axis(ax_v, r, True)
            ax_a.set_xlabel("")
            if ax_a.get_legend_handles_labels()[1]:  # no labels: many pairs, no limits set
                ax_a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        return fig

    # -- closed loop on vehicle dynamics (uavland.output.plotting.plant_figures) -----------
    def plant_attitude(self) -> Figure:
        """Quadrotor tilt against its limit; roll and pitch where recorded."""
        return plant_figures.attitude(self.result, _new_figure, _time_axis, _STYLE)

    def plant_thrust(self) -> Figure:
        """Quadrotor collective thrust and fastest rotor against their maxima."""
        return plant_figures.thrust(self.result, _new_figure, _time_axis, _STYLE)

    def car_steering(self) -> Figure:
        """Car steering angle and speed against their limits."""
        return plant_figures.steering(self.result, _new_figure, _time_axis, _STYLE)


def _symlog_rate_axis(ax, rate: np.ndarray) -> None:
    """dL/dt spans many decades: a symlog axis with ticks at 0 and at powers of ten.

    The linear band is 1e-7 of the largest |dL/dt| (rounded to a power of ten); the positive
    side is only as tall as the data needs, since dL/dt <= 0 for the exact law.
    """
    finite = rate[np.isfinite(rate)]
    span = float(np.max(np.abs(finite))) if finite.size else 0.0
    if span == 0:
        return
    lin = 10.0 ** np.floor(np.log10(span * 1e-7))
    ax.set_yscale("symlog", linthresh=lin, linscale=1.0)
    top_exp = int(np.ceil(np.log10(span)))
    low_exp = int(np.log10(lin)) + 1
    every = max(1, (top_exp - low_exp + 1) // 6)
    decades = [10.0**e for e in range(top_exp, low_exp - 1, -every)]
    ticks = [-d for d in decades] + [0.0]
    high = float(np.max(finite))
    if high > lin:
        ticks += [d for d in reversed(decades) if d <= 10 * high]
    ax.set_yticks(ticks)
    ax.set_ylim(-(10.0**top_exp), max(high, 0.0) * 1.5 + lin)


def figure_png(fig: Figure, dpi: int = FIGURE_DPI) -> bytes:
    """The figure as PNG bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def write_figures(
    result, out_dir: Path, formats: Sequence[str] = ("png",), *, dpi: int = FIGURE_DPI
) -> list[Path]:
    """Write every figure of :func:`figure_names` into ``out_dir``, one file per format.

    Formats: "png" (``dpi`` dots per inch) and/or "svg". Each file is written to a temp name
    and renamed, so a reader never sees half a figure. Returns the paths written, in order.
    """
    out_dir = Path(out_dir)
    formats = tuple(formats)
    bad = [f for f in formats if f not in ("png", "svg")]
    if bad or not formats:
        raise ValueError(f"formats: expected 'png' and/or 'svg', got {list(formats)}")
    out_dir.mkdir(parents=True, exist_ok=True)
    plotter = ResultPlotter(result)
    written: list[Path] = []
    for stem, (method, kwargs) in figure_names(result).items():
        fig = getattr(plotter, method)(**kwargs)
        for fmt in formats:
            path = out_dir / f"{stem}.{fmt}"
            atomic_write(path, lambda fh, fmt=fmt, fig=fig: fig.savefig(fh, format=fmt, dpi=dpi))
            written.append(path)
    return written
