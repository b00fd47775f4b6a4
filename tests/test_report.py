"""report.html: self-contained, complete, atomic; rendered in headless Chromium when present."""

from __future__ import annotations

import base64
import io
import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

import uavland
from uavland.output.plotting import FIGURE_NAMES, write_report
from uavland.output.plotting.report import scene_figure
from uavland.output.plotting.scene import frame_times

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run folder holding a 60 s Table I run and its report."""
    folder = tmp_path_factory.mktemp("run")
    uavland.simulate(uavland.scenarios.paper(), t_end=60.0).save(folder / "result.npz")
    write_report(folder, n_frames=41)
    return folder


@pytest.fixture(scope="module")
def result(run_dir):
    return uavland.Result.load(run_dir / "result.npz")


@pytest.fixture(scope="module")
def page(run_dir):
    return (run_dir / "report.html").read_text(encoding="utf-8")


def test_report_is_one_self_contained_file(run_dir, page):
    assert sorted(p.name for p in run_dir.iterdir()) == ["report.html", "result.npz"]
    # Nothing is loaded from elsewhere: no external scripts, styles, images or frames.
    tags = re.findall(r"<(?:script|link|img|iframe)\b[^>]*>", page)
    for tag in tags:
        assert not re.search(r"\b(?:src|href)\s*=\s*[\"'](?!data:)", tag), tag
    assert "Plotly" in page and len(page) > 3_000_000  # plotly.js is inline


def test_report_summary_and_scenario(page, result):
    m = result.metrics
    assert f">{result.status.value}<" in page
    assert f"{m.lyapunov_initial:.4g} &rarr; {m.lyapunov_final:.4g}" in page
    for kind, value in m.min_clearance.items():
        assert f"{value:.4g} m" in page, kind
    assert "workspace:" in page and "obstacles:" in page  # the scenario as YAML
    assert "210.0" in page


def test_report_embeds_every_figure_as_png(page):
    images = re.findall(r'<img alt="[^"]*" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) == len(FIGURE_NAMES)
    for data in images:
        with Image.open(io.BytesIO(base64.b64decode(data))) as im:
            assert im.format == "PNG" and im.width > 500
    for stem in FIGURE_NAMES:
        assert f'id="{stem}"' in page


def _floats(spec) -> np.ndarray:
    """A coordinate array of the scene: plotly.js's base64 typed-array form, float32."""
    assert spec["dtype"] == "f4"
    return np.frombuffer(base64.b64decode(spec["bdata"]), dtype="<f4")


def test_scene_frames_show_the_bodies_at_their_times(result):
    n_frames = 25
    fig = scene_figure(result, n_frames=n_frames)
    assert len(fig.frames) == n_frames
    assert len(fig.layout.sliders[0].steps) == n_frames
    times = frame_times(result, n_frames)
    # The last trace of each frame holds the body centres: UAVs then platforms.
    for k in (0, n_frames - 1):
        markers = fig.frames[k].data[-1]
        xyz = np.stack([_floats(markers.x), _floats(markers.y), _floats(markers.z)], axis=1)
        j = int(np.searchsorted(result.t, times[k]))
        expected = np.concatenate([result.uav_pos[j], result.platform_pos[j]])
        # float32 storage: relative error below 2**-23 of the workspace size.
        np.testing.assert_allclose(xyz, expected, atol=2.0**-23 * 210 * 2)


def test_report_for_one_pair_without_obstacles(tmp_path):
    scenario = uavland.Scenario(
        name="one",
        workspace=(60, 50, 40),
        pairs=[
            {
                "uav": {"position": (10, 10, 30), "radius": 1},
                "platform": {"position": (10, 10, 5), "radius": 3},
                "target": {"position": (45, 35, 5)},
            }
        ],
    )
    uavland.simulate(scenario, t_end=10.0).save(tmp_path / "result.npz")
    page = write_report(tmp_path, n_frames=5).read_text()
    assert "UAV to UAV</td><td>&ndash;" in page  # nothing to measure: a dash, not "None"


