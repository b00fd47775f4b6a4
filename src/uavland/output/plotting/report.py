"""``report.html``: one self-contained page per run folder (works offline, from disk).

The page holds plotly.js inline (no network access), an interactive 3-D view of the run with a
time slider and a play button (bodies as spheres at their true radii, centre markers, trails),
the summary table (status, landing times, clearances, L(0) -> L(end)), the scenario as YAML and
every figure of :func:`uavland.output.plotting.figures.figure_names` (the plant figures of a
run on vehicle dynamics included) as an embedded PNG.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import yaml

from uavland.output.plotting.scene import (
    CLEARANCE_LABELS,
    OBSTACLE_COLOUR,
    TARGET_COLOUR,
    WALL_COLOUR,
    atomic_write,
    box_edges,
    frame_times,
    pair_colour,
    positions_at,
    unit_sphere,
)
from uavland.simulation.result import Result

__all__ = ["write_report", "report_html", "scene_figure", "scene_spec", "REPORT_NAME"]

REPORT_NAME = "report.html"
DETAILED_PAIRS = 12  # up to this many pairs the 3-D view draws spheres and trails
RESULT_NAME = "result.npz"

_FIGURE_TITLES = {
    "figure1_trajectories": "Figure 1: trajectories (default, bird's-eye and front views)",
    "figure2_lyapunov": "Figure 2: the Lyapunov function L(t) and dL/dt(t)",
    "figure2_lyapunov_logtime": "Figure 2 on a log time axis (the early phase)",
    "landing_error": "Landing error per pair",
    "clearance": "Clearances to walls, obstacles and other bodies",
    "lyapunov_breakdown": "Breakdown of L by term",
    "envelope": "Commanded acceleration and speed of every body, with the vehicle limits",
}


def write_report(
    run_dir: Path,
    *,
    result: Result | None = None,
    n_frames: int = 121,
    pngs: Mapping[str, bytes] | None = None,
) -> Path:
    """Write ``run_dir/report.html`` of ``result``, atomically; return its path.

    result: the run to report; None reads ``run_dir/result.npz``. Raises FileNotFoundError
    (one line, naming the file) when there is no result to read. pngs: figures of this very
    result already rendered (stem -> PNG bytes, as the run folder's files), embedded instead of
    drawn again.
    """
    run_dir = Path(run_dir)
    if result is None:
        source = run_dir / RESULT_NAME
        if not source.is_file():
            raise FileNotFoundError(f"{source}: not found (a run folder holds {RESULT_NAME})")
        result = Result.load(source)
    from uavland.output.plotting.flight_section import flight_section_html

    page = report_html(
        result, n_frames=n_frames, extra_html=flight_section_html(run_dir), pngs=pngs
    )
    return atomic_write(run_dir / REPORT_NAME, lambda fh: fh.write(page), binary=False)


# -- the 3-D scene ------------------------------------------------------------------------
def _f32(a) -> dict:
    """``a`` as float32 in plotly.js's base64 typed-array form (as plotly writes a numpy
    array): half the size of float64, and centimetre precision is far below what a screen
    shows."""
    a = np.ascontiguousarray(a, dtype="<f4")
    spec = {"dtype": "f4", "bdata": base64.b64encode(a.tobytes()).decode("ascii")}
    if a.ndim > 1:
        spec["shape"] = ", ".join(str(size) for size in a.shape)
    return spec


def _trace(kind: str, **props) -> dict:
    """A plotly trace as a plain dict: the report serialises the scene without plotly's Python
    validation, its maintainers' advice for figures of many frames (docs/figures.md)."""
    return {"type": kind, **props}


def _sphere(centre, radius, grid) -> dict:
    return {
        "x": _f32(centre[0] + radius * grid[0]),
        "y": _f32(centre[1] + radius * grid[1]),
        "z": _f32(centre[2] + radius * grid[2]),
    }


def _flat_surface(colour: str, opacity: float, name: str, **kw) -> dict:
    """The style of a one-colour plotly surface (a sphere of the scene)."""
    return {
        "colorscale": [[0, colour], [1, colour]],
        "showscale": False,
        "opacity": opacity,
        "name": name,
        "hoverinfo": "name",
        "lighting": {"ambient": 0.6, "diffuse": 0.6, "specular": 0.1},
        **kw,
    }


