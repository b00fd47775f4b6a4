"""RotorPy 3.0.0's shipped quadrotor parameter sets, copied so the compiled plant needs no RotorPy.

Source: RotorPy (https://github.com/spencerfolk/rotorpy), version 3.0.0, MIT licence (its
notice is at the end of this docstring), files

* ``rotorpy/vehicles/crazyflie_params.py``            -> :data:`CRAZYFLIE`
* ``rotorpy/vehicles/crazyfliebrushless_params.py``   -> :data:`CRAZYFLIE_BRUSHLESS`
* ``rotorpy/vehicles/hummingbird_params.py``          -> :data:`HUMMINGBIRD`
* ``rotorpy/vehicles/px4_sihsim_quadx_params.py``     -> :data:`PX4_SIH`

Values, keys and array types are RotorPy's (``tests/test_quadrotor_plant.py`` checks equality
with the installed RotorPy). Units: kg, m, kg m^2, N/(rad/s)^2 (k_eta), N m/(rad/s)^2 (k_m),
kg/rad (k_d, k_z), kg/m (k_h), kg m/rad (k_flap), N/(m/s)^2 (c_D*), s (tau_m), rad/s (rotor
speeds). ``rotor_directions`` gives the sign of each rotor's yaw moment. The ``k_w``, ``k_v``,
``kp_att``, ``kd_att`` entries are RotorPy's low-level gains (``SE3Control`` reads ``kp_att`` and
``kd_att``, default 310 and 57 where a set has none). Use :func:`quad_params` for a copy that
may be changed.

RotorPy's licence notice:

    Copyright 2023 RotorPy Authors

    Permission is hereby granted, free of charge, to any person obtaining a copy of this software
    and associated documentation files (the "Software"), to deal in the Software without
    restriction, including without limitation the rights to use, copy, modify, merge, publish,
    distribute, sublicense, and/or sell copies of the Software, and to permit persons to whom the
    Software is furnished to do so, subject to the following conditions:

    The above copyright notice and this permission notice shall be included in all copies or
    substantial portions of the Software.

    THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR IMPLIED, INCLUDING
    BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY, FITNESS FOR A PARTICULAR PURPOSE AND
    NONINFRINGEMENT. IN NO EVENT SHALL THE AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM,
    DAMAGES OR OTHER LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,
    OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE SOFTWARE.
"""

from __future__ import annotations

import copy

import numpy as np

__all__ = [
    "CRAZYFLIE",
    "CRAZYFLIE_BRUSHLESS",
    "HUMMINGBIRD",
    "PX4_SIH",
    "QUAD_PARAMS",
    "ROTORPY_MODULES",
    "quad_params",
    "force_to_wrench",
]

_D_CF = 0.043  # arm length of both Crazyflies, m
_D_HB = 0.17  # arm length of the Hummingbird, m
_D_PX4 = 0.17  # distance from the centre of mass to a rotor of px4-sih, m


def _x_rotors(d: float) -> dict:
    """Rotors on the diagonals at d (m), as RotorPy's ``d*np.array([+-0.70710678118, ...])``."""
    return {
        "r1": d * np.array([0.70710678118, 0.70710678118, 0]),
        "r2": d * np.array([0.70710678118, -0.70710678118, 0]),
        "r3": d * np.array([-0.70710678118, -0.70710678118, 0]),
        "r4": d * np.array([-0.70710678118, 0.70710678118, 0]),
    }


# rotorpy/vehicles/crazyflie_params.py
CRAZYFLIE = {
    "mass": 0.03,
    "Ixx": 1.43e-5,
    "Iyy": 1.43e-5,
    "Izz": 2.89e-5,
    "Ixy": 0.0,
    "Iyz": 0.0,
    "Ixz": 0.0,
    "num_rotors": 4,
    "rotor_pos": _x_rotors(_D_CF),
    "rotor_directions": np.array([1, -1, 1, -1]),
    "rI": np.array([0, 0, 0]),
    "c_Dx": 0.0,
    "c_Dy": 0.0,
    "c_Dz": 0.0,
    "k_eta": 2.3e-08,
    "k_m": 7.8e-10,
    "k_d": 10.2506e-07,
    "k_z": 7.553e-07,
    "k_h": 0.0,
    "k_flap": 0.0,
    "tau_m": 0.072,
    "rotor_speed_min": 0,
    "rotor_speed_max": 2500,
    "motor_noise_std": 0.0,
    "k_w": 200,
    "k_v": 10,
    "kp_att": 310,
    "kd_att": 57.0,
}

# rotorpy/vehicles/crazyfliebrushless_params.py
CRAZYFLIE_BRUSHLESS = {
    "mass": 0.044,
    "Ixx": 3.3e-5,
    "Iyy": 3.6e-5,
    "Izz": 5.9e-5,
    "Ixy": 0.0,
    "Iyz": 0.0,
    "Ixz": 0.0,
    "num_rotors": 4,
    "rotor_pos": _x_rotors(_D_CF),
    "rotor_directions": np.array([1, -1, 1, -1]),
    "rI": np.array([0, 0, 0]),
    "c_Dx": 0.0,
    "c_Dy": 0.0,
    "c_Dz": 0.0,
    "k_eta": 4.052e-08,
    "k_m": 7.8e-10,
    "k_d": 5.09e-06,
    "k_z": 1.19e-05,
    "k_h": 1.11e-3,
    "k_flap": 0.0,
    "tau_m": 0.050,
    "rotor_speed_min": 0,
    "rotor_speed_max": 3100,
    "motor_noise_std": 0.0,
    "k_w": 5.27,
    "k_v": 10,
    "kp_att": 3264.54,
    "kd_att": 361.58,
}

