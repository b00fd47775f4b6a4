"""``plant.uav.dynamics: rotorpy``: RotorPy's own Multirotor and SE3Control flying the closed loop.

References: RotorPy 3.0.0 itself. One control interval flown by RotorPy
(``fly_interval_rotorpy_into``) against the compiled ``fly_interval`` (the same report and
status); the closed loop of examples/paper-realizable-quadrotor.yaml flown by RotorPy (its
solve_ivp at DOP853, rtol = atol = 1e-12) against the compiled plant, within the compiled RK4's
Richardson estimate (the bound of tests/test_quadrotor_plant.py's equality tests); the same
example to its end on RotorPy's default RK45 (slow) against the compiled run's touchdowns.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import import_rotorpy

import uavland
from uavland import Status
from uavland.analysis.plant import plant_summary
from uavland.output.runfolder import summary_lines, write_run
from uavland.plants import quadrotor as Q
from uavland.plants.quadrotor_params import quad_params
from uavland.solvers import plant_loop as pl

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper-realizable-quadrotor.yaml"
sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_touchdown import _drop  # noqa: E402

TIGHT = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}
# SE3Control in numpy against the compiled law: the same arithmetic, rounded apart
ROUNDING = 64 * np.finfo(float).eps
SHORT = 1.0  # s of flight of the example in the default suite (50 control samples)


def _example(t_end: float | None, **uav) -> uavland.Scenario:
    """The example with ``uav`` set in its plant.uav, to ``t_end`` (None: the file's, 300 s)."""
    data = uavland.Scenario.from_file(EXAMPLE).model_dump(mode="json")
    data["plant"]["uav"].update(uav)
    if t_end is not None:
        data["simulation"]["t_end"] = t_end
    return uavland.Scenario.model_validate(data)


def _ref_tol(inner_steps: int, y) -> np.ndarray:
    """DOP853's error control at rtol = atol = 1e-12 over ``inner_steps`` inner steps (the
    reference term of test_quadrotor_plant's equality tests)."""
    return inner_steps * 10 * 1e-12 * (1.0 + np.abs(y))


# -- one control interval -------------------------------------------------------------------------


def test_one_interval_flown_by_rotorpy_reports_as_the_compiled_plant():
    """Commands inside the limits, beyond the tilt limit, below the thrust floor and beyond the
    rotors (every limit bit), in wind: RotorPy's interval (DOP853 at 1e-12) ends within the
    compiled RK4's Richardson estimate of it plus DOP853's tolerance, with the same status, the
    same times at each limit and inner steps, and every other report slot within the same
    bound carried through (the slot's own Richardson estimate, plus rounding)."""
    import_rotorpy()
    qp = quad_params("crazyflie")
    prm = Q.QuadrotorParams.from_quad_params(qp)
    settings = Q.LowLevelSettings(max_tilt=math.radians(25.0), inner_rate=200.0)
    p, c = prm.pack(), settings.pack(prm)
    h = 0.02 / round(0.02 * settings.inner_rate)  # the inner step, one RK4 step (tau_m / 5 above)
    half = Q.LowLevelSettings(max_tilt=settings.max_tilt, inner_rate=200.0, max_step=h / 2)
    vehicle, controller = Q.rotorpy_pair(qp, settings, integrator_kwargs=TIGHT)
    wind = np.array([[1.5, -0.5, 0.2], [2.0, 0.0, -0.3]])
    commands = {
        "inside": [0.5, -0.3, 0.2],
        "tilt": [8.0, 0.0, 0.0],
        "floor": [0.0, 0.0, -12.0],
        "thrust": [30.0, 0.0, 40.0],
    }
    seen = set()
    for name, a in commands.items():
        s = Q.hover_state(prm, [0.0, 0.0, 2.0], v=[0.5, 0.0, 0.0], yaw=0.3)
        outs, reps = {}, {}
        for key, cc in (("h", c), ("half", half.pack(prm)), ("rotorpy", c)):
            outs[key], reps[key] = np.empty(Q.NS), np.empty(Q.NREP)
            if key == "rotorpy":
                args = (vehicle, controller, s, np.array(a), 0.0, 0.02, wind, cc)
                status = Q.fly_interval_rotorpy_into(*args, outs[key], reps[key])
            else:
                args = (s, np.array(a), 0.0, 0.02, wind, p, cc, outs[key], reps[key])
                status = Q.fly_interval(*args)
            assert status == Q.STATUS_OK, (name, key)
        ours, fine, theirs = outs["h"], outs["half"], outs["rotorpy"]
        steps = int(reps["h"][Q.R_INNER_STEPS])
        bound = 2.0 * np.abs(ours - fine) * 16.0 / 15.0 + _ref_tol(steps, theirs)
        assert np.all(np.abs(ours - theirs) <= bound), name
        r, r2, rr = reps["h"], reps["half"], reps["rotorpy"]
        for slot in (Q.R_T_FLOOR, Q.R_T_TILT, Q.R_T_THRUST_MAX, Q.R_T_ROTOR):
            assert rr[slot] == r[slot], (name, slot)
            if rr[slot] > 0:
                seen.add(slot)
        assert rr[Q.R_INNER_STEPS] == r[Q.R_INNER_STEPS] and rr[Q.R_TIME] == r[Q.R_TIME]
        slot_bound = 2.0 * np.abs(r - r2) * 16.0 / 15.0 + ROUNDING * (1.0 + np.abs(r))
        assert np.all(np.abs(rr - r) <= slot_bound), (name, np.abs(rr - r) - slot_bound)
    assert seen == {Q.R_T_FLOOR, Q.R_T_TILT, Q.R_T_THRUST_MAX, Q.R_T_ROTOR}  # every limit acted


def test_one_interval_flown_by_rotorpy_fails_as_the_compiled_plant():
    """A non-finite state and one upside down: the same status and report, at once."""
    import_rotorpy()
    qp = quad_params("crazyflie")
    prm = Q.QuadrotorParams.from_quad_params(qp)
    p, c = prm.pack(), Q.LowLevelSettings().pack(prm)
    vehicle, controller = Q.rotorpy_pair(qp)
    good = Q.hover_state(prm, [0.0, 0.0, 1.0])
    bad, flipped = good.copy(), good.copy()
    bad[4] = np.nan
    flipped[6:10] = [1.0, 0.0, 0.0, 0.0]
    wind, zero = np.zeros((1, 3)), np.zeros(3)
    for s, want in ((bad, Q.STATUS_NONFINITE), (flipped, Q.STATUS_FLIPPED)):
        out, rep, out_r, rep_r = np.empty(Q.NS), np.empty(Q.NREP), np.empty(Q.NS), np.empty(Q.NREP)
        assert Q.fly_interval(s, zero, 0.0, 0.02, wind, p, c, out, rep) == want
        args = (vehicle, controller, s, zero, 0.0, 0.02, wind, c, out_r, rep_r)
        assert Q.fly_interval_rotorpy_into(*args) == want
        np.testing.assert_array_equal(rep_r, rep)
        np.testing.assert_array_equal(out_r, out)


# -- the closed loop ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def short_runs():
    """1 s of the example: the compiled plant at its RK4 step h (the inner step, 5 ms) and at
    h / 2, and RotorPy's own plant at DOP853 rtol = atol = 1e-12."""
    import_rotorpy()
    h = 1.0 / 200.0  # the example's inner rate; tau_m / 5 = 14.4 ms is longer
    return {
        "h": uavland.simulate(_example(SHORT)),
        "half": uavland.simulate(_example(SHORT, max_step=h / 2)),
        "rotorpy": uavland.simulate(_example(SHORT, dynamics="rotorpy", rotorpy_integrator=TIGHT)),
    }


def test_the_loop_flown_by_rotorpy_equals_the_compiled_plant(short_runs):
    """The law, the sensor noise, the gusts and the cars are the same; only the quadrotors'
    dynamics differ. RotorPy's trajectory is the one the compiled plant converges to: the
    compiled run at h is within twice its Richardson estimate |y_h - y_h/2| 16/15 of it
    (plus DOP853's tolerance over the inner steps flown), UAVs and cars, and the UAVs' run at
    h / 2 is about 16 times closer (RK4's order; at least 8 asked)."""
    ours, fine, theirs = short_runs["h"], short_runs["half"], short_runs["rotorpy"]
    for r in short_runs.values():
        assert r.status is Status.MAX_TIME and r.t_final == pytest.approx(SHORT)
    inner = int(round(SHORT * 200))
    for field in ("uav_pos", "uav_vel", "platform_pos", "platform_vel"):
        a, b, ref = (getattr(r, field) for r in (ours, fine, theirs))
        err, err_fine = np.abs(a - ref).max(), np.abs(b - ref).max()
        estimate = np.abs(a - b).max() * 16.0 / 15.0
        assert err <= 2.0 * estimate + _ref_tol(inner, ref).max(), (field, err, estimate)
        if field.startswith("uav"):  # the cars feel it through the law only, near rounding
            assert 0.0 < err_fine <= err / 8.0, (field, err_fine, err)
    # the plant report (limits, peaks) and the recorded plant rows agree likewise
    rep, rep_fine, rep_ref = (r.sample_summary.plant_report[: r.n] for r in (ours, fine, theirs))
    slots = [pl.Q_T_FLOOR, pl.Q_T_TILT, pl.Q_T_THRUST, pl.Q_T_ROTOR]
    np.testing.assert_array_equal(rep_ref[:, slots], rep[:, slots])
    bound = 2.0 * np.abs(rep - rep_fine) * 16.0 / 15.0 + ROUNDING * (1.0 + np.abs(rep))
    assert np.all(np.abs(rep_ref - rep) <= bound)


def test_a_run_on_rotorpy_says_so(short_runs, tmp_path):
    """summary.json's plant, `uavland run`'s lines and the report name the dynamics."""
    ours, theirs = short_runs["h"], short_runs["rotorpy"]
    assert plant_summary(ours)["uav_dynamics"] == "compiled"
    assert "rotorpy_integrator" not in plant_summary(ours)
    folder = write_run(theirs, tmp_path / "run", figures=False, report=False).path
    plant = json.loads((folder / "summary.json").read_text())["plant"]
    assert plant["uav_dynamics"] == "rotorpy" and plant["rotorpy_integrator"] == TIGHT
    line = "  plant: UAVs quadrotor crazyflie (RotorPy's Multirotor and SE3Control, DOP853"
    assert any(s.startswith(line) for s in summary_lines(theirs, folder, 0.0))
    compiled = "  plant: UAVs quadrotor crazyflie (compiled dynamics); platforms car"
    assert compiled in summary_lines(ours, folder, 0.0)
    point = uavland.simulate(_example(0.1).with_updates(plant={}))
    assert not any("plant:" in s for s in summary_lines(point, folder, 0.0))


def test_a_quadrotor_that_flips_on_rotorpy_is_the_same_named_failure(monkeypatch):
    """tests/test_closed_loop.py's upside-down Crazyflie, flown by RotorPy: PLANT_FAILED at the
    same time with the same message."""
    import_rotorpy()
    level = Q.hover_state

    def upside_down(params, x, v=(0.0, 0.0, 0.0), yaw=0.0):
        s = level(params, x, v, yaw)
        s[Q.S_Q : Q.S_Q + 4] = (1.0, 0.0, 0.0, 0.0)
        return s

    monkeypatch.setattr(Q, "hover_state", upside_down)
    runs = [
        uavland.simulate(_drop().with_updates(plant={"uav": {"model": "quadrotor", **extra}}))
        for extra in ({}, {"dynamics": "rotorpy"})
    ]
    for r in runs:
        assert r.status is Status.PLANT_FAILED, r.message
        assert "uav 0 (crazyflie) flipped" in r.message
    assert runs[0].message == runs[1].message and runs[0].t_final == runs[1].t_final


@pytest.mark.slow
def test_a_command_beyond_the_vehicle_saturates_on_rotorpy_as_compiled():
    """tests/test_closed_loop.py's UAV pulled beyond a Crazyflie's thrust (every limit acts), on
    both dynamics: PLANT_SATURATED at the same sample, the same limit times."""
    import_rotorpy()
    runs = []
    for dynamics in ("compiled", "rotorpy"):
        s = _drop(uav_offset=(30.0, 0.0), height=20.0).with_updates(
            gains={"beta": 0.01, "gamma": 0.01, "delta_uav": 1.0, "delta_platform": 10.0},
            attraction={"uav_weight": 3.0},
            plant={"uav": {"model": "quadrotor", "max_saturation_time": 1.0, "dynamics": dynamics}},
        )
        runs.append(uavland.simulate(s))
    for r in runs:
        assert r.status is Status.PLANT_SATURATED, r.message
    assert runs[0].message == runs[1].message and runs[0].t_final == runs[1].t_final
    reports = [r.sample_summary.plant_report[0] for r in runs]
    slots = [pl.Q_T_FLOOR, pl.Q_T_TILT, pl.Q_T_THRUST, pl.Q_T_ROTOR, pl.Q_SAT_MAX]
    np.testing.assert_array_equal(reports[1][slots], reports[0][slots])
    assert np.all(reports[0][slots] > 0)


# The trajectories of the two plants differ by their integrators' errors (the short test: a few
# 1e-10 m a second), so over the example's 300 s by far less than this; a touchdown moves by that
# over the 0.3 m/s descent. A landing phase decided a sample apart would move it by 20 ms.
TRAJECTORY_TOL = 1e-6  # m
TOUCHDOWN_TOL = 1e-6  # s


@pytest.mark.slow
def test_the_example_lands_on_rotorpy_as_on_the_compiled_plant():
    """examples/paper-realizable-quadrotor.yaml to its end with RotorPy's own Multirotor (its
    default RK45) and SE3Control: both pairs touch down soft at the compiled run's touchdown
    times, the bodies' paths and the smallest clearances the same, within the tolerances
    above."""
    import_rotorpy()
    compiled = uavland.simulate(_example(None))
    flown = uavland.simulate(_example(None, dynamics="rotorpy"))
    assert flown.scenario.plant.uav.dynamics == "rotorpy"
    for r in (compiled, flown):
        assert r.status is Status.LANDED, r.message
    for a, b in zip(flown.metrics.pairs, compiled.metrics.pairs, strict=True):
        assert a.touchdown_kind == b.touchdown_kind == "soft"
        assert abs(a.touchdown_time - b.touchdown_time) <= TOUCHDOWN_TOL, a.pair
    np.testing.assert_array_equal(flown.t, compiled.t)
    for field in ("uav_pos", "platform_pos"):
        diff = np.abs(getattr(flown, field) - getattr(compiled, field)).max()
        assert diff <= TRAJECTORY_TOL, (field, diff)
    for kind, gap in compiled.metrics.min_clearance.items():
        if gap is not None:
            assert abs(flown.metrics.min_clearance[kind] - gap) <= TRAJECTORY_TOL, kind


# -- the field ------------------------------------------------------------------------------------


def test_dynamics_is_checked_and_named():
    base = _drop().model_dump()
    cases = [
        ({"dynamics": "rotorpy"}, "plant.uav.dynamics: rotorpy flies quadrotors"),
        ({"model": "quadrotor", "dynamics": "jsbsim"}, "plant.uav.dynamics"),
        ({"model": "quadrotor", "rotorpy_integrator": TIGHT}, "plant.uav.rotorpy_integrator"),
    ]
    for uav, message in cases:
        data = dict(base, plant={"uav": uav})
        with pytest.raises(ValueError, match=message.replace(".", r"\.")):
            uavland.Scenario.model_validate(data)
    import_rotorpy()
    bad = {"model": "quadrotor", "dynamics": "rotorpy", "rotorpy_integrator": {"method": "Euler"}}
    with pytest.raises(ValueError, match=r"plant\.uav\.rotorpy_integrator\.method"):
        uavland.Scenario.model_validate(dict(base, plant={"uav": bad}))
    default = bad | {"rotorpy_integrator": {}}
    ok = uavland.Scenario.model_validate(dict(base, plant={"uav": default}))
    assert ok.plant.uav.integrator_kwargs == {"method": "RK45", "rtol": 1e-3, "atol": 1e-6}


def _cli(tmp_path, plant_uav: dict, env=None):
    data = _drop().model_dump(mode="json")
    data["plant"] = {"uav": plant_uav}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "uavland.cli", "run", str(path), "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    return proc, out


def test_the_cli_refuses_rotorpy_on_a_point_mass_in_one_line(tmp_path):
    proc, out = _cli(tmp_path, {"model": "point-mass", "dynamics": "rotorpy"})
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "plant.uav.dynamics" in proc.stderr
    assert "Traceback" not in proc.stderr and not out.exists()


def test_rotorpy_missing_is_one_line_naming_the_extra(tmp_path):
    stub = tmp_path / "stub" / "rotorpy"
    stub.mkdir(parents=True)
    (stub / "__init__.py").write_text("raise ImportError('no RotorPy here')\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(stub.parent), *sys.path]))
    proc, out = _cli(tmp_path, {"model": "quadrotor", "dynamics": "rotorpy"}, env=env)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert "plant.uav.dynamics" in proc.stderr and "uavland[quadrotor]" in proc.stderr
    assert "Traceback" not in proc.stderr and not out.exists()