def _static_traces(r, eta, body_grid, big_grid) -> list:
    """The traces that do not move: workspace box, obstacles, targets, the faint full paths."""
    p = r.scenario.params
    traces = []
    # Workspace box: 12 edges as one line trace with gaps.
    bx, by, bz = [], [], []
    for xs, ys, zs in box_edges(eta):
        bx += [*xs, None]
        by += [*ys, None]
        bz += [*zs, None]
    traces.append(
        _trace(
            "scatter3d",
            x=bx,
            y=by,
            z=bz,
            mode="lines",
            line={"color": WALL_COLOUR, "width": 2},
            name="workspace",
            hoverinfo="skip",
        )
    )
    for j, (centre, radius) in enumerate(zip(p.obstacle_center, p.obstacle_radius, strict=True)):
        traces.append(
            _trace(
                "surface",
                **_sphere(centre, radius, big_grid),
                **_flat_surface(OBSTACLE_COLOUR, 0.45, f"obstacle {j} (r = {radius:g} m)"),
            )
        )
    for i, (centre, radius) in enumerate(zip(p.target, p.target_radius, strict=True)):
        traces.append(
            _trace(
                "surface",
                **_sphere(centre, radius, body_grid),
                **_flat_surface(TARGET_COLOUR, 0.3, f"target {i} (r = {radius:g} m)"),
            )
        )
    for i in range(r.n):
        c = pair_colour(i)
        for pos, dash, who in ((r.uav_pos, "solid", "UAV"), (r.platform_pos, "dash", "platform")):
            traces.append(
                _trace(
                    "scatter3d",
                    x=_f32(pos[:, i, 0]),
                    y=_f32(pos[:, i, 1]),
                    z=_f32(pos[:, i, 2]),
                    mode="lines",
                    line={"color": c, "width": 2, "dash": dash},
                    opacity=0.35,
                    name=f"{who} {i} path",
                    hoverinfo="skip",
                )
            )
    return traces


def _moving_traces(r, uav, plat, k: int, body_grid) -> list:
    """The animated traces at frame k (same order every frame): per pair (up to
    DETAILED_PAIRS pairs) the UAV and platform spheres and trails, then every body centre.

    Spheres and trails cost O(n) and O(n K) numbers per frame; past a dozen pairs the page
    would grow to tens of MB, so large runs get centre markers (and the faint paths) only."""
    p, n = r.scenario.params, r.n
    out = []
    for i in range(n if n <= DETAILED_PAIRS else 0):
        c = pair_colour(i)
        out.append(
            _trace(
                "surface",
                **_sphere(plat[k, i], p.platform_radius[i], body_grid),
                **_flat_surface(c, 0.55, f"platform {i}"),
            )
        )
        out.append(
            _trace(
                "surface",
                **_sphere(uav[k, i], p.uav_radius[i], body_grid),
                **_flat_surface(c, 1.0, f"UAV {i}"),
            )
        )
        for pos, dash, who in ((uav, "solid", "UAV"), (plat, "dash", "platform")):
            out.append(
                _trace(
                    "scatter3d",
                    x=_f32(pos[: k + 1, i, 0]),
                    y=_f32(pos[: k + 1, i, 1]),
                    z=_f32(pos[: k + 1, i, 2]),
                    mode="lines",
                    line={"color": c, "width": 5, "dash": dash},
                    name=f"{who} {i} trail",
                    hoverinfo="skip",
                    showlegend=False,
                )
            )
    centres = np.concatenate([uav[k], plat[k]], axis=0)
    labels = [f"UAV {i}" for i in range(n)] + [f"platform {i}" for i in range(n)]
    out.append(
        _trace(
            "scatter3d",
            x=_f32(centres[:, 0]),
            y=_f32(centres[:, 1]),
            z=_f32(centres[:, 2]),
            mode="markers",
            marker={
                "size": [4] * n + [6] * n,
                "color": [pair_colour(i) for i in range(n)] * 2,
                "symbol": ["circle"] * n + ["diamond"] * n,
                "line": {"color": "black", "width": 1},
            },
            text=labels,
            hovertemplate="%{text}<br>x=%{x:.2f} m<br>y=%{y:.2f} m<br>z=%{z:.2f} m<extra></extra>",
            name="body centres",
            showlegend=False,
        )
    )
    return out