# rotorpy/vehicles/hummingbird_params.py
HUMMINGBIRD = {
    "mass": 0.500,
    "Ixx": 3.65e-3,
    "Iyy": 3.68e-3,
    "Izz": 7.03e-3,
    "Ixy": 0.0,
    "Iyz": 0.0,
    "Ixz": 0.0,
    "num_rotors": 4,
    "rotor_radius": 0.10,
    "rotor_pos": _x_rotors(_D_HB),
    "rotor_directions": np.array([1, -1, 1, -1]),
    "rI": np.array([0, 0, 0]),
    "c_Dx": 0.5e-2,
    "c_Dy": 0.5e-2,
    "c_Dz": 1e-2,
    "k_eta": 5.57e-06,
    "k_m": 1.36e-07,
    "k_d": 1.19e-04,
    "k_z": 2.32e-04,
    "k_h": 3.39e-3,
    "k_flap": 0.0,
    "tau_m": 0.005,
    "rotor_speed_min": 0,
    "rotor_speed_max": 1500,
    "motor_noise_std": 0.0,
    "k_w": 1,
    "k_v": 10,
    "kp_att": 544,
    "kd_att": 46.64,
}

# rotorpy/vehicles/px4_sihsim_quadx_params.py (PX4's 10040_sihsim_quadx preset)
PX4_SIH = {
    "mass": 1.0,
    "Ixx": 0.025,
    "Iyy": 0.025,
    "Izz": 0.030,
    "Ixy": 0.0,
    "Ixz": 0.0,
    "Iyz": 0.0,
    "num_rotors": 4,
    "rotor_pos": {
        "r1": _D_PX4 * np.array([1.0, -1.0, 0.0]),
        "r2": _D_PX4 * np.array([-1.0, 1.0, 0.0]),
        "r3": _D_PX4 * np.array([1.0, 1.0, 0.0]),
        "r4": _D_PX4 * np.array([-1.0, -1.0, 0.0]),
    },
    "rotor_directions": np.array([-1, -1, 1, 1]),
    "rI": np.array([0.0, 0.0, 0.0]),
    "c_Dx": 1e-2,
    "c_Dy": 1e-2,
    "c_Dz": 1e-2,
    "k_eta": 5e-6,
    "k_m": 1e-7,
    "k_d": 0.0,
    "k_z": 0.0,
    "k_h": 0.0,
    "k_flap": 0.0,
    "tau_m": 0.05,
    "rotor_speed_min": 0.0,
    "rotor_speed_max": 1000.0,
    "motor_noise_std": 0.0,
}

# The shipped vehicles by name (the one list: plant.uav.vehicle, uavland fly --vehicle) -> the
# parameter set, and the RotorPy module each is copied from (what `uavland fly` loads).
QUAD_PARAMS = {
    "crazyflie": CRAZYFLIE,
    "crazyflie-brushless": CRAZYFLIE_BRUSHLESS,
    "hummingbird": HUMMINGBIRD,
    "px4-sih": PX4_SIH,
}
ROTORPY_MODULES = {
    "crazyflie": "rotorpy.vehicles.crazyflie_params",
    "crazyflie-brushless": "rotorpy.vehicles.crazyfliebrushless_params",
    "hummingbird": "rotorpy.vehicles.hummingbird_params",
    "px4-sih": "rotorpy.vehicles.px4_sihsim_quadx_params",
}


def quad_params(name: str) -> dict:
    """A deep copy of the shipped set ``name`` (a key of :data:`QUAD_PARAMS`), else ValueError."""
    try:
        return copy.deepcopy(QUAD_PARAMS[name])
    except KeyError:
        raise ValueError(f"unknown vehicle {name!r}: choose {', '.join(QUAD_PARAMS)}") from None


def force_to_wrench(rotor_pos: np.ndarray, rotor_dir: np.ndarray, k_eta: float, k_m: float):
    """RotorPy's allocation ``f_to_TM`` (rotors, rotors): rotor forces -> [thrust, moment x, y,
    z] for 4 rotors; rows thrust, (r x e_z)[0:2], (k_m / k_eta) dir. ``rotor_pos`` (rotors, 3) m,
    ``rotor_dir`` (rotors,) +-1."""
    n = len(rotor_dir)
    moments = np.hstack([np.cross(r, np.array([0, 0, 1])).reshape(-1, 1)[0:2] for r in rotor_pos])
    yaw = ((k_m / k_eta) * np.asarray(rotor_dir, dtype=float)).reshape(1, -1)
    return np.vstack((np.ones((1, n)), moments, yaw))
