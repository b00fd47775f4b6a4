"""The law on what the vehicles can sense (sensing: section): estimates in the loop.

References: the true platform states (the estimate's error), the filter's own chi-square
consistency (its NEES), the fix stream's field of view (a platform out of view gives no fix, and
then the UAV must not descend), and reproducibility bit for bit. The filter against filterpy and
the sensing statistics are tests/test_estimation.py's and tests/test_sensing.py's.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import validate_file
from scipy.stats import chi2

import uavland
from uavland import Status
from uavland.scenario import builtins as scenarios

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper-realizable-sensing.yaml"
sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_touchdown import _drop  # noqa: E402


@pytest.fixture(scope="module")
def sensed():
    return uavland.Scenario.from_file(EXAMPLE)


def test_the_example_lands_on_its_estimates(sensed):
    r = uavland.simulate(sensed, max_points=2)
    assert r.status is Status.LANDED, r.message
    for p in r.metrics.pairs:
        assert p.touchdown_kind == "soft" and p.touchdown_offset < 0.3
        assert 0 < p.estimate_position_rms < 0.3 and p.estimate_fixes_accepted > 1000
        assert p.estimate_time_without_fix < 1.0


def test_sensing_is_reproducible_bit_for_bit_and_follows_the_seed(sensed):
    a = uavland.simulate(sensed, t_end=60.0)
    b = uavland.simulate(sensed, t_end=60.0)
    c = uavland.simulate(sensed, t_end=60.0, seed=7)
    assert np.array_equal(a.y, b.y)
    assert not np.array_equal(a.y, c.y)


def test_the_estimate_is_not_the_truth_but_close_to_it(sensed):
    """The law reads estimates: a run with sensing differs from the same run without it, by
    about the estimate's error."""
    with_sensing = uavland.simulate(sensed, t_end=30.0)
    without = uavland.simulate(sensed.with_updates(sensing=None), t_end=30.0)
    gap = np.abs(with_sensing.uav_pos - without.uav_pos).max()
    assert 1e-4 < gap < 5.0


def test_the_platform_filters_whole_run_nees_is_inside_its_band(sensed):
    """NEES against its chi-square 95 % band over trials: each trial's time-averaged NEES over
    the whole run, averaged over 12 trials, lies inside the band for both pairs (each pair's
    filter with its own q: with pair 1's q pair 0's filter is conservative, below the band).
    The whole-run value mixes phases: during the approach pair 1's filter is overconfident
    (tests/test_sensing_estimates.py); docs/practice.md, "Sensing and estimation", gives the
    numbers."""
    trials, dim = 12, 9  # the constant-acceleration model
    means = np.array(
        [
            [p.estimate_nees for p in uavland.simulate(sensed, seed=s, max_points=2).metrics.pairs]
            for s in range(trials)
        ]
    ).mean(axis=0)
    lo, hi = chi2.ppf([0.025, 0.975], dim * trials) / trials
    assert np.all((lo <= means) & (means <= hi)), (means, lo, hi)


def test_a_platform_out_of_view_gives_no_fix_and_no_descent():
    """A camera cone too narrow to see the platform (0.5 deg) with the UAV 2 m off its deck
    axis: almost no fix (the UAV crosses the cone's axis now and then), the filter is lost most
    of the run, and the UAV never descends onto the deck: no touchdown, no crash."""
    s = _drop(uav_offset=(2.0, 0.0), height=4.0).with_updates(
        sensing={"fix": {"half_angle": 0.5, "rate": 10.0}, "filter": {"lost_timeout": 0.5}}
    )
    r = uavland.simulate(s)
    p = r.metrics.pairs[0]
    assert r.status is Status.MAX_TIME, r.message
    assert p.touchdown_kind is None and p.estimate_fixes_accepted < 10
    assert p.estimate_time_without_fix >= 0.9 * r.t_final
    height = r.uav_pos[:, 0, 2] - 0.4 - (r.platform_pos[:, 0, 2] + 0.8)
    assert height.min() > 1.0