def _controls(times) -> tuple[dict, dict]:
    """(the time slider, the play / pause buttons) of the animated scene."""
    labels = [f"{t:.1f}" if t < 100 else f"{t:.0f}" for t in times]
    step_args = {"mode": "immediate", "frame": {"duration": 0, "redraw": True}}
    slider = {
        "active": 0,
        "currentvalue": {"prefix": "t = ", "suffix": " s", "font": {"size": 16}},
        "pad": {"t": 10, "b": 10},
        "len": 0.88,
        "x": 0.1,
        "steps": [
            {
                "label": labels[k],
                "method": "animate",
                "args": [[str(k)], {**step_args, "transition": {"duration": 0}}],
            }
            for k in range(len(times))
        ],
    }
    play = {
        "type": "buttons",
        "direction": "left",
        "x": 0.1,
        "xanchor": "right",
        "y": 0,
        "yanchor": "top",
        "pad": {"t": 45, "r": 10},
        "buttons": [
            {
                "label": "Play",
                "method": "animate",
                "args": [
                    None,
                    {
                        "frame": {"duration": 80, "redraw": True},
                        "fromcurrent": True,
                        "transition": {"duration": 0},
                    },
                ],
            },
            {
                "label": "Pause",
                "method": "animate",
                "args": [[None], {**step_args, "transition": {"duration": 0}}],
            },
        ],
    }
    return slider, play


def scene_figure(result, *, n_frames: int = 121):
    """The interactive 3-D plotly Figure of a run (:func:`scene_spec`, validated by plotly)."""
    import plotly.graph_objects as go

    return go.Figure(scene_spec(result, n_frames=n_frames))


def scene_spec(result, *, n_frames: int = 121) -> dict:
    """The interactive 3-D scene of a run as a plotly figure dict, with frames at
    :func:`frame_times`.

    Static traces: workspace box, obstacles, targets, full paths (faint). Animated traces, per
    pair (up to :data:`DETAILED_PAIRS` pairs): UAV sphere, platform sphere, UAV trail, platform
    trail; and one marker trace with every body centre. The slider steps through the frames;
    a frame is the state at its time.
    """
    import plotly.io as pio

    r = result
    eta = [float(v) for v in r.scenario.params.workspace]
    times = frame_times(r, n_frames)
    uav, plat = positions_at(r, times)  # (K, n, 3)
    body_grid = unit_sphere(8, 16)
    traces = _static_traces(r, eta, body_grid, unit_sphere(16, 32))
    first = _moving_traces(r, uav, plat, 0, body_grid)
    animated = list(range(len(traces), len(traces) + len(first)))
    frames = [
        {
            "data": _moving_traces(r, uav, plat, k, body_grid),
            "traces": animated,
            "name": str(k),
            "layout": {"title": {"text": _title(r, t)}},
        }
        for k, t in enumerate(times)
    ]
    slider, play = _controls(times)
    big = max(eta)
    layout = {
        "template": pio.templates["plotly_white"].to_plotly_json(),
        "title": {"text": _title(r, float(times[0]))},
        "height": 760,
        "margin": {"l": 0, "r": 0, "t": 50, "b": 0},
        "legend": {"x": 0.0, "y": 0.95, "bgcolor": "rgba(255,255,255,0.7)"},
        "scene": {
            "xaxis": {"range": [0, eta[0]], "title": {"text": "x (m)"}},
            "yaxis": {"range": [0, eta[1]], "title": {"text": "y (m)"}},
            "zaxis": {"range": [0, eta[2]], "title": {"text": "z (m)"}},
            "aspectmode": "manual",
            "aspectratio": {"x": eta[0] / big, "y": eta[1] / big, "z": eta[2] / big},
            # Close to matplotlib's default view (azimuth -60 deg, elevation 30 deg).
            "camera": {
                "eye": {"x": 0.8, "y": -1.35, "z": 0.72},
                "center": {"x": 0, "y": 0, "z": -0.1},
            },
        },
        "sliders": [slider],
        "updatemenus": [play],
    }
    return {"data": traces + first, "frames": frames, "layout": layout}


