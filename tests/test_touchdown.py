"""Touchdown mode: the deck event, its outcomes, the landing phase, platforms with their own motion.

References: the deck plane's gap at the event (zero to rounding, from the run's own state), the
soft limits applied to the recorded speeds, the platform tracks of uavland.plants (which the
loop must follow at every sample), and the paper's scenario, which must not move (hover mode).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import validate_file

import uavland
from uavland import Status
from uavland.plants.route import route_track
from uavland.plants.ship import ship_track
from uavland.scenario import builtins as scenarios
from uavland.solvers.touchdown import LANDED

RATE = 50.0


def _drop(uav_offset=(0.0, 0.0), height=3.0, velocity=(0.0, 0.0, 0.0), rate=RATE, **landing):
    """One pair: a platform (radius 0.8 m, deck radius 0.8 m) resting at (50, 50, 5), its
    target under it, the UAV (radius 0.4 m) ``height`` m above the deck, ``uav_offset`` m
    across it; gentle gains, touchdown mode (the options in ``landing``)."""
    px, py, pz = 50.0, 50.0, 5.0
    lift = 0.8 + 0.4 + height
    return uavland.Scenario(
        name="drop",
        workspace=(100.0, 100.0, 60.0),
        pairs=[
            {
                "uav": {
                    "position": (px + uav_offset[0], py + uav_offset[1], pz + lift),
                    "velocity": velocity,
                    "radius": 0.4,
                },
                "platform": {"position": (px, py, pz), "radius": 0.8},
                "target": {"position": (px, py, pz), "radius": 3.0},
            }
        ],
        gains={
            "beta": 0.01,
            "gamma": 0.01,
            "delta_uav": 1.0,
            "delta_platform": (10.0, 10.0, 10.0),
        },
        control={"rate": rate},
        landing={"mode": "touchdown", **landing},
        simulation={"t_end": 60.0},
    )


def _deck_gap(x, rp=0.4, rv=0.8):
    """The lowest point of the UAV over the (flat) deck plane of pair 0 at state x, m."""
    return (x[2] - rp) - (x[8] + rv)


def test_hover_stays_the_default_and_table_one_is_unchanged():
    paper = scenarios.paper()
    assert paper.landing.mode == "hover"
    explicit = paper.with_updates(landing={"mode": "hover"})
    a = uavland.simulate(paper, t_end=50.0)
    b = uavland.simulate(explicit, t_end=50.0)
    assert np.array_equal(a.y, b.y) and a.status is b.status is Status.MAX_TIME
    assert all(p.touchdown_kind is None for p in a.metrics.pairs)


def test_soft_touchdown_then_held_on_the_deck():
    r = uavland.simulate(_drop())
    assert r.status is Status.LANDED, r.message
    p = r.metrics.pairs[0]
    assert p.touchdown_kind == "soft" and p.landed and p.landing_time == p.touchdown_time
    limits = r.scenario.landing
    assert 0 < p.touchdown_vertical_speed <= limits.max_vertical_speed
    assert p.touchdown_horizontal_speed <= limits.max_horizontal_speed
    assert p.touchdown_offset <= 0.8
    # the final descent: at its set speed relative to the deck (to the loop's settling)
    assert p.touchdown_vertical_speed == pytest.approx(limits.descent.speed, rel=0.02)
    assert p.touchdown_descent_start is not None and p.touchdown_descent_start < p.touchdown_time
    # held: after touchdown the UAV keeps its offset from the platform, at its velocity
    after = r.t > p.touchdown_time + 1.0 / RATE
    rel = r.uav_pos[after, 0] - r.platform_pos[after, 0]
    assert np.ptp(rel, axis=0).max() <= 1e-9
    assert np.abs(r.uav_vel[after, 0] - r.platform_vel[after, 0]).max() <= 1e-12
    # the UAV's lowest point sits on the deck plane
    assert abs(rel[-1, 2] - (0.8 + 0.4)) <= 1e-9
    assert "landing phase" in r.message  # L is not claimed through the descent


def test_hard_touchdown_stops_at_the_deck_plane_between_samples():
    # the descent arrives at 0.3 m/s; a 0.1 m/s limit makes that hard; at 7 Hz the crossing
    # falls between samples and must be located there, not at a sample
    r = uavland.simulate(_drop(max_vertical_speed=0.1, rate=7.0, height=3.1))
    assert r.status is Status.HARD_LANDING, r.message
    assert "touched down hard" in r.message
    p = r.metrics.pairs[0]
    assert p.touchdown_kind == "hard" and not p.landed and p.hard_landing
    assert p.touchdown_deck_quiescent and "deck quiescent" in r.message  # the descent waited
    t = r.t_final
    assert t == pytest.approx(p.touchdown_time, abs=1e-12)
    assert abs(t * 7.0 - round(t * 7.0)) > 1e-6  # not a sample time
    assert abs(_deck_gap(r.y[-1])) <= 1e-9 * (1.0 + abs(r.y[-1][2]))


def test_a_hard_touchdown_on_a_deck_that_is_not_quiescent_says_it_was_moving():
    # falling at 3 m/s from 0.2 m onto a deck whose creep exceeds a 1e-9 m/s heave limit
    never = {"roll": 2.5, "pitch": 1.5, "heave_rate": 1e-9}
    r = uavland.simulate(_drop(height=0.2, velocity=(0, 0, -3.0), quiescent=never))
    assert r.status is Status.HARD_LANDING, r.message
    p = r.metrics.pairs[0]
    assert p.touchdown_kind == "hard" and p.touchdown_deck_quiescent is False
    assert "deck moving" in r.message and "quiescent" not in r.message


def test_meeting_the_plane_beside_the_deck_is_a_missed_deck():
    # the UAV falls fast just outside the disc: between deck radius and deck radius + rp
    r = uavland.simulate(_drop(uav_offset=(1.0, 0.0), height=0.2, velocity=(0, 0, -3.0)))
    assert r.status is Status.MISSED_DECK, r.message
    p = r.metrics.pairs[0]
    assert p.touchdown_kind == "missed"
    assert 0.8 < p.touchdown_offset <= 0.8 + 0.4
    assert abs(_deck_gap(r.y[-1])) <= 1e-9 * (1.0 + abs(r.y[-1][2]))


def test_striking_the_platforms_side_is_a_collision():
    # level with the platform's centre, flying at its side: below the deck, no deck event
    s = _drop(uav_offset=(3.0, 0.0), height=-1.2, velocity=(-4.0, 0.0, 0.0))
    r = uavland.simulate(s)
    assert r.status is Status.COLLISION, r.message
    assert r.contact is not None and r.metrics.pairs[0].touchdown_kind is None


def test_the_uav_waits_above_a_deck_that_is_never_quiescent():
    """The final descent needs a quiescent deck: a heave-rate limit the resting platform's
    creep always exceeds keeps the UAV at the capture height, never touching down."""
    r = uavland.simulate(
        _drop(quiescent={"roll": 2.5, "pitch": 1.5, "heave_rate": 1e-9}, height=3.0)
    )
    assert r.status is Status.MAX_TIME, r.message
    assert r.metrics.pairs[0].touchdown_kind is None
    height = r.uav_pos[:, 0, 2] - 0.4 - (r.platform_pos[:, 0, 2] + 0.8)
    capture = r.scenario.landing.descent.capture_height
    late = r.t > 30.0
    assert np.all(height > 0.5) and np.abs(height[late] - capture).max() < 0.05


def test_paper_realizable_touches_down_softly():
    s = scenarios.paper_realizable().with_updates(landing={"mode": "touchdown"})
    r = uavland.simulate(s)
    # Every pair lands softly; once UAV 1 is held on its deck, platform 1 (no longer slowed by
    # its UAV's pull) runs 1 % over its 2 m/s limit for about 5 s, and the status says so.
    assert r.status is Status.ENVELOPE_EXCEEDED, r.message
    assert "every pair landed" in r.message
    assert [v.split(" |")[0] for v in r.metrics.envelope_violations] == ["platform 1"]
    assert 2.0 < r.metrics.pairs[1].platform_peak_speed < 2.05
    for p in r.metrics.pairs:
        assert p.touchdown_kind == "soft"
        assert p.touchdown_offset <= 0.1 and p.touchdown_vertical_speed <= 0.31
    from uavland.output.runfolder import summary_of

    summary = summary_of(
        r, scenario_text="", scenario_source="built-in", wall_time_s=0.0, command=["uavland"]
    )
    pair = summary["metrics"]["pairs"][0]
    assert {"touchdown_time", "touchdown_vertical_speed", "touchdown_offset"} <= set(pair)


def test_car_on_road_lands_within_30_cm_and_follows_its_track():
    s = scenarios.car_on_road()
    r = uavland.simulate(s)
    assert r.status is Status.LANDED, r.message
    p = r.metrics.pairs[0]
    assert p.touchdown_kind == "soft" and p.touchdown_offset < 0.3
    # the platform is on the car's track at every recorded sample
    motion = s.pairs[0].platform.motion
    track = route_track(motion.to_spec(height=s.pairs[0].platform.position[2]), r.t_final + 1)
    want = track.states(r.t[:-1]).pos
    np.testing.assert_allclose(r.platform_pos[:-1, 0], want, atol=1e-9)


def test_ship_deck_touches_down_in_a_quiescent_window():
    s = scenarios.ship_deck()
    r = uavland.simulate(s)
    assert r.status is Status.LANDED, r.message
    p = r.metrics.pairs[0]
    assert p.touchdown_kind == "soft" and p.touchdown_deck_quiescent
    # the deck's attitude and heave rate at the touchdown, from the ship's own track
    pair = s.pairs[0].platform
    track = ship_track(pair.motion.to_spec(), pair.position, t_end=r.t_final + 1)
    state = track.states(np.array([p.touchdown_time]))
    q = s.landing.quiescent
    k = int(np.floor(p.touchdown_time * RATE))  # the sample the interval started from
    at = track.states(np.array([k / RATE]))
    assert abs(at.att[0, 0]) <= math.radians(q.roll) and abs(at.att[0, 1]) <= math.radians(q.pitch)
    assert abs(at.vel[0, 2]) <= q.heave_rate
    assert state.pos.shape == (1, 3)


def test_convoy_lands_every_uav_on_a_car():
    r = uavland.simulate(scenarios.convoy())
    assert r.status is Status.LANDED, r.message
    assert all(p.touchdown_kind == "soft" for p in r.metrics.pairs)
    assert sorted(r.pairing) == [0, 1, 2]


@pytest.mark.parametrize(
    ("where", "change", "message"),
    [
        ("motion", {"kind": "boat"}, "pairs[0].platform.motion.kind: unknown kind 'boat'"),
        ("motion", {"waypoints": [[1, 2]]}, "pairs[0].platform.motion.waypoints: expected at"),
        ("motion", {"cruise_speed": -3}, "pairs[0].platform.motion.cruise_speed: must be"),
        ("platform", {"deck_radius": 0}, "pairs[0].platform.deck_radius: must be greater than 0"),
        ("platform", {"position": [150, 80, 1.0]}, "pairs[0].platform.position: the route starts"),
        ("landing", {"mode": "crash"}, "landing.mode: input should be 'hover' or 'touchdown'"),
    ],
)
def test_bad_touchdown_input_is_one_line_exit_2(tmp_path, where, change, message):
    data = scenarios.car_on_road().model_dump(mode="json", exclude_none=True)
    target = {
        "motion": data["pairs"][0]["platform"]["motion"],
        "platform": data["pairs"][0]["platform"],
        "landing": data["landing"],
    }[where]
    target.update(change)
    proc = validate_file(tmp_path, data)
    assert proc.returncode == 2
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert "Traceback" not in proc.stderr


def test_a_sea_state_out_of_range_is_one_line(tmp_path):
    data = scenarios.ship_deck().model_dump(mode="json", exclude_none=True)
    data["pairs"][0]["platform"]["motion"]["sea_state"] = 12
    proc = validate_file(tmp_path, data)
    assert proc.returncode == 2
    assert "pairs[0].platform.motion.sea_state: input should be less than or equal to 8" in (
        proc.stderr
    )


def test_touchdown_and_own_motion_need_a_sampled_controller():
    data = scenarios.car_on_road().model_dump()
    data["control"] = {"rate": None}
    with pytest.raises(ValueError, match="touchdown needs a sampled controller"):
        uavland.Scenario.model_validate(data)
    data["landing"] = {"mode": "hover"}
    with pytest.raises(ValueError, match="its own motion needs control.rate"):
        uavland.Scenario.model_validate(data)


def test_a_saved_touchdown_run_loads_with_its_touchdowns(tmp_path):
    r = uavland.simulate(_drop())
    loaded = uavland.Result.load(r.save(tmp_path / "r.npz"))
    a, b = r.metrics.pairs[0], loaded.metrics.pairs[0]
    assert (a.touchdown_time, a.touchdown_kind, a.touchdown_offset) == (
        b.touchdown_time,
        b.touchdown_kind,
        b.touchdown_offset,
    )
    assert loaded.status is r.status
    # each pair's phase at the end: held on its deck after the soft touchdown, saved and loaded
    np.testing.assert_array_equal(r.sample_summary.phases, [LANDED])
    np.testing.assert_array_equal(loaded.sample_summary.phases, [LANDED])


def test_stop_at_touchdown_ends_the_run_at_the_last_soft_touchdown():
    # landing.stop: touchdown: the same run as to t_end up to the last pair's soft touchdown,
    # ended there (status landed, the message says where and why), nothing flown after it
    s = scenarios.paper_realizable().with_updates(landing={"mode": "touchdown"})
    full = uavland.simulate(s, max_points=None)
    stopped = uavland.simulate(
        s.with_updates(landing={"mode": "touchdown", "stop": "touchdown"}), max_points=None
    )
    last = max(p.touchdown_time for p in full.metrics.pairs)
    assert stopped.status is Status.LANDED, stopped.message
    assert "landing.stop: touchdown" in stopped.message and "every pair landed" in stopped.message
    assert stopped.t_final == last < full.t_final
    for a, b in zip(full.metrics.pairs, stopped.metrics.pairs, strict=True):
        assert (a.touchdown_time, a.touchdown_kind, a.touchdown_offset) == (
            b.touchdown_time,
            b.touchdown_kind,
            b.touchdown_offset,
        )
    # every control sample before the stop is the full run's, bit for bit
    k = stopped.t.size - 1
    assert np.array_equal(stopped.t[:k], full.t[:k])
    assert np.array_equal(stopped.y[:k], full.y[:k])
    # the state where it stopped: every UAV on its deck plane
    for i in range(s.n):
        rel = stopped.uav_pos[-1, i] - stopped.platform_pos[-1, i]
        reach = s.pairs[i].uav.radius + s.pairs[i].platform.radius
        assert abs(rel[2] - reach) <= 1e-9 * reach


def test_stop_at_touchdown_runs_to_t_end_when_a_pair_does_not_land():
    r = uavland.simulate(_drop(stop="touchdown").with_updates(simulation={"t_end": 2.0}))
    assert r.status is Status.MAX_TIME and r.t_final == 2.0, r.message


def test_stop_at_touchdown_needs_touchdown_mode(tmp_path):
    data = scenarios.car_on_road().model_dump(mode="json", exclude_none=True)
    data["landing"] = {"mode": "hover", "stop": "touchdown"}
    data["pairs"][0]["platform"].pop("motion")
    proc = validate_file(tmp_path, data)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "landing.stop: stop: touchdown needs landing.mode: touchdown" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
