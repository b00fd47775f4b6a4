"""uavland: Lyapunov-based control of several UAVs landing on moving ground platforms."""

from uavland import scenarios
from uavland._version import __version__
from uavland.controller import Command, Controller
from uavland.ensemble import simulate_many
from uavland.flight import fly  # RotorPy itself is imported only when flying
from uavland.metrics import LandingCriteria
from uavland.model.control import LAWS, ControlLaw, register_law
from uavland.result import Result, SimulationFailed, Snapshot, Status
from uavland.scenario import Scenario, ScenarioError
from uavland.simulate import simulate
from uavland.tuning import tune  # optuna itself is imported only when tuning

__all__ = [
    "Command",
    "Controller",
    "LAWS",
    "ControlLaw",
    "LandingCriteria",
    "Result",
    "Scenario",
    "ScenarioError",
    "SimulationFailed",
    "Snapshot",
    "Status",
    "__version__",
    "register_law",
    "fly",
    "scenarios",
    "simulate",
    "simulate_many",
    "tune",
]