def _title(result, t: float) -> str:
    return f"{html.escape(result.scenario.name)}: t = {t:.1f} s"


# -- the page -----------------------------------------------------------------------------
def _num(value, fmt: str = ".4g", unit: str = "") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "&ndash;"
    return f"{value:{fmt}}{unit}"


_PLATFORM_MOTION = {
    "free": "free: 3-D, held down by its z damping delta_i6 (the paper)",
    "planar": "planar: each platform held at its initial height, law on x, y only (not the paper)",
}


def _summary_html(result) -> str:
    m = result.metrics
    st = result.status
    rows = [
        ("status", f'<span class="status {"ok" if st.ok else "bad"}">{st.value}</span>'),
        ("message", html.escape(result.message)),
        ("control law", html.escape(result.law)),
        ("Lyapunov function", html.escape(result.lyapunov_function)),
        (
            "pairing (UAV i &rarr; file platform)",
            ", ".join(f"{i} &rarr; {k}" for i, k in enumerate(result.pairing)),
        ),
        ("platform motion", _PLATFORM_MOTION[result.scenario.platform_motion]),
        ("simulated time", f"{result.t_final:.6g} s of {result.t_end:.6g} s"),
        (
            "L(0) &rarr; L(end)",
            f"{_num(m.lyapunov_initial)} &rarr; {_num(m.lyapunov_final)} "
            f"(largest rise {_num(m.lyapunov_max_rise, '.3g')})",
        ),
        (
            "solver",
            f"{html.escape(result.stats.solver)}: {m.steps} steps, {m.nfev} RHS, "
            f"{m.njev} Jacobians{_lu_count(result)}; rtol {result.rtol:g}, atol {result.atol:g}",
        ),
        ("landing test", _landing_test(result)),
    ]
    if not result.scenario.plant.point_mass:
        rows.insert(4, ("plant", html.escape(result.scenario.plant.description)))
    if result.contact_time is not None:
        rows.append(("contact at", f"{result.contact_time:.6g} s"))
    head = "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows)
    pair_rows = "".join(
        "<tr>"
        f"<td>{pm.pair}</td>"
        f"<td>{'yes' if pm.landed else 'no'}</td>"
        f"<td>{_num(pm.landing_time, '.1f', ' s')}</td>"
        f"<td>{_num(pm.final_landing_error, '.3g', ' m')}</td>"
        f"<td>{_num(pm.final_relative_speed, '.3g', ' m/s')}</td>"
        f"<td>{_num(pm.final_target_distance, '.3g', ' m')}</td>"
        f"<td>{'yes' if pm.inside_target else 'no'}</td>"
        f"<td>{_num(pm.max_height_change, '.3g', ' m')}</td>"
        f"<td>{_num(pm.touchdown_time, '.1f', ' s')}</td>"
        f"<td>{_num(pm.touchdown_speed, '.3g', ' m/s')}"
        f"{' (hard)' if pm.hard_landing else ''}</td>"
        "</tr>"
        for pm in m.pairs
    )
    clear_rows = "".join(
        f"<tr><td>{html.escape(CLEARANCE_LABELS.get(kind, kind))}</td>"
        f"<td>{_num(value, '.4g', ' m')}</td></tr>"
        for kind, value in m.min_clearance.items()
    )
    return f"""
<table class="kv">{head}</table>
{_feasibility_html(result)}
{_touchdown_html(result)}
<h3>Pairs</h3>
<table class="grid">
<tr><th>pair</th><th>landed</th><th>landing time</th><th>final landing error</th>
<th>final relative speed</th><th>platform to target</th><th>inside target sphere</th>
<th>largest platform height change</th><th>touchdown</th><th>touchdown speed</th></tr>
{pair_rows}
</table>
<h3>Smallest clearance over the run (surface gap; 0 = contact)</h3>
<table class="grid"><tr><th>between</th><th>minimum</th></tr>{clear_rows}</table>
"""


