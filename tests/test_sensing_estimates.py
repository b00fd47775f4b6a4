"""The platform estimate along a sampled run with sensing, rebuilt after the run, and its figure.

References: the loop's own error sums (``SampleSummary.estimation``: the estimate's position
and velocity error RMS and its NEES while tracking, accumulated inside the compiled loop) for
the rebuilt estimate; the chi-square 95 % band for the NEES; the report's HTML for the figure.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

import uavland
from uavland.analysis.estimates import every_sample_recorded, platform_estimates
from uavland.output.plotting import estimation as est_fig
from uavland.output.plotting import report
from uavland.output.plotting.report import report_html

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper-realizable-sensing.yaml"
EVERY = 30_000  # max_points above the example's 20,000 control samples


@pytest.fixture(scope="module")
def sensed():
    return uavland.Scenario.from_file(EXAMPLE)


@pytest.fixture(scope="module")
def full_run(sensed):
    return uavland.simulate(sensed, seed=2, max_points=EVERY)


def test_the_rebuilt_estimate_is_the_loops(sensed, full_run):
    """The filter re-run on the recorded trajectory with the run's sensing draws gives the
    loop's error sums. The loop's held accelerations are not recorded: the rebuild's backward
    step uses the interval's mean acceleration, which moves a capture by at most h^2 a_max
    (a_max the platform's acceleration limit), so the RMS errors agree to that bound."""
    r = full_run
    traces = platform_estimates(r.scenario, r.t, r.y)
    stats = r.sample_summary.estimation
    h = 1.0 / sensed.control.rate
    bound = h * h * sensed.vehicles.platform.max_accel
    for e, s, pm in zip(traces, stats, r.metrics.pairs, strict=True):
        assert len(e.t) == s[2]  # every control sample, the final state excluded
        pos = np.sqrt(np.sum((e.pos - e.truth_pos) ** 2, axis=1).mean())
        vel = np.sqrt(np.sum((e.vel - e.truth_vel) ** 2, axis=1).mean())
        assert abs(pos - pm.estimate_position_rms) <= bound
        assert abs(vel - pm.estimate_velocity_rms) <= bound / h
        tracked = e.tracking & np.isfinite(e.nees)
        assert tracked.sum() == s[4]
        # the NEES scales with the squared error over sigma^2: its relative change is about
        # 2 bound / sigma
        sigma = float(np.median(e.sigma_xy))
        assert e.nees[tracked].mean() == pytest.approx(pm.estimate_nees, rel=2 * bound / sigma)


def test_a_strided_record_is_refused_in_one_line(sensed):
    r = uavland.simulate(sensed, seed=2, t_end=10.0, max_points=100)
    assert not every_sample_recorded(r.t, 1.0 / sensed.control.rate)
    assert not est_fig.available(r)
    with pytest.raises(ValueError, match=r"^max_points: .*every control sample") as err:
        platform_estimates(r.scenario, r.t, r.y)
    assert "\n" not in str(err.value)
    assert "platform estimate is drawn from every control sample" in report._estimate_html(r)


def test_the_report_shows_the_estimate_only_with_sensing(sensed):
    on = uavland.simulate(sensed, t_end=10.0, max_points=EVERY)
    off = uavland.simulate(sensed.with_updates(sensing=None), t_end=10.0, max_points=EVERY)
    assert est_fig.available(on) and not est_fig.available(off)
    assert f'id="{est_fig.STEM}"' in report_html(on, n_frames=3)
    page = report_html(off, n_frames=3)
    assert est_fig.STEM not in page and "platform estimate" not in page


@pytest.mark.slow
def test_uavland_run_records_every_sample_of_a_sensing_run(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "uavland.cli", "run", str(EXAMPLE), "--t-end", "10"]
    proc = subprocess.run([*cmd, "--out", str(out), "--quiet", "--no-figures"], text=True,
                          capture_output=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert f'id="{est_fig.STEM}"' in (out / "report.html").read_text(encoding="utf-8")


def test_the_platform_filters_nees_follows_the_platforms_manoeuvres(sensed):
    """What the white-jerk (ca) filter's consistency is on this study, pair by pair and phase
    by phase, against the chi-square 95 % band of the trial-averaged NEES: before touchdown
    pair 0's platform manoeuvres little and its filter (q = 1.2e-4 m^2/s^5) is inside the band;
    pair 1's platform turns and brakes (faster changes than the white jerk of its q = 7e-4
    allows) and its filter is overconfident (above the band); once landed (the deck nearly
    still) pair 1's is conservative, the velocity and acceleration's share of P being the
    process noise that the still deck does not have, and pair 0's (its q 5.8 times smaller)
    stays inside the band. The whole-run average
    (tests/test_sensing_loop.py) mixes these. docs/practice.md, "Sensing and estimation",
    gives the numbers."""
    trials, dim = 4, 9
    approach, landed = [], []
    for seed in range(trials):
        r = uavland.simulate(sensed, seed=seed, max_points=EVERY)
        traces = platform_estimates(r.scenario, r.t, r.y)
        a, b = [], []
        for e, pm in zip(traces, r.metrics.pairs, strict=True):
            ok = e.tracking & np.isfinite(e.nees) & (e.t > 5.0)
            a.append(e.nees[ok & (e.t < pm.touchdown_time)].mean())
            b.append(e.nees[ok & (e.t > pm.touchdown_time + 5.0)].mean())
        approach.append(a)
        landed.append(b)
    lo, hi = chi2.ppf([0.025, 0.975], dim * trials) / trials
    approach, landed = np.mean(approach, axis=0), np.mean(landed, axis=0)
    assert lo <= approach[0] <= hi, (approach, lo, hi)
    assert approach[1] > hi, (approach, lo, hi)
    assert lo <= landed[0] <= hi and landed[1] < lo, (landed, lo, hi)
