"""The safety filter and the decentralised views in the sampled loop (``safety:``,
``communication:``).

References: the barrier condition c = h'' + (a1 + a2) h' + a1 a2 h of every gap, computed here
from the run's own recorded states and applied commands (not from the filter's rows); the
exact contact search of the loop (a run that collides without the filter, the same run with
it); the centralised law (decentralised views with unlimited range, no latency and no loss
are the truth, so the run must be the centralised run bit for bit); bad input as one line,
exit 2. The filter's QP itself is tests/test_safety_filter.py's.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from conftest import validate_file

import uavland
from uavland import Scenario, Status
from uavland.loop.safety import SafetySettings
from uavland.scenario import builtins as scenarios

GAINS = scenarios.paper_realizable().gains.model_dump()


def head_on(speed=11.0, amax=1.0, t_end=6.0, x0=60.0, x1=150.0, **sections) -> Scenario:
    """Two UAVs at one height flying at each other at ``speed`` m/s, each attracted to the
    platform under the other's start: with paper-realizable's gains and |a| <= ``amax``
    saturated, the law cannot brake in time (a UAV-UAV contact at t = 3.66 s)."""
    data = dict(
        name="head-on",
        workspace=(210.0, 150.0, 120.0),
        pairs=[
            {
                "uav": {"position": (x0, 75, 100), "velocity": (speed, 0, 0), "radius": 1},
                "platform": {"position": (150, 60, 10), "radius": 4},
                "target": {"position": (150, 60, 10), "radius": 3},
            },
            {
                "uav": {"position": (x1, 75, 100), "velocity": (-speed, 0, 0), "radius": 1},
                "platform": {"position": (60, 90, 10), "radius": 4},
                "target": {"position": (60, 90, 10), "radius": 3},
            },
        ],
        gains=GAINS,
        vehicles={"uav": {"max_accel": amax}, "platform": {"max_accel": 1.0}},
        control={"rate": 50, "saturate": True},
        simulation={"t_end": t_end},
    )
    data.update(sections)
    return Scenario.model_validate(data)


def barrier_values(r, a1, a2, margin=0.0):
    """c = h'' + (a1 + a2) h' + a1 a2 h (K, G) and h (K, G) of every gap at every recorded
    sample but the last (the final state has no command), and a scale (K, G): the norm of c's
    coefficient on the commands. Point masses without drag: the acceleration is the applied
    command. Gaps: every body pair but UAV i on its own platform i, every obstacle, every
    wall."""
    s = r.scenario
    n = s.n
    blocks = r.y[:-1].reshape(-1, n, 4, 3)
    pos = np.concatenate([blocks[:, :, 0], blocks[:, :, 2]], axis=1)
    vel = np.concatenate([blocks[:, :, 1], blocks[:, :, 3]], axis=1)
    acc = r.accel[:-1]
    radius = np.array([p.uav.radius for p in s.pairs] + [p.platform.radius for p in s.pairs])
    cs, hs, scales = [], [], []
    for i in range(2 * n):
        for j in range(i + 1, 2 * n):
            if i < n and j == i + n:
                continue
            d, w, al = pos[:, i] - pos[:, j], vel[:, i] - vel[:, j], acc[:, i] - acc[:, j]
            D = radius[i] + radius[j] + margin
            h = (d * d).sum(1) - D * D
            h1 = 2 * (d * w).sum(1)
            h2 = 2 * (w * w).sum(1) + 2 * (d * al).sum(1)
            cs.append(h2 + (a1 + a2) * h1 + a1 * a2 * h)
            hs.append(h)
            scales.append(2 * np.sqrt(2) * np.linalg.norm(d, axis=1))
    eta = np.asarray(s.workspace, dtype=float)
    for b in range(2 * n):
        r_b = radius[b] + margin
        for a in range(3):
            for sign, h in ((1.0, pos[:, b, a] - r_b), (-1.0, eta[a] - r_b - pos[:, b, a])):
                cs.append(sign * acc[:, b, a] + (a1 + a2) * sign * vel[:, b, a] + a1 * a2 * h)
                hs.append(h)
                scales.append(np.ones_like(h))
    return np.array(cs).T, np.array(hs).T, np.array(scales).T


@pytest.fixture(scope="module")
def unfiltered():
    return uavland.simulate(head_on())


@pytest.fixture(scope="module")
def filtered():
    return uavland.simulate(head_on(safety={"filter": "cbf"}))


def test_the_head_on_scenario_collides_under_saturation_without_the_filter(unfiltered):
    assert unfiltered.status is Status.COLLISION, unfiltered.message
    assert "uav 0 touched uav 1" in unfiltered.message


def test_with_the_filter_it_does_not_collide_and_says_where_it_needed_slack(filtered):
    """Closing at 22 m/s with 1 m/s^2 per UAV, braking alone cannot keep the barrier (137 m
    to stop, 88 m apart): the QP turns infeasible, the least slack is taken, the UAVs pass
    each other without contact, and the message says that the guarantee was lost where."""
    assert filtered.contact is None and filtered.status is not Status.COLLISION, filtered.message
    assert filtered.t_final == pytest.approx(6.0)
    assert filtered.metrics.min_clearance["uav_uav"] > 0
    record = filtered.sample_summary.safety
    assert record["samples"] == 300 and record["samples_filtered"] > 0
    assert record["samples_slack"] > 0 and record["max_slack"] > 0
    assert record["max_slack_at"] == ["uav_uav", 0, 1]
    assert "INFEASIBLE" in filtered.message and "uav_uav (0, 1)" in filtered.message


FEASIBLE = {"filter": "cbf", "a1": 0.5, "a2": 0.5, "margin": 1.0}


def test_the_barrier_condition_holds_at_every_sample_of_the_run():
    """Where the QP is feasible (closing at 12 m/s, gains 0.5 1/s): c >= 0 for every gap at
    every sample, from the run's own states and commands (to the QP's tolerance on the
    unit-norm rows, scaled back by the coefficient norm), and h > 0."""
    r = uavland.simulate(head_on(speed=6.0, t_end=5.0, safety=FEASIBLE))
    record = r.sample_summary.safety
    assert record["samples_slack"] == 0 and record["samples_unsolved"] == 0
    assert record["samples_outside_safe_set"] == 0
    assert r.t.size == 251  # every sample recorded
    c, h, scale = barrier_values(r, 0.5, 0.5, margin=1.0)
    tol = 10 * SafetySettings().eps_coarse * scale
    worst = np.unravel_index(np.argmin(c + tol), c.shape)
    assert np.all(c >= -tol), f"c = {c[worst]:.3g} at sample {worst[0]}, gap {worst[1]}"
    assert np.all(h > 0)
    # not vacuous: the UAV-UAV barrier binds (c at its hold margin, small against its
    # scale), and the law alone breaks the same condition
    assert np.min(c[:, 0] / scale[:, 0]) < 0.05
    free = uavland.simulate(head_on(speed=6.0, t_end=5.0))
    c0, _, scale0 = barrier_values(free, 0.5, 0.5, margin=1.0)
    assert np.any(c0 < -10 * SafetySettings().eps_coarse * scale0)


def test_decentralised_with_perfect_links_is_the_centralised_law():
    """range = inf, latency = 0, loss = 0: every view is the truth, and each vehicle's own law
    evaluation equals the centralised one bit for bit (up to the contact, which the two runs
    must reach at the same instant)."""
    central = uavland.simulate(head_on(t_end=4.0))
    perfect = uavland.simulate(
        head_on(t_end=4.0, communication={"range": float("inf"), "latency": 0.0, "loss": 0.0})
    )
    assert perfect.sample_summary.safety["mean_heard_fraction"] == 1.0
    assert np.array_equal(central.t, perfect.t)
    assert np.array_equal(central.y, perfect.y)
    assert central.message.split(";")[0] == perfect.message.split(";")[0]
    # L at every sample goes out to the views and back: the loop's largest rise of L is the same
    rise = central.metrics.lyapunov_max_rise
    assert rise > 0.0 and perfect.metrics.lyapunov_max_rise == rise


def test_perfect_links_under_a_fractional_delay_are_the_centralised_law():
    """Half a sample of delay: nothing is measured at t = 0, the first command (from the state
    at t_1 - delay) arrives at t_1; through perfect links the run is the centralised one."""
    control = {"rate": 50, "saturate": True, "delay": 0.01}
    central = uavland.simulate(head_on(t_end=0.5, control=control))
    links = {"range": float("inf"), "latency": 0.0, "loss": 0.0}
    perfect = uavland.simulate(head_on(t_end=0.5, control=control, communication=links))
    assert central.scenario.control.delay_fraction == pytest.approx(0.5)
    assert np.all(central.accel[0] == 0) and np.all(np.any(central.accel[1] != 0, axis=-1))
    assert np.array_equal(central.accel, perfect.accel)
    assert np.array_equal(central.y, perfect.y)


def test_decentralised_per_vehicle_filter_with_perfect_links_is_the_centralised_filter():
    safety = {"a1": 1.0, "a2": 1.0, "mode": "per_vehicle"}
    central = uavland.simulate(head_on(t_end=2.0, safety=safety))
    perfect = uavland.simulate(head_on(t_end=2.0, safety=safety, communication={}))
    assert central.sample_summary.safety["samples_filtered"] > 0
    assert np.array_equal(central.y, perfect.y)


def test_a_short_range_changes_the_run_and_the_views_say_so():
    """Out of range the other UAV is not heard and its pair terms drop out: the run differs
    from the centralised one, and fewer than all bodies are heard."""
    central = uavland.simulate(head_on(t_end=2.0))
    short = uavland.simulate(head_on(t_end=2.0, communication={"range": 30.0}))
    heard = short.sample_summary.safety["mean_heard_fraction"]
    assert 0 < heard < 1
    assert not np.array_equal(central.y, short.y)


@pytest.mark.parametrize(
    ("section", "change", "message"),
    [
        ("safety", {"a1": -1.0}, "safety.a1: must be greater than 0"),
        ("safety", {"a2": 0.0}, "safety.a2: must be greater than 0"),
        ("safety", {"margin": -0.1}, "safety.margin"),
        ("safety", {"filter": "mpc"}, "safety.filter"),
        ("communication", {"range": 0.0}, "communication.range: must be > 0"),
        ("communication", {"range": -5.0}, "communication.range: must be > 0"),
        ("communication", {"loss": 1.0}, "communication.loss: input should be less than 1"),
        ("communication", {"loss": -0.1}, "communication.loss: input should be greater than"),
        ("communication", {"latency": -0.1}, "communication.latency"),
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, section, change, message):
    """Every case through the loader (one line naming the field); two through the CLI."""
    from uavland.scenario import load_scenario

    data = scenarios.paper_realizable().model_dump(mode="json", exclude_none=True)
    data[section] = change
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError) as err:
        load_scenario(path)
    assert message in str(err.value) and len(str(err.value).splitlines()) == 1
    if change in ({"a1": -1.0}, {"loss": 1.0}):
        proc = validate_file(tmp_path, data)
        assert proc.returncode == 2
        assert message in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1


def test_the_sections_need_a_sampled_controller_and_limits():
    data = scenarios.single().model_dump()
    for section in ("safety", "communication"):
        with pytest.raises(ValueError, match=f"{section}: needs a sampled controller"):
            uavland.Scenario.model_validate({**data, section: {}})
    data = scenarios.paper_realizable().model_dump()
    data["vehicles"] = {"uav": {"max_accel": 2.0}}
    with pytest.raises(ValueError, match="safety: needs vehicles.platform.max_accel"):
        uavland.Scenario.model_validate({**data, "safety": {}})
    data = scenarios.paper_realizable().model_dump()
    with pytest.raises(ValueError, match="safety.mode: decentralised control needs per_vehicle"):
        uavland.Scenario.model_validate({**data, "safety": {"mode": "joint"}, "communication": {}})
