"""Vehicle limits, presets, the envelope metrics of a run, and `uavland check`."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import uavland
from uavland import cli
from uavland.analysis.feasibility import check_scenario, time_over
from uavland.fileformat import InputError
from uavland.model import potentials as pt
from uavland.model.state import unpack
from uavland.scenario import parse_scenario
from uavland.scenario.vehicles import PRESETS


def _with_vehicles(scenario, vehicles):
    data = scenario.model_dump()
    data["vehicles"] = vehicles
    return uavland.Scenario.model_validate(data)


def _law_at_t0(scenario):
    """|a(0)| per body from the numpy gradient of L (independent of the compiled kernels)."""
    x0 = scenario.initial_state()
    params = scenario.params
    s = unpack(x0)
    vel = np.concatenate([s.uav_vel, s.platform_vel])
    delta = np.concatenate([params.delta_uav, params.delta_platform])
    grad = pt.gradient(x0, params)  # the exact law's f is grad of the potential part of L
    return np.linalg.norm(-(delta * vel + grad), axis=-1)


def test_table1_peak_accelerations_are_those_at_t0(paper, table1_exact):
    """Issue 11: UAVs about 340 and 600 m/s^2, platforms 5400-6100 m/s^2, at t = 0."""
    a0 = _law_at_t0(paper)
    m = table1_exact.metrics
    n = paper.n
    peaks = [p.uav_peak_accel for p in m.pairs] + [p.platform_peak_accel for p in m.pairs]
    np.testing.assert_allclose(peaks, a0, rtol=1e-9)
    assert 330 < a0[0] < 345 and 595 < a0[1] < 610
    assert np.all((5400 < a0[n:]) & (a0[n:] < 6100))
    assert table1_exact.status is uavland.Status.LANDED  # no limits: Table I unchanged
    assert m.envelope_ok and m.envelope_violations == []
    assert all(p.uav_time_over_accel is None for p in m.pairs)


def test_peak_speed_is_the_largest_sampled_speed(table1_exact):
    r = table1_exact
    speed = np.linalg.norm(r.uav_vel, axis=-1).max(axis=0)
    assert [p.uav_peak_speed for p in r.metrics.pairs] == pytest.approx(speed, rel=0)
    assert 10 < speed.min() < 30  # the paper's UAVs fly at 15-23 m/s


def test_presets_resolve_to_numbers_in_the_dump(paper):
    s = _with_vehicles(
        paper, {"uav": "crazyflie", "platform": {"preset": "jackal", "max_speed": 1}}
    )
    dumped = s.model_dump()["vehicles"]
    assert dumped["uav"] == {
        "preset": "crazyflie",
        "max_accel": PRESETS["crazyflie"].max_accel,
        "max_speed": PRESETS["crazyflie"].max_speed,
    }
    assert dumped["platform"]["max_speed"] == 1.0  # the override wins
    assert dumped["platform"]["max_accel"] == PRESETS["jackal"].max_accel
    assert uavland.Scenario.model_validate(s.model_dump()) == s


@pytest.mark.parametrize(
    ("vehicles", "where"),
    [
        ({"uav": {"max_accel": 0}}, "vehicles.uav.max_accel"),
        ({"uav": {"max_speed": -2}}, "vehicles.uav.max_speed"),
        ({"uav": "no-such-drone"}, "vehicles.uav"),
        ({"platform": "crazyflie"}, "vehicles"),
        ({"uav": {"max_jerk": 3}}, "vehicles.uav"),
    ],
)
def test_bad_limits_are_one_line_errors(paper, vehicles, where):
    data = paper.model_dump(mode="json")
    data["vehicles"] = vehicles
    with pytest.raises(InputError) as err:
        parse_scenario(yaml.safe_dump(data))
    assert str(err.value).startswith(where)
    assert "\n" not in str(err.value)


def test_run_over_its_limits_says_so(paper):
    s = _with_vehicles(paper, {"uav": "px4-1kg", "platform": "turtlebot3"})
    r = uavland.simulate(s, t_end=50.0)
    assert r.status is uavland.Status.ENVELOPE_EXCEEDED
    assert not r.status.ok
    assert "vehicle limits exceeded" in r.message and "uav 1 |a| peaked at 602" in r.message
    m = r.metrics
    assert not m.envelope_ok
    for p in m.pairs:
        assert 0 < p.uav_time_over_accel < 50 and 0 < p.platform_time_over_speed <= 50
    with pytest.raises(uavland.SimulationFailed):
        r.raise_for_status()


def test_generous_limits_keep_the_status(paper):
    s = _with_vehicles(paper, {"uav": {"max_accel": 1e4, "max_speed": 100}})
    r = uavland.simulate(s, t_end=20.0)
    assert r.status is uavland.Status.MAX_TIME and r.metrics.envelope_ok


def test_time_over_linear_and_held():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    v = np.array([[0.0], [2.0], [2.0], [0.0]])  # over 1 from t = 0.5 to 2.5
    assert time_over(t, v, 1.0)[0] == pytest.approx(2.0)
    assert time_over(t, v, 1.0, hold=True)[0] == pytest.approx(2.0)  # [1, 3) held at 2
    assert time_over(t, v, 5.0)[0] == 0.0


def test_accel_survives_save_and_load(table1_exact, tmp_path):
    path = table1_exact.save(tmp_path / "r.npz")
    back = uavland.Result.load(path)
    np.testing.assert_array_equal(back.accel, table1_exact.accel)


def test_check_paper_at_50_hz_names_the_infeasible_items(paper):
    s = _with_vehicles(paper, {"uav": "crazyflie", "platform": "turtlebot3"})
    check = check_scenario(s, rate=50.0)
    assert not check.feasible
    failed = {item.name: item for item in check.failures}
    assert {"uav_accel", "platform_accel", "delta_platform[x]", "delta_platform[z]"} <= set(failed)
    dz = failed["delta_platform[z]"]
    assert dz.value == pytest.approx(1e6 / 50) and "2e+04 >= 2" in dz.text
    passed = {item.name: item for item in check.items if item.ok}
    assert passed["delta_uav[x]"].value == pytest.approx(20 / 50)  # 0.4 < 2: stable
    assert failed["uav_accel"].value == pytest.approx(_law_at_t0(paper)[:2].max(), rel=1e-9)


def test_check_cli_exit_codes(paper, tmp_path, capsys):
    assert cli.main(["check", "paper", "--rate", "50"]) == cli.EXIT_RUN_FAILED
    out = capsys.readouterr().out
    assert "delta_platform[z] = 1e+06 1/s at 50 Hz: delta*h = 2e+04 >= 2" in out
    assert "NOT feasible" in out
    easy = paper.model_dump(mode="json")
    easy["gains"]["delta_platform"] = [10, 10, 10]
    path = tmp_path / "easy.yaml"
    path.write_text(yaml.safe_dump(easy))
    assert cli.main(["check", str(path), "--rate", "50"]) == cli.EXIT_OK
    assert "feasible" in capsys.readouterr().out
    assert cli.main(["check", "paper", "--rate", "-5"]) == cli.EXIT_INPUT
    assert cli.main(["check", "paper", "--json"]) == cli.EXIT_OK
    data = json.loads(capsys.readouterr().out)
    assert data["feasible"] is True and data["items"][0]["name"] == "uav_accel"


def test_cut_run_accelerations_are_the_models_commanded_ones():
    """With an interaction radius the diagnostics give no accelerations: simulate() takes them
    from the compiled xdot it also makes for the dense output, and they are the commanded
    accelerations -(delta v + f) of the numpy law at every sample (the cut is far beyond
    every pair here, so the cut law is the paper's)."""
    from uavland.analysis.feasibility import commanded_acceleration
    from uavland.model.control import get_law

    sc = uavland.scenarios.random(6, 2, seed=3)
    r = uavland.simulate(sc, t_end=5.0, interaction_radius=1e4, max_points=12)
    law = get_law(r.law)
    expected = commanded_acceleration(r.y, sc.params, law)  # numpy, no kernels
    scale = np.max(np.abs(expected))
    assert r.accel.shape == expected.shape
    assert np.max(np.abs(r.accel - expected)) <= 1e-9 * scale


def _piecewise_linear_reference(t, v, limit, hold):
    """Time over ``limit`` of one column, from a fine grid (midpoints of 2e5 cells a segment):
    each crossing is placed to within one cell, so the error is at most (crossings) cells."""
    cells = 200_000
    total = 0.0
    for k in range(t.size - 1):
        s = (np.arange(cells) + 0.5) / cells
        inside = np.full(cells, v[k]) if hold else v[k] + s * (v[k + 1] - v[k])
        total += (t[k + 1] - t[k]) * np.count_nonzero(inside > limit) / cells
    return total


def test_time_over_against_a_fine_grid():
    """Uneven steps, up and down crossings of unequal slopes, a segment that stays over: the
    interpolated time (the default) and the held one against a fine-grid count."""
    t = np.array([0.0, 0.5, 2.0, 2.25, 4.0, 5.0, 7.5])
    v = np.array(
        [[0.0, 5.0], [3.0, 5.0], [2.5, 0.0], [0.2, 4.0], [4.0, 4.0], [0.5, 1.2], [1.0, 0.0]]
    )
    limit = 1.0
    for hold in (False, True):
        got = time_over(t, v, limit, hold=hold) if hold else time_over(t, v, limit)
        for j in range(v.shape[1]):
            want = _piecewise_linear_reference(t, v[:, j], limit, hold)
            cell = np.max(np.diff(t)) / 200_000
            assert abs(got[j] - want) <= 2 * t.size * cell, (hold, j, got[j], want)
    # the two rules differ here: a crossing of 0 -> 3 on [0, 0.5] is over for 1/3 of it
    assert time_over(t[:2], v[:2, :1], limit)[0] == pytest.approx(0.5 * 2 / 3, rel=1e-9)
    assert time_over(t[:2], v[:2, :1], limit, hold=True)[0] == 0.0


def test_time_over_of_a_body_resting_on_its_limit_is_zero_and_silent():
    """Samples exactly on the (rounded) limit are not over it; the 0/0 of the crossing fraction
    there is masked out, and numpy prints no warning."""
    import warnings

    from uavland.scenario.vehicles import ROUNDING

    limit = 2.0
    edge = limit * (1.0 + ROUNDING)
    t = np.array([0.0, 1.0, 2.0, 3.0])
    v = np.array([[edge], [edge], [3.0], [edge]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = time_over(t, v, limit)[0]
    assert got == pytest.approx(2.0, rel=1e-9)  # over on (1, 3), on the limit elsewhere


def test_a_rate_of_exactly_delta_over_two_is_unstable(paper):
    """delta h = 2 gives |1 - delta h| = 1: not a stable loop (the check says so, and
    unstable_gains lists the gain); a little faster it is stable, and says "< 2"."""
    from uavland.analysis.feasibility import lowest_stable_rate, unstable_gains

    delta = float(paper.params.delta_uav[:, 0].max())
    edge = lowest_stable_rate(delta)
    assert edge == delta / 2
    at = {item.name: item for item in check_scenario(paper, rate=edge).items}["delta_uav[x]"]
    assert not at.ok and at.value == 2.0 and "delta*h = 2 >= 2" in at.text
    assert "delta_uav[x]" in {name for name, _, _ in unstable_gains(paper.params, edge)}
    faster = {item.name: item for item in check_scenario(paper, rate=1.25 * edge).items}
    assert faster["delta_uav[x]"].ok and "delta*h = 1.6 < 2, stable" in faster["delta_uav[x]"].text
    assert "delta_uav[x]" not in {name for name, _, _ in unstable_gains(paper.params, 1.25 * edge)}


def test_unstable_gains_of_planar_platforms_skip_only_their_z(paper):
    """Planar platforms hold z (delta_platform[z] never acts); every other gain is still
    checked: at 50 Hz the paper's delta_platform x, y = 1000 1/s give delta h = 20."""
    from uavland.analysis.feasibility import unstable_gains

    planar = uavland.Scenario.model_validate({**paper.model_dump(), "platform_motion": "planar"})
    assert planar.params.planar
    free = unstable_gains(paper.params, 50.0)
    assert [name for name, _, _ in free] == [
        "delta_platform[z]",
        "delta_platform[x]",
        "delta_platform[y]",
    ]
    got = unstable_gains(planar.params, 50.0)
    assert got == [("delta_platform[x]", 1000.0, 20.0), ("delta_platform[y]", 1000.0, 20.0)]


def test_check_lines_name_the_rate_and_the_units(paper):
    """The report's head names the control rate (or continuous control); an acceleration line
    gives the peak in g as well, a speed line does not."""
    s = _with_vehicles(paper, {"uav": "crazyflie", "platform": "turtlebot3"})
    sampled = check_scenario(s, rate=50.0)
    assert sampled.lines()[0] == f"{s.name} (control rate 50 Hz): NOT feasible"
    continuous = check_scenario(s)
    assert continuous.lines()[0] == f"{s.name} (continuous control): NOT feasible"
    items = {item.name: item for item in continuous.items}
    a0 = items["uav_accel"].value
    assert f"|a(0)| = {a0:.4g} m/s^2 = {a0 / 9.81:.3g} g (uav 1)" in items["uav_accel"].text
    speed = items["uav_speed"]
    assert speed.text.startswith(f"uav peak |v(0)| = {speed.value:.4g} m/s (uav ")
    assert " g " not in speed.text and not speed.text.endswith(" g")
    assert len(continuous.lines()) == 1 + len(continuous.items)
    for line, item in zip(continuous.lines()[1:], continuous.items, strict=True):
        assert line == f"  {'ok  ' if item.ok else 'FAIL'} {item.text}"
    assert {item.ok for item in continuous.items} == {True, False}


def test_violations_report_every_exceeded_limit_with_its_time():
    """An Envelope with its first limit kept and the later ones exceeded: one phrase each for
    the exceeded ones, worst body first, with the time it spent over."""
    from uavland.analysis.feasibility import Envelope

    env = Envelope(
        uav_peak_accel=np.array([3.0, 4.0]),
        uav_peak_speed=np.array([12.0, 15.0]),
        platform_peak_accel=np.array([1.0, 1.0]),
        platform_peak_speed=np.array([2.0, 0.5]),
        time_over={
            "uav_accel": np.zeros(2),
            "uav_speed": np.array([1.25, 2.5]),
            "platform_accel": np.array([0.25, 0.5]),
            "platform_speed": np.array([0.75, 0.0]),
        },
        limits={"uav_accel": 5.0, "uav_speed": 10.0, "platform_accel": 0.5, "platform_speed": 1.0},
    )
    assert not env.ok
    assert env.violations() == [
        "uav 1 |v| peaked at 15 > 10 m/s for 2.5 s (and 1 more)",
        "platform 0 |a| peaked at 1 > 0.5 m/s^2 for 0.25 s (and 1 more)",
        "platform 0 |v| peaked at 2 > 1 m/s for 0.75 s",
    ]


def test_sampled_envelope_has_times_only_for_the_limits_set(paper):
    """A sampled run with only the UAVs' acceleration limited: that time is measured (over
    every control sample), the limits not set have none."""
    s = _with_vehicles(paper, {"uav": {"max_accel": 400.0}})
    r = uavland.simulate(s, t_end=0.5, rate=50)
    assert r.sampled
    m = r.metrics
    times = [p.uav_time_over_accel for p in m.pairs]
    assert all(isinstance(x, float) for x in times)
    # UAV 1 starts at about 600 m/s^2 (test_table1_peak_accelerations_are_those_at_t0)
    assert times[1] >= 1.0 / 50
    for p in m.pairs:
        assert p.uav_time_over_speed is None
        assert p.platform_time_over_accel is None and p.platform_time_over_speed is None


def test_commanded_acceleration_of_a_cut_model_drops_the_far_pairs():
    """With an interaction radius R, bodies farther apart than R do not push each other: each
    of two pairs 100 m apart (R = 40 m) gets the command it gets alone (numpy law, no cut),
    and without R the other pair's repulsion changes it by more than the tolerance."""
    from uavland.analysis.feasibility import commanded_acceleration
    from uavland.model.control import accelerations, get_law

    def pair(x):
        return {
            "uav": {"position": (x, 100, 40), "velocity": (1, -2, -3), "radius": 1},
            "platform": {"position": (x + 5, 90, 10), "velocity": (0, 1, 0), "radius": 4},
            "target": {"position": (x + 10, 120, 10)},
        }

    def scenario(xs):
        return uavland.Scenario(name="far", workspace=(300, 200, 120), pairs=[pair(x) for x in xs])

    both, law = scenario([50, 150]), get_law("exact")
    x0 = both.initial_state()
    singles = [scenario([x]) for x in (50, 150)]
    alone = [accelerations(one.initial_state(), one.params, law) for one in singles]
    # rows: UAVs, then platforms
    want = np.stack([alone[0][0], alone[1][0], alone[0][1], alone[1][1]])
    cut = commanded_acceleration(x0[None, :], both.params, law, 40.0)[0]
    scale = np.max(np.abs(want))
    assert np.max(np.abs(cut - want)) <= 1e-12 * scale
    uncut = commanded_acceleration(x0[None, :], both.params, law)[0]
    assert np.max(np.abs(uncut - want)) > 1e-9 * scale


def test_commanded_acceleration_without_kernels_is_the_numpy_law(paper):
    """A law with no compiled kernel (a user law) takes the numpy path: the same commands as
    the exact law's kernels at states along a run, to rounding: 1e-12 relative plus 1e-10
    m/s^2 (a command is a difference of terms up to delta |v| ~ 1e3 m/s^2, as in
    test_cvode_jit's assert_same_acceleration)."""
    from uavland.analysis.feasibility import commanded_acceleration
    from uavland.model.control import ExactGradientLaw, get_law

    class UserExact(ExactGradientLaw):
        name = "user-exact-feasibility"

    r = uavland.simulate(paper, t_end=20.0, max_points=6)
    numpy_rows = commanded_acceleration(r.y, paper.params, UserExact())
    kernel_rows = commanded_acceleration(r.y, paper.params, get_law("exact"))
    assert numpy_rows.shape == (r.t.size, 2 * paper.n, 3)
    assert np.all(np.abs(numpy_rows - kernel_rows) <= 1e-12 * np.abs(kernel_rows) + 1e-10)