def _landing_test(result) -> str:
    landing = result.scenario.landing
    if landing.touchdown:
        return (
            f"touchdown on the deck: soft within {landing.max_vertical_speed:g} m/s down, "
            f"{landing.max_horizontal_speed:g} m/s across, the deck's radius off centre, "
            f"{landing.max_tilt:g} deg of tilt, on a quiescent deck; then held on it"
        )
    return (
        f"distance &le; {result.landing.position_tol:g} m and relative speed &le; "
        f"{result.landing.speed_tol:g} m/s, held to the end"
    )


def _yes_no(value: bool | None) -> str:
    return "" if value is None else ("yes" if value else "no")


def _touchdown_html(result) -> str:
    """Touchdown mode: each pair's deck touchdown (kind, speeds, offset, tilt, deck)."""
    if not result.scenario.landing.touchdown:
        return ""
    rows = "".join(
        "<tr>"
        f"<td>{pm.pair}</td><td>{html.escape(pm.touchdown_kind or 'none')}</td>"
        f"<td>{_num(pm.touchdown_time, '.2f', ' s')}</td>"
        f"<td>{_num(pm.touchdown_vertical_speed, '.3g', ' m/s')}</td>"
        f"<td>{_num(pm.touchdown_horizontal_speed, '.3g', ' m/s')}</td>"
        f"<td>{_num(pm.touchdown_offset, '.3g', ' m')}</td>"
        f"<td>{_num(pm.touchdown_tilt, '.2g', ' deg')}</td>"
        f"<td>{_yes_no(pm.touchdown_deck_quiescent)}</td>"
        f"<td>{_num(pm.touchdown_descent_start, '.2f', ' s')}</td>"
        "</tr>"
        for pm in result.metrics.pairs
    )
    return f"""<h3>Touchdowns</h3>
<table class="grid"><tr><th>pair</th><th>kind</th><th>time</th><th>down</th><th>across</th>
<th>offset</th><th>tilt</th><th>deck quiescent</th><th>descent began</th></tr>{rows}</table>"""


def _feasibility_html(result) -> str:
    """The feasibility table: peak commanded |a| and |v| of every body against its limits."""
    m = result.metrics
    vehicles = result.scenario.vehicles

    def limit_cell(value, unit):
        return "none set" if value is None else f"{value:g} {unit}"

    rows = []
    for pm in m.pairs:
        for kind in ("uav", "platform"):
            lim = getattr(vehicles, kind)
            rows.append(
                f"<tr><td>{kind} {pm.pair}</td>"
                f"<td>{_num(getattr(pm, f'{kind}_peak_accel'), '.4g', ' m/s&sup2;')}</td>"
                f"<td>{limit_cell(lim.max_accel, 'm/s&sup2;')}</td>"
                f"<td>{_num(getattr(pm, f'{kind}_time_over_accel'), '.3g', ' s')}</td>"
                f"<td>{_num(getattr(pm, f'{kind}_peak_speed'), '.4g', ' m/s')}</td>"
                f"<td>{limit_cell(lim.max_speed, 'm/s')}</td>"
                f"<td>{_num(getattr(pm, f'{kind}_time_over_speed'), '.3g', ' s')}</td></tr>"
            )
    verdict = (
        "every body within its limits"
        if m.envelope_ok
        else "limits exceeded: " + html.escape("; ".join(m.envelope_violations or []))
    )
    if not vehicles.limited:
        verdict = "no vehicle limits set in the scenario (vehicles: section)"
    return f"""
<h3>Feasibility: commanded motion against the vehicle limits (t = 0 included)</h3>
<p class="note">{verdict}</p>
<table class="grid">
<tr><th>body</th><th>peak |a| commanded</th><th>max_accel</th><th>time over</th>
<th>peak speed</th><th>max_speed</th><th>time over</th></tr>
{"".join(rows)}
</table>"""