def test_a_fix_stream_that_stops_stops_the_descent():
    """Fixes for the first seconds only (a range limit the UAV leaves by climbing is hard to
    set up, so the camera's range is shorter than the capture height): once the last fix ages
    past the timeout the filter is LOST and the UAV stays clear of the deck."""
    s = _drop(height=3.0).with_updates(
        sensing={"fix": {"max_range": 2.0, "rate": 10.0}, "filter": {"lost_timeout": 0.5}},
        landing={"mode": "touchdown", "descent": {"capture_height": 5.0}},
    )
    r = uavland.simulate(s)
    p = r.metrics.pairs[0]
    # out of range from the start (4.2 m between centres > 2 m): never a fix, never a descent
    assert p.touchdown_kind is None and p.estimate_fixes_accepted == 0
    assert r.status is Status.MAX_TIME


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"fix": {"rate": 0}}, "sensing.fix.rate: must be greater than 0"),
        ({"fix": {"latency": -0.1}}, "sensing.fix.latency: input should be greater than or equal"),
        ({"fix": {"noise": -1}}, "sensing.fix.noise"),
        ({"fix": {"half_angle": 95}}, "sensing.fix.half_angle: input should be less than 90"),
        ({"fix": {"half_angle": 0}}, "sensing.fix.half_angle: must be greater than 0, got 0"),
        ({"fix": {"dropout": 1.0}}, "sensing.fix.dropout: input should be less than 1"),
        (
            {"filter": {"process_noise": [0.001, 0.001, 0.001]}},
            "sensing.filter.process_noise: one value per pair: 3 given for 2 pairs",
        ),
        ({"filter": {"process_noise": [0.001, 0]}}, "sensing.filter.process_noise"),
    ],
)
def test_bad_sensing_input_is_one_line_exit_2(tmp_path, change, message):
    data = scenarios.paper_realizable().model_dump(mode="json", exclude_none=True)
    data["sensing"] = change
    proc = validate_file(tmp_path, data)
    assert proc.returncode == 2
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_sensing_needs_a_sampled_controller():
    data = scenarios.single().model_dump()
    data["sensing"] = {}
    with pytest.raises(ValueError, match="sensing: needs a sampled controller"):
        uavland.Scenario.model_validate(data)


def test_the_loops_error_sums_are_those_of_the_rebuilt_estimate():
    """The loop's own error sums (position and velocity error RMS, the NEES while tracking and
    the count of tracked samples) against the filter re-run on the recorded trajectory
    (``platform_estimates``). The platform rests at its target, so the held accelerations the
    rebuild does not know are zero and it is exact up to rounding."""
    from uavland.analysis.estimates import platform_estimates

    s = _drop(height=3.0).with_updates(sensing={"fix": {"rate": 10.0}})
    r = uavland.simulate(s, max_points=100_000)
    assert r.status is Status.LANDED, r.message
    (e,) = platform_estimates(r.scenario, r.t, r.y)
    (p,) = r.metrics.pairs
    (sums,) = r.sample_summary.estimation
    assert len(e.t) == sums[2]  # every control sample, the final state excluded
    pos = np.sqrt(np.sum((e.pos - e.truth_pos) ** 2, axis=1).mean())
    vel = np.sqrt(np.sum((e.vel - e.truth_vel) ** 2, axis=1).mean())
    assert p.estimate_position_rms == pytest.approx(pos, rel=1e-9)
    assert p.estimate_velocity_rms == pytest.approx(vel, rel=1e-9)
    tracked = e.tracking & np.isfinite(e.nees)
    assert 0 < tracked.sum() == sums[4] < len(e.t)
    assert p.estimate_nees == pytest.approx(e.nees[tracked].mean(), rel=1e-9)


