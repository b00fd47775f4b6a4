"""A file of RotorPy ``quad_params`` (YAML or JSON): read and checked, for ``plant.uav.vehicle``
and ``uavland fly --vehicle``.

A file holds one mapping with RotorPy's keys (as in ``rotorpy/vehicles/*_params.py``):
``rotor_pos`` maps rotor names to [x, y, z] (m), ``rotor_directions`` is a list of +-1, every
other key a number (or a list, for RotorPy's vectors such as ``rI``). Units as
:mod:`uavland.plants.quadrotor_params`. Every problem is a ValueError of one line that names
the file and the key.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from uavland import fileformat as ff

__all__ = [
    "SUFFIXES",
    "REQUIRED_KEYS",
    "is_parameter_file",
    "read_quad_params",
    "check_quad_params",
    "plain_quad_params",
]

SUFFIXES = (".yaml", ".yml", ".json")

REQUIRED_KEYS = (
    "mass",
    "Ixx",
    "Iyy",
    "Izz",
    "Ixy",
    "Ixz",
    "Iyz",
    "c_Dx",
    "c_Dy",
    "c_Dz",
    "num_rotors",
    "rotor_pos",
    "rotor_directions",
    "rotor_speed_min",
    "rotor_speed_max",
    "k_eta",
    "k_m",
    "k_d",
    "k_z",
    "k_flap",
    "tau_m",
)

# What must be above zero: the body's mass and principal inertias, the thrust coefficient, the
# top rotor speed and the motor time constant (the plant divides by each).
_POSITIVE = ("mass", "Ixx", "Iyy", "Izz", "k_eta", "rotor_speed_max", "tau_m")
_LISTS = (list, tuple, np.ndarray)


def is_parameter_file(spec: str) -> bool:
    """True when ``spec`` names a .yaml/.yml/.json file (by its suffix)."""
    return Path(spec).suffix.lower() in SUFFIXES


def read_quad_params(path: str | os.PathLike) -> dict:
    """The checked ``quad_params`` of a .yaml/.yml/.json file (see :func:`check_quad_params`)."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise ValueError(f"{path}: not a .yaml, .yml or .json file")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such vehicle parameter file") from None
    except IsADirectoryError:
        raise ValueError(f"{path}: is a directory, not a vehicle parameter file") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file (UTF-8)") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    fmt = "json" if path.suffix.lower() == ".json" else "yaml"
    try:
        raw = ff.parse_document(text, fmt, str(path), expected="RotorPy quad_params")
    except ff.InputError as exc:
        raise ValueError(str(exc)) from None
    return check_quad_params(raw, str(path))


def _number(source: str, key: str, value: object) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{source}: {key}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{source}: {key}: must be finite, got {value}")
    return float(value)


def _vector(source: str, key: str, value: object, size: int | None = None) -> np.ndarray:
    items = value if isinstance(value, _LISTS) else [value]
    out = np.array([_number(source, key, v) for v in np.ravel(np.asarray(items, dtype=object))])
    if size is not None and out.size != size:
        raise ValueError(f"{source}: {key}: expected {size} values, got {out.size}")
    return out


def check_quad_params(raw: object, source: str) -> dict:
    """``raw`` checked as RotorPy ``quad_params``: numbers as float, ``rotor_pos`` a dict of
    (3,) arrays, ``rotor_directions`` and other lists as arrays, ``num_rotors`` an int.
    ``source`` (the file) starts every error message."""
    if not isinstance(raw, Mapping):
        raise ValueError(f"{source}: expected a mapping of RotorPy quad_params")
    missing = [k for k in REQUIRED_KEYS if k not in raw]
    if missing:
        raise ValueError(f"{source}: missing {', '.join(missing)}")
    rotors = raw["rotor_pos"]
    if not isinstance(rotors, Mapping):
        raise ValueError(f"{source}: rotor_pos: expected a mapping of rotor names to [x, y, z] m")
    params = {}
    for key, value in raw.items():
        if key not in ("rotor_pos", "rotor_directions"):
            many = isinstance(value, _LISTS) and key not in REQUIRED_KEYS
            params[key] = _vector(source, key, value) if many else _number(source, key, value)
    params["rotor_pos"] = {
        str(k): _vector(source, f"rotor_pos.{k}", v, 3) for k, v in rotors.items()
    }
    params["rotor_directions"] = _vector(source, "rotor_directions", raw["rotor_directions"])
    if params["num_rotors"] != int(params["num_rotors"]) or params["num_rotors"] < 1:
        raise ValueError(f"{source}: num_rotors: expected a positive whole number")
    params["num_rotors"] = n = int(params["num_rotors"])
    if len(params["rotor_pos"]) != n or params["rotor_directions"].size != n:
        raise ValueError(f"{source}: rotor_pos and rotor_directions need num_rotors ({n}) entries")
    for key in _POSITIVE:
        if not params[key] > 0:
            raise ValueError(f"{source}: {key}: must be positive, got {params[key]:g}")
    if not 0 <= params["rotor_speed_min"] < params["rotor_speed_max"]:
        raise ValueError(f"{source}: need 0 <= rotor_speed_min < rotor_speed_max")
    p = params
    inertia = [[p["Ixx"], p["Ixy"], p["Ixz"]], [p["Ixy"], p["Iyy"], p["Iyz"]]]
    inertia.append([p["Ixz"], p["Iyz"], p["Izz"]])
    if not np.all(np.linalg.eigvalsh(np.array(inertia)) > 0):
        raise ValueError(f"{source}: the inertia (Ixx ... Iyz) is not positive definite")
    return params


def plain_quad_params(params: Mapping) -> dict:
    """Checked ``quad_params`` as JSON-ready data (arrays as lists), for a scenario file."""

    def plain(value):
        if isinstance(value, Mapping):
            return {str(k): plain(v) for k, v in value.items()}
        if isinstance(value, np.ndarray):
            return value.tolist()
        return value

    return {key: plain(value) for key, value in params.items()}