def _figures_html(result, pngs: Mapping[str, bytes] | None = None) -> str:
    """Every figure of the run as an embedded PNG: from ``pngs`` where given, else drawn."""
    from uavland.output.plotting.figures import ResultPlotter, figure_names, figure_png
    from uavland.output.plotting.plant_figures import PLANT_FIGURES

    plotter = ResultPlotter(result)
    pngs = pngs or {}
    parts = []
    titles = {**_FIGURE_TITLES, **{stem: title for stem, (_, title) in PLANT_FIGURES.items()}}
    for stem, (method, kwargs) in figure_names(result).items():
        png = pngs.get(stem)
        if png is None:
            png = figure_png(getattr(plotter, method)(**kwargs))
        data = base64.b64encode(png).decode("ascii")
        title = html.escape(titles.get(stem, stem))
        parts.append(
            f'<figure id="{stem}"><img alt="{title}" src="data:image/png;base64,{data}">'
            f"<figcaption>{title}</figcaption></figure>"
        )
    if result.scenario.sensing is not None:
        parts.append(_estimate_html(result))
    return "\n".join(parts)


def _estimate_html(result) -> str:
    """The platform estimate against the truth (a run with ``sensing:``), or a line saying why
    it is not drawn."""
    from uavland.output.plotting import estimation
    from uavland.output.plotting.figures import figure_png

    if not estimation.available(result):
        return (
            '<p class="note">The platform estimate is drawn from every control sample; this '
            "run was recorded with a stride (simulate with max_points above its sample count, "
            "as <code>uavland run</code> does for a run with sensing).</p>"
        )
    data = base64.b64encode(figure_png(estimation.estimate_figure(result)))
    title = html.escape(estimation.TITLE)
    return (
        f'<figure id="{estimation.STEM}"><img alt="{title}" '
        f'src="data:image/png;base64,{data.decode("ascii")}"><figcaption>{title}</figcaption>'
        "</figure>"
    )


_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto;
       max-width: 1400px; padding: 0 1.5em 3em; color: #222; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { padding: 0.25em 0.8em; text-align: left; vertical-align: top; }
table.grid th, table.grid td { border: 1px solid #ddd; }
table.grid td { text-align: right; } table.grid td:first-child { text-align: left; }
table.kv th { color: #555; font-weight: 600; }
.status { font-weight: 700; padding: 0.1em 0.5em; border-radius: 0.3em; }
.status.ok { background: #d8f0d8; } .status.bad { background: #f6d5d5; }
pre { background: #f6f6f6; padding: 1em; overflow-x: auto; font-size: 0.9em; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; height: auto; }
figcaption { color: #555; font-size: 0.95em; }
.note { color: #555; }
"""


def report_html(
    result, *, n_frames: int = 121, extra_html: str = "", pngs: Mapping[str, bytes] | None = None
) -> str:
    """The whole report page of a :class:`uavland.Result`, as one HTML string.

    ``extra_html``: sections placed before the scenario (e.g. "Flying the plan"); ``pngs``:
    figures already rendered (:func:`write_report`).
    """
    import plotly.io as pio
    from plotly.offline import get_plotlyjs

    scene = pio.to_html(
        scene_spec(result, n_frames=n_frames),
        validate=False,
        full_html=False,
        include_plotlyjs=False,
        auto_play=False,
        div_id="scene3d",
        config={"displaylogo": False, "responsive": True},
    )
    scenario_yaml = yaml.safe_dump(
        result.scenario.model_dump(mode="json"), sort_keys=False, default_flow_style=None
    )
    name = html.escape(result.scenario.name)
    from uavland.version import __version__

    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>uavland report: {name}</title>
<style>{_CSS}</style>
<script type="text/javascript">{get_plotlyjs()}</script>
</head>
<body>
<h1>uavland report: {name}</h1>
<p class="note">uavland {__version__}. This page is self-contained: it needs no network.</p>
<h2>Summary</h2>
{_summary_html(result)}
<h2>The run in 3-D</h2>
<p class="note">Drag to rotate, scroll to zoom; the slider (or Play) moves through time.
Bodies are spheres at their true radii (markers show the centres: a 1 m UAV is small in this
box). Slider times are spaced evenly in a mix of path length and log(1 + t / 1 s), so the fast
start and the slow finish both get frames.</p>
{scene}
<h2>Figures</h2>
{_figures_html(result, pngs)}
{extra_html}
<h2>Scenario</h2>
<pre>{html.escape(scenario_yaml)}</pre>
</body>
</html>
"""


def _lu_count(result) -> str:
    # scikit-sundae does not expose CVODE's factorisation count; say nothing rather than 0.
    if result.stats.solver.startswith("cvode"):
        return ""
    return f", {result.stats.nlu} LU"