def test_report_needs_a_result(tmp_path):
    with pytest.raises(FileNotFoundError, match="result.npz"):
        write_report(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_report_leaves_no_partial_file(run_dir, tmp_path, monkeypatch):
    shutil.copy(run_dir / "result.npz", tmp_path / "result.npz")

    def broken(*args, **kwargs):
        raise RuntimeError("figure failed")

    monkeypatch.setattr("uavland.output.plotting.report._figures_html", broken)
    with pytest.raises(RuntimeError, match="figure failed"):
        write_report(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["result.npz"]


# -- a real browser ------------------------------------------------------------------------
# Injected into a copy of the report: record JavaScript errors from the very start, then after
# load inspect the 3-D plot, move the slider's animation to the last frame and report as JSON.
_CATCH_ERRORS = """<script>
window.__errors = [];
window.addEventListener('error', function (e) { window.__errors.push('error: ' + e.message); });
window.addEventListener('unhandledrejection', function (e) {
  window.__errors.push('rejection: ' + e.reason); });
(function () { var orig = console.error; console.error = function () {
  window.__errors.push('console.error: ' + Array.prototype.join.call(arguments, ' '));
  return orig.apply(console, arguments); }; })();
</script>"""

_INSPECT = """<script>
function __emit(out) {
  var pre = document.getElementById('uavland-test-status');
  if (!pre) { pre = document.createElement('pre'); pre.id = 'uavland-test-status';
              document.body.appendChild(pre); }
  pre.textContent = JSON.stringify(out); }
window.addEventListener('load', function () { setTimeout(function () {
  var out = {stage: 'start', errors: window.__errors}; __emit(out);
  try {
    var gd = document.getElementById('scene3d');
    out.plots = document.querySelectorAll('.js-plotly-plot').length;
    out.svgs = document.querySelectorAll('.main-svg').length;
    out.canvases = Array.prototype.map.call(gd.querySelectorAll('canvas'),
      function (c) { return [c.width, c.height]; });
    out.no_webgl = document.body.innerText.indexOf('WebGL is not supported') >= 0;
    out.has_scene = !!(gd._fullLayout && gd._fullLayout.scene);
    out.n_frames = gd._transitionData._frames.length;
    var last = gd._fullData.length - 1;
    out.start = Array.prototype.slice.call(gd._fullData[last].x);
    Plotly.animate(gd, [String(out.n_frames - 1)], {mode: 'immediate',
      frame: {duration: 0, redraw: true}, transition: {duration: 0}});
    setTimeout(function () {
      out.end = Array.prototype.slice.call(gd._fullData[last].x);
      out.stage = 'done'; out.errors = window.__errors; __emit(out);
    }, 3000);
  } catch (e) { out.stage = 'exception: ' + e; __emit(out); }
}, 1000); });
</script>"""


def _chromium(*args: str, user_dir) -> subprocess.CompletedProcess:
    assert CHROMIUM is not None, "chromium is missing (apt-get install chromium)"
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        # Software WebGL: plotly's 3-D scene needs WebGL, and headless has no GPU.
        "--enable-unsafe-swiftshader",
        "--use-gl=angle",
        "--use-angle=swiftshader",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={user_dir}",
        "--virtual-time-budget=30000",
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180)


def _probe(page: str, tmp_path) -> dict:
    """Open a copy of ``page`` with the probes in headless Chromium; the probe's JSON."""
    probe = page.replace("<head>", "<head>" + _CATCH_ERRORS, 1).replace(
        "</body>", _INSPECT + "</body>", 1
    )
    html = tmp_path / "probe.html"
    html.write_text(probe, encoding="utf-8")
    proc = _chromium("--dump-dom", html.as_uri(), user_dir=tmp_path / "profile1")
    found = re.search(r'<pre id="uavland-test-status">(.*?)</pre>', proc.stdout, re.S)
    assert found, f"the page never reported back; chromium stderr:\n{proc.stderr[-3000:]}"
    return json.loads(found.group(1).replace("&quot;", '"').replace("&amp;", "&"))


# Under CI (CI=true, as .ci/run is run) a missing browser is a failure, not a skip.
IN_CI = os.environ.get("CI", "").lower() == "true"
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None and not IN_CI, reason="chromium is not installed (apt-get install chromium)"
)


def test_chromium_is_there_under_ci():
    if not IN_CI:
        pytest.skip("only checked under CI=true")
    assert CHROMIUM is not None, "CI=true but chromium is missing (apt-get install chromium)"


@needs_chromium
def test_browser_probe_sees_javascript_errors(tmp_path):
    # The probe itself must be able to fail: a page with a broken script reports it.
    page = "<html><head></head><body><div id='scene3d'></div>"
    page += "<script>window.__boom();</script></body></html>"
    status = _probe(page, tmp_path)
    assert any("__boom" in e for e in status["errors"]), status


@needs_chromium
def test_report_renders_in_headless_chromium(page, result, tmp_path):
    status = _probe(page, tmp_path)
    assert status["stage"] == "done", status
    assert status["errors"] == []
    assert status["plots"] == 1 and status["svgs"] >= 1 and status["has_scene"]
    assert status["canvases"] and all(w > 100 and h > 100 for w, h in status["canvases"])
    assert not status["no_webgl"]
    assert status["n_frames"] == 41
    # The slider's last frame puts the bodies where the run ended (float32 in the page).
    n = result.n
    np.testing.assert_allclose(status["start"][:n], result.uav_pos[0, :, 0], atol=1e-4)
    np.testing.assert_allclose(status["end"][:n], result.uav_pos[-1, :, 0], atol=1e-4)

    shot = tmp_path / "report.png"
    _chromium(
        "--hide-scrollbars",
        "--window-size=1400,1900",
        f"--screenshot={shot}",
        (tmp_path / "probe.html").as_uri(),
        user_dir=tmp_path / "profile2",
    )
    with Image.open(shot) as im:
        pixels = np.asarray(im.convert("L"), dtype=float)
    assert pixels.shape == (1900, 1400)
    assert pixels.std() > 10  # not a blank page