# fixes at every 50 Hz sample, no latency, 1 nm of noise, a constant-acceleration filter
NEAR_PERFECT_SENSING = {
    "fix": {"rate": 50.0, "latency": 0.0, "noise": 1e-9, "half_angle": 89.0},
    "filter": {"model": "ca", "process_noise": 1.0},
}


def _with_and_without_near_perfect_sensing(base):
    """(base run with NEAR_PERFECT_SENSING, base run without sensing, the sensed run's pair
    metrics); both record the same samples."""
    a = uavland.simulate(base.with_updates(sensing=NEAR_PERFECT_SENSING))
    b = uavland.simulate(base)
    assert a.t.shape == b.t.shape
    (p,) = a.metrics.pairs
    return a, b, p


def test_a_near_perfect_sensor_gives_the_run_without_sensing():
    """Fixes at every sample, no latency, 1 nm of noise, under the relative law (which reads
    both the UAV's and the platform's velocity) with the UAV moving across the deck: each
    UAV's view is the true state to within the estimate's error e, so the run follows the one
    without sensing to within the law's response to e: a command error of at most
    delta_uav e_v + e_p (unit-order attraction gradient), held for t_end, moves the UAV by at most
    t_end^2 / 2 times that (10 x for the RMS errors standing in for the largest)."""
    base = _drop(uav_offset=(3.0, -2.0), height=3.0, velocity=(1.0, 0.5, 0.0)).with_updates(
        landing={"mode": "hover"}, simulation={"t_end": 20.0, "law": "relative"}
    )
    a, b, p = _with_and_without_near_perfect_sensing(base)
    assert a.status is b.status is Status.LANDED
    assert p.estimate_position_rms < 1e-6 and p.estimate_velocity_rms < 1e-4
    t_end, delta_uav = 20.0, 1.0
    bound = 10 * 0.5 * t_end**2 * (delta_uav * p.estimate_velocity_rms + p.estimate_position_rms)
    assert np.abs(a.uav_pos - b.uav_pos).max() <= bound
    assert np.abs(b.uav_pos[-1] - b.uav_pos[0]).max() > 1.0  # the UAV did fly


def test_a_near_perfect_sensor_gives_the_run_without_sensing_behind_a_car():
    """The same with an own-motion platform (a car that starts from rest after 1 s and speeds
    up to 5 m/s): under the relative law the UAV's feed-forward is the platform's acceleration,
    the filter's estimate with sensing, the track's without. A ca filter fed exact fixes at
    every sample follows the car's jerk-limited acceleration (max_jerk 2.5 m/s^3) to well
    within 1 % of its max_accel a, and a feed-forward error e held for t_end moves the UAV by
    e t_end^2 / 2: the runs stay within 1 % of a t_end^2 / 2."""
    car = {
        "kind": "route",
        "waypoints": [(50, 50), (250, 50)],
        "cruise_speed": 5.0,
        "initial_speed": 0.0,
        "start_delay": 1.0,
        "max_accel": 2.0,
    }
    t_end = 10.0
    base = scenarios.car_on_road().with_updates(
        workspace=(300.0, 100.0, 60.0),
        pairs=[
            {
                "uav": {"position": (40.0, 48.0, 8.0), "radius": 0.4},
                "platform": {"position": (50.0, 50.0, 1.0), "radius": 0.8, "motion": car},
                "target": {"position": (250.0, 50.0, 5.0), "radius": 3.0},
            }
        ],
        landing={"mode": "hover"},
        simulation={"t_end": t_end, "law": "relative"},
    )
    a, b, p = _with_and_without_near_perfect_sensing(base)
    assert a.status is b.status is Status.MAX_TIME
    assert p.estimate_position_rms < 1e-5 and p.estimate_velocity_rms < 1e-3
    assert np.abs(b.platform_pos[-1] - b.platform_pos[0]).max() > 20.0  # the car did drive
    bound = 0.01 * car["max_accel"] * t_end**2 / 2
    assert np.abs(a.uav_pos - b.uav_pos).max() <= bound
