"""The ``plant:`` section: what flies the law's commands (sampled runs).

``plant: {uav: {model: quadrotor, vehicle: crazyflie}, platform: {model: car}}``. Each UAV is a
point mass (``point-mass``, the default: the paper's model) or a 6-DoF quadrotor
(``quadrotor``: :mod:`uavland.plants.quadrotor`, RotorPy's Multirotor compiled, one of RotorPy's
shipped vehicles or a file of its ``quad_params`` (:class:`VehicleParams`), flown by a
differential-flatness thrust and attitude map with RotorPy SE3Control's attitude law, tilt and
thrust limits, rotor-speed limits and first-order motors; with ``dynamics: rotorpy`` RotorPy's
own Multirotor and SE3Control fly it instead, :mod:`uavland.plants.rotorpy_loop`, a check of the
compiled plant); each platform a point mass or a car
(``car``: a kinematic bicycle with steering-angle, steering-rate, speed and acceleration limits,
whose own low-level loop turns the law's acceleration command into speed and steering). At each
control sample the law computes accelerations from the plants' measured translational states;
what a plant cannot follow (a car's lateral command, a downward command beyond 1 g, a tilt past
the limit, thrust or rotors at their limits) is recorded and reported. docs/practice.md, "Closed
loop on vehicle dynamics", has the models and the numbers.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from uavland.fileformat import FieldError, suggest
from uavland.plants.quadrotor_params import QUAD_PARAMS, force_to_wrench, quad_params
from uavland.scenario.numbers import Positive
from uavland.scenario.vehicle_file import (
    check_quad_params,
    is_parameter_file,
    plain_quad_params,
    read_quad_params,
)

__all__ = [
    "Plant",
    "UavPlant",
    "VehicleParams",
    "RotorPyIntegrator",
    "PlatformPlant",
    "CarLimits",
    "VEHICLES",
]

VEHICLES = tuple(QUAD_PARAMS)  # the shipped names
_FIELD = "plant.uav.vehicle"


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class VehicleParams(_Frozen):
    """A vehicle given by its RotorPy ``quad_params`` (``plant.uav.vehicle`` read from a file):
    ``name`` (the file's stem, shown in summaries and figures), ``source`` (the file read, a
    record only) and the parameters themselves, JSON-ready. A scenario written out (a run
    folder's scenario.yaml) carries this mapping, so it flies the same vehicle without the file.
    """

    name: str
    source: str | None = None
    quad_params: dict[str, Any]

    @field_validator("quad_params")
    @classmethod
    def _checked(cls, value: dict) -> dict:
        return plain_quad_params(
            _four_rotors(check_quad_params(value, "quad_params"), "quad_params")
        )


def _four_rotors(params: dict, source: str) -> dict:
    """What the compiled plant needs beyond RotorPy's keys: four rotors, an allocation that
    can be inverted (``QuadrotorParams.from_quad_params``)."""
    if params["num_rotors"] != 4:
        raise ValueError(f"{source}: num_rotors: only 4 rotors, got {params['num_rotors']}")
    rotors = np.array(list(params["rotor_pos"].values()))
    f_to_tm = force_to_wrench(rotors, params["rotor_directions"], params["k_eta"], params["k_m"])
    if np.linalg.matrix_rank(f_to_tm) < 4:
        raise ValueError(f"{source}: rotor_pos: the rotors cannot give every moment (singular)")
    return params


def _vehicle(value: object, base: Path | None) -> object:
    """A shipped name as is, a parameter file (relative to ``base``, else the working folder)
    read into :class:`VehicleParams`, a mapping validated as one; FieldError otherwise."""
    if isinstance(value, VehicleParams):
        return value
    if isinstance(value, Mapping):
        try:
            return VehicleParams.model_validate(dict(value))
        except ValidationError as exc:
            err = exc.errors()[0]
            cause = (err.get("ctx") or {}).get("error")  # a check's own message names its key
            where = ".".join(str(p) for p in err["loc"])
            raise FieldError(_FIELD, str(cause) if cause else f"{where}: {err['msg']}") from None
    if not isinstance(value, str):
        raise FieldError(_FIELD, f"expected a vehicle name or a file, got {value!r}")
    if value in VEHICLES:
        return value
    if not is_parameter_file(value):
        choices = f"choose {', '.join(VEHICLES)} or a .yaml/.yml/.json file of quad_params"
        raise FieldError(_FIELD, f"unknown vehicle {value!r}{suggest(value, VEHICLES)}; {choices}")
    path = Path(value).expanduser()
    path = (path if path.is_absolute() else (base or Path.cwd()) / path).resolve()
    try:
        params = _four_rotors(read_quad_params(path), str(path))
    except ValueError as exc:
        raise FieldError(_FIELD, str(exc)) from None
    return VehicleParams(name=path.stem, source=str(path), quad_params=params)


class RotorPyIntegrator(_Frozen):
    """The solve_ivp settings of RotorPy's ``Multirotor.step`` (its ``integrator_kwargs``) for
    ``dynamics: rotorpy``: ``method`` one of solve_ivp's, ``rtol``, ``atol`` (solve_ivp's
    defaults). Left out, RotorPy's own choice: RK45 at solve_ivp's defaults."""

    method: Literal["RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA"] = "RK45"
    rtol: Positive = 1e-3
    atol: Positive = 1e-6


class UavPlant(_Frozen):
    """A UAV's plant: ``model`` point-mass or quadrotor; for a quadrotor, ``vehicle`` (one of
    RotorPy's shipped parameter sets, :data:`VEHICLES`, or a .yaml/.yml/.json file of RotorPy
    ``quad_params``: a relative path is taken from the scenario file's folder, or the working
    folder for a scenario built in Python; it is read at once into :class:`VehicleParams`), the
    attitude loop's ``inner_rate`` (Hz), the thrust direction's ``max_tilt`` (deg),
    ``max_saturation_time`` (s): how long the thrust may stay at its limit before the run stops
    with ``Status.PLANT_SATURATED`` (a vehicle held at full thrust is out of control), and
    ``max_step`` (s): the largest RK4 step of its dynamics (None: a fifth of the motor time
    constant, where the compiled plant equals RotorPy to 1e-6 m over 10 s; one step per
    attitude-loop step is about three times faster and, for a Crazyflie, still within 1e-4 m:
    docs/practice.md). ``dynamics``: ``compiled`` (the compiled plant) or ``rotorpy`` (RotorPy's
    own Multirotor and SE3Control fly each interval, :mod:`uavland.plants.rotorpy_loop`: a check
    of the compiled plant, hundreds of times slower), with ``rotorpy_integrator`` its solve_ivp
    settings (:class:`RotorPyIntegrator`; None: RotorPy's RK45)."""

    model: Literal["point-mass", "quadrotor"] = "point-mass"
    vehicle: str | VehicleParams = "crazyflie"
    inner_rate: Positive = 500.0
    max_tilt: Positive = 45.0
    max_saturation_time: Positive = 2.0
    max_step: Positive | None = None
    dynamics: Literal["compiled", "rotorpy"] = "compiled"
    rotorpy_integrator: RotorPyIntegrator | None = None

    @field_validator("vehicle", mode="before")
    @classmethod
    def _read_vehicle(cls, value, info):
        base = (info.context or {}).get("base_dir")
        return _vehicle(value, None if base is None else Path(base))

    @model_validator(mode="after")
    def _rotorpy(self):
        if self.dynamics == "rotorpy":
            if self.model != "quadrotor":
                raise FieldError(
                    "plant.uav.dynamics", f"rotorpy flies quadrotors, not model {self.model!r}"
                )
            from uavland.plants.rotorpy_loop import rotorpy_missing

            missing = rotorpy_missing()
            if missing:
                raise FieldError("plant.uav.dynamics", f"rotorpy {missing}")
        elif self.rotorpy_integrator is not None:
            raise FieldError("plant.uav.rotorpy_integrator", "only with dynamics: rotorpy")
        return self

    @property
    def vehicle_name(self) -> str:
        """The shipped name, or the parameter file's stem."""
        return self.vehicle if isinstance(self.vehicle, str) else self.vehicle.name

    def quadrotor_params(self):
        """The vehicle as :class:`uavland.plants.quadrotor.QuadrotorParams` (loads numba)."""
        from uavland.plants.quadrotor import QuadrotorParams

        if isinstance(self.vehicle, str):
            return QuadrotorParams.shipped(self.vehicle)
        v = self.vehicle
        return QuadrotorParams.from_quad_params(v.quad_params, name=v.name)

    def rotorpy_quad_params(self) -> dict:
        """The vehicle as RotorPy's ``quad_params`` (arrays as RotorPy reads them)."""
        if isinstance(self.vehicle, str):
            return quad_params(self.vehicle)
        return check_quad_params(self.vehicle.quad_params, self.vehicle.name)

    @property
    def integrator_kwargs(self) -> dict | None:
        """``rotorpy_integrator`` as RotorPy's ``integrator_kwargs`` (None: its default)."""
        i = self.rotorpy_integrator
        return None if i is None else {"method": i.method, "rtol": i.rtol, "atol": i.atol}

    @property
    def description(self) -> str:
        """One line: the model, and for a quadrotor its vehicle and what flies its dynamics."""
        if self.model != "quadrotor":
            return self.model
        if self.dynamics == "compiled":
            return f"quadrotor {self.vehicle_name} (compiled dynamics)"
        i = self.rotorpy_integrator
        how = "RK45" if i is None else f"{i.method} rtol {i.rtol:g} atol {i.atol:g}"
        return f"quadrotor {self.vehicle_name} (RotorPy's Multirotor and SE3Control, {how})"


class CarLimits(_Frozen):
    """A car platform: wheelbase (m), steering angle (rad) and rate (rad/s), speed (m/s),
    acceleration and braking (m/s^2); its integration step (s). Defaults: a small ground
    robot of the Jackal's class (2 m/s, 2.5 m/s^2)."""

    wheelbase: Positive = 0.5
    max_steer: Positive = 0.6
    max_steer_rate: Positive = 1.5
    max_speed: Positive = 2.0
    max_accel: Positive = 2.5
    max_brake: Positive = 2.5
    step: Positive = 0.005


class PlatformPlant(_Frozen):
    """A platform's plant: ``model`` point-mass or car (with ``car``'s limits)."""

    model: Literal["point-mass", "car"] = "point-mass"
    car: CarLimits = Field(default_factory=CarLimits)


class Plant(_Frozen):
    """The ``plant:`` section (see the module docstring)."""

    uav: UavPlant = Field(default_factory=UavPlant)
    platform: PlatformPlant = Field(default_factory=PlatformPlant)

    @property
    def point_mass(self) -> bool:
        """True for the paper's plants (every body a point mass)."""
        return self.uav.model == "point-mass" and self.platform.model == "point-mass"

    @property
    def description(self) -> str:
        """One line naming each kind of body's plant (and a quadrotor's vehicle and dynamics)."""
        return f"UAVs {self.uav.description}; platforms {self.platform.model}"
