"""``plant.uav.vehicle`` given as a file of RotorPy ``quad_params``.

References: the shipped Crazyflie (``uavland.plants.quadrotor_params.CRAZYFLIE``; a file of its
values must fly the run of ``vehicle: crazyflie`` bit for bit), the hover closed form (a start
in hover needs thrust m g, so the first recorded thrust fraction scales with the mass), and the
scenario written into a run folder (it must load back, without the file, to the same vehicle).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import validate_file

import uavland
from uavland.output.plotting.figures import ResultPlotter
from uavland.output.runfolder import write_run
from uavland.plants.quadrotor_params import CRAZYFLIE
from uavland.scenario.plant import UavPlant
from uavland.scenario.vehicle_file import check_quad_params, plain_quad_params, read_quad_params
from uavland.solvers import plant_loop as pl

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper-realizable-quadrotor.yaml"
HEAVY = ROOT / "examples" / "vehicles" / "crazyflie-heavy.yaml"
T_END = 3.0


def crazyflie() -> dict:
    """The shipped Crazyflie as file data (lists, plain numbers)."""
    return plain_quad_params(check_quad_params(CRAZYFLIE, "CRAZYFLIE"))


def scenario_data(vehicle) -> dict:
    data = yaml.safe_load(EXAMPLE.read_text())
    data["plant"]["uav"]["vehicle"] = vehicle
    data["simulation"]["t_end"] = T_END
    return data


def write_scenario(folder: Path, vehicle) -> Path:
    path = folder / "scenario.yaml"
    path.write_text(yaml.safe_dump(scenario_data(vehicle)))
    return path


@pytest.fixture(scope="module")
def shipped_run():
    return uavland.simulate(uavland.Scenario.model_validate(scenario_data("crazyflie")))


def test_a_file_of_the_crazyflies_parameters_flies_the_same_run(tmp_path, shipped_run):
    (tmp_path / "vehicles").mkdir()
    (tmp_path / "vehicles" / "cf.yaml").write_text(yaml.safe_dump(crazyflie()))
    scenario = uavland.Scenario.from_file(write_scenario(tmp_path, "vehicles/cf.yaml"))
    uav = scenario.plant.uav
    assert uav.vehicle_name == "cf"
    assert uav.vehicle.source == str((tmp_path / "vehicles" / "cf.yaml").resolve())
    got = uavland.simulate(scenario)
    want = shipped_run
    assert got.status == want.status and got.t_final == want.t_final == T_END
    np.testing.assert_array_equal(got.t, want.t)
    np.testing.assert_array_equal(got.y, want.y)
    np.testing.assert_array_equal(got.plant_rows, want.plant_rows)
    np.testing.assert_array_equal(got.sample_summary.plant_report, want.sample_summary.plant_report)


def test_a_heavier_crazyflie_flies_another_run_under_its_own_name(tmp_path, shipped_run):
    data, cf = plain_quad_params(read_quad_params(HEAVY)), crazyflie()
    mass = data.pop("mass")
    assert mass > cf.pop("mass") and data == cf  # only the mass differs
    scenario = uavland.Scenario.from_file(write_scenario(tmp_path, str(HEAVY)))
    heavy = uavland.simulate(scenario)
    assert not np.array_equal(heavy.y, shipped_run.y)
    # both start in hover: thrust m g, so the first thrust fractions are in the mass ratio
    ratio = heavy.plant_rows[0, :2, pl.ROW_THRUST] / shipped_run.plant_rows[0, :2, pl.ROW_THRUST]
    np.testing.assert_allclose(ratio, mass / CRAZYFLIE["mass"], rtol=1e-12)

    folder = write_run(heavy, tmp_path / "run", figures=False, report=False).path
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["plant"]["vehicle"] == "crazyflie-heavy"
    title = ResultPlotter(heavy).plant_thrust().axes[1].get_title()
    assert "(crazyflie-heavy)" in title
    # the run folder's scenario carries the parameters: it loads (elsewhere, without the file)
    # to the same scenario and the same compiled vehicle
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    (moved / "s.yaml").write_text((folder / "scenario.yaml").read_text())
    again = uavland.Scenario.from_file(moved / "s.yaml")
    assert again == scenario
    np.testing.assert_array_equal(
        again.plant.uav.quadrotor_params().pack(), scenario.plant.uav.quadrotor_params().pack()
    )


def test_a_relative_path_in_python_is_taken_from_the_working_folder(tmp_path, monkeypatch):
    (tmp_path / "cf.json").write_text(json.dumps(crazyflie()))
    monkeypatch.chdir(tmp_path)
    uav = UavPlant(model="quadrotor", vehicle="cf.json")
    assert uav.vehicle.source == str((tmp_path / "cf.json").resolve())
    assert uav.vehicle.quad_params == crazyflie()
    shipped = UavPlant(model="quadrotor", vehicle="crazyflie").quadrotor_params().pack()
    np.testing.assert_array_equal(uav.quadrotor_params().pack(), shipped)


def _without(key: str) -> dict:
    data = crazyflie()
    del data[key]
    return data


def _hexacopter() -> dict:
    angles = np.radians(np.arange(6) * 60.0)
    rotors = {f"r{i}": [0.1 * np.cos(a), 0.1 * np.sin(a), 0.0] for i, a in enumerate(angles)}
    return {**crazyflie(), "num_rotors": 6, "rotor_pos": rotors, "rotor_directions": [1, -1] * 3}


def _on_one_point() -> dict:
    data = crazyflie()
    return {**data, "rotor_pos": {k: [0.0, 0.0, 0.0] for k in data["rotor_pos"]}}


BAD_FILES = {
    "missing-file": (None, "vehicle.yaml: no such vehicle parameter file"),
    "not-text": (b"\xff\xfe\x00m", "vehicle.yaml: not a text file (UTF-8)"),
    "not-yaml": ("mass: [0.03\n", "vehicle.yaml: line 2, column 1: YAML syntax error"),
    "not-a-mapping": ("[1, 2]\n", "vehicle.yaml: expected a mapping of RotorPy quad_params"),
    "missing-key": (_without("k_eta"), "vehicle.yaml: missing k_eta"),
    "not-a-number": ({**crazyflie(), "mass": "heavy"}, "mass: expected a number, got 'heavy'"),
    "zero-mass": ({**crazyflie(), "mass": 0}, "vehicle.yaml: mass: must be positive, got 0"),
    "negative-inertia": ({**crazyflie(), "Iyy": -1e-5}, "Iyy: must be positive, got -1e-05"),
    "zero-rotor-limit": ({**crazyflie(), "rotor_speed_max": 0}, "rotor_speed_max: must be pos"),
    "short-rotor": (
        {**crazyflie(), "rotor_pos": {**crazyflie()["rotor_pos"], "r1": [0.03, 0.03]}},
        "rotor_pos.r1: expected 3 values, got 2",
    ),
}


@pytest.mark.parametrize("case", BAD_FILES)
def test_a_bad_vehicle_file_is_one_line_naming_the_field_and_exit_2(tmp_path, case):
    content, message = BAD_FILES[case]
    if isinstance(content, dict):
        (tmp_path / "vehicle.yaml").write_text(yaml.safe_dump(content))
    elif isinstance(content, bytes):
        (tmp_path / "vehicle.yaml").write_bytes(content)
    elif content is not None:
        (tmp_path / "vehicle.yaml").write_text(content)
    proc = validate_file(tmp_path, scenario_data("vehicle.yaml"))
    assert proc.returncode == 2, proc.stdout
    line = f"plant.uav.vehicle: {(tmp_path / 'vehicle.yaml').resolve()}"
    assert line in proc.stderr and message in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("vehicle", "message"),
    [
        ("crazyfly", "unknown vehicle 'crazyfly' (did you mean 'crazyflie'?)"),
        ({"name": "hex", "quad_params": _hexacopter()}, "num_rotors: only 4 rotors, got 6"),
        ({"name": "cf", "quad_params": _without("tau_m")}, "quad_params: missing tau_m"),
        ({"name": "dot", "quad_params": _on_one_point()}, "rotor_pos: the rotors cannot give"),
        ({"name": "cf"}, "quad_params: Field required"),
    ],
)
def test_a_bad_vehicle_name_or_mapping_names_the_field(vehicle, message):
    with pytest.raises(ValueError) as err:
        uavland.scenario.scenario_from_data(scenario_data(vehicle))
    assert str(err.value).startswith("plant.uav.vehicle: ") and message in str(err.value)
    assert len(str(err.value).splitlines()) == 1
