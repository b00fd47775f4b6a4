"""Scenario: a typed, validated, immutable description of one landing problem.

The pydantic models below mirror the scenario file format (YAML or JSON) one to one, so the
file schema, the Python API and the JSON Schema printed by ``uavland schema`` are one thing.

Gains follow the paper's indexing (Table I, section IV-A):

========  ==========================  ==========================================
gain      paper symbol                may be given as
========  ==========================  ==========================================
beta      beta_is   UAV - wall s      scalar, or 6 values (walls x0, y0, z0,
gamma     gamma_is  platform - wall   x_max, y_max, z_max)
alpha     alpha_ir  UAV - obstacle r  scalar, or q values (one per obstacle)
varsigma  varsigma_ir  platform - obst.
zeta      zeta_ij   UAV i - UAV j     scalar, or n values (in pairs[i].gains entry i is
                                      ignored and may be 0)
psi       psi_ij    platform i - j
kappa     kappa_ij  UAV i - platform j  scalar, or n values (entry i ignored); used only
                                      with ``avoid_other_platforms: true`` (not the paper)
delta_uav       delta_i1..3           scalar, or 3 values (x, y, z)
delta_platform  delta_i4..6           scalar, or 3 values (x, y, z)
========  ==========================  ==========================================

The index i (which pair) comes from where the gain is written: ``gains`` at the top level sets
every pair, ``pairs[i].gains`` overrides pair i only.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from functools import cached_property
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)
from scipy.spatial import cKDTree

from uavland import fileformat as ff
from uavland.model.control import LAWS
from uavland.model.params import Params
from uavland.model.state import pack
from uavland.scenario.attraction import Attraction
from uavland.scenario.control import ControlSettings
from uavland.scenario.disturbances import Disturbances
from uavland.scenario.landing import Landing
from uavland.scenario.motion import PlatformMotionSpec
from uavland.scenario.numbers import Finite, Positive
from uavland.scenario.overlap import overlapping_pairs, uav_on_platform
from uavland.scenario.pairing import assign_platforms
from uavland.scenario.plant import Plant
from uavland.scenario.platform_motion import PlatformMotion, platform_motion_problem
from uavland.scenario.safety import Communication, Safety
from uavland.scenario.sensing import Sensing
from uavland.scenario.vehicles import Vehicles

__all__ = [
    "Body",
    "Platform",
    "Target",
    "Obstacle",
    "PairGains",
    "Gains",
    "Pair",
    "SimulationSettings",
    "Scenario",
    "ScenarioError",
    "check_control",
    "check_landing",
    "scenario_from_data",
    "parse_scenario",
    "load_scenario",
    "scenario_to_yaml",
    "scenario_to_json",
    "save_scenario",
    "scenario_schema",
    "unknown_law",
]


class ScenarioError(ff.FieldError):
    """A scenario that cannot be simulated; ``path`` names the offending field."""


def check_control(scenario) -> None:
    """Cross-field rules of ``control:`` and ``disturbances:`` (ScenarioError naming the field)."""
    c = scenario.control
    if c.rate is None:
        for name in ("delay", "dropout"):
            if getattr(c, name) != 0:
                raise ScenarioError(f"control.{name}", "needs a sampled controller (control.rate)")
        if c.saturate:
            raise ScenarioError("control.saturate", "needs a sampled controller (control.rate)")
        if scenario.disturbances.active:
            raise ScenarioError("disturbances", "need a sampled controller (control.rate)")
        return
    v = scenario.vehicles
    if c.saturate and v.uav.max_accel is None and v.platform.max_accel is None:
        raise ScenarioError(
            "control.saturate", "needs vehicles.uav.max_accel or vehicles.platform.max_accel"
        )


def check_landing(scenario) -> None:
    """Cross-field rules of ``landing:`` and the platforms' ``motion`` (ScenarioError naming the
    field): both need a sampled controller; a route starts where its platform starts; a
    motion spec the plant refuses is named by its field."""
    sampled = scenario.control.rate is not None
    if not scenario.plant.point_mass and not sampled:
        which = "uav" if scenario.plant.uav.model != "point-mass" else "platform"
        raise ScenarioError(f"plant.{which}.model", "needs a sampled controller (control.rate)")
    if scenario.plant.uav.model == "quadrotor" and not scenario.plant.uav.max_tilt < 90.0:
        raise ScenarioError("plant.uav.max_tilt", "must be below 90 deg")
    if scenario.sensing is not None:
        if not sampled:
            raise ScenarioError("sensing", "needs a sampled controller (control.rate)")
        q = scenario.sensing.filter.process_noise
        if isinstance(q, tuple) and len(q) != scenario.n:
            raise ScenarioError(
                "sensing.filter.process_noise",
                f"one value per pair: {len(q)} given for {scenario.n} pairs",
            )
    _check_safety(scenario, sampled)
    if scenario.landing.touchdown and not sampled:
        raise ScenarioError("landing.mode", "touchdown needs a sampled controller (control.rate)")
    if scenario.landing.stop == "touchdown" and not scenario.landing.touchdown:
        raise ScenarioError("landing.stop", "stop: touchdown needs landing.mode: touchdown")
    for i, pair in enumerate(scenario.pairs):
        motion = pair.platform.motion
        if motion is None:
            continue
        path = f"pairs[{i}].platform.motion"
        if not sampled:
            raise ScenarioError(path, "a platform with its own motion needs control.rate")
        spec = _motion_spec(motion, pair.platform, path)
        if motion.kind == "route":
            start = spec.path.point_at([spec.start_offset])[0]
            x, y, _ = pair.platform.position
            if math.hypot(x - start[0], y - start[1]) > 1e-6:
                raise ScenarioError(
                    f"pairs[{i}].platform.position",
                    f"the route starts at ({start[0]:.6g}, {start[1]:.6g}); "
                    "start the platform there",
                )


def _check_safety(scenario, sampled: bool) -> None:
    """Cross-field rules of ``safety:`` and ``communication:`` (ScenarioError naming the field)."""
    v = scenario.vehicles
    if scenario.safety is not None:
        if not sampled:
            raise ScenarioError("safety", "needs a sampled controller (control.rate)")
        for kind in ("uav", "platform"):
            if getattr(v, kind).max_accel is None:
                raise ScenarioError("safety", f"needs vehicles.{kind}.max_accel (the limits)")
    c = scenario.communication
    if c is not None:
        if not sampled:
            raise ScenarioError("communication", "needs a sampled controller (control.rate)")
        if scenario.sensing is not None:
            raise ScenarioError("communication", "not implemented together with sensing:")
        if scenario.safety is not None and scenario.safety.mode == "joint":
            raise ScenarioError("safety.mode", "decentralised control needs per_vehicle")


def _motion_spec(motion, platform, path: str):
    """The plant's spec of a platform's motion; its ValueError as a ScenarioError."""
    try:
        if motion.kind == "route":
            return motion.to_spec(height=platform.position[2])
        return motion.to_spec()
    except ValueError as exc:
        field, _, problem = str(exc).partition(": ")
        if not problem:
            field, problem = "", str(exc)
        raise ScenarioError(f"{path}.{field}" if field else path, problem) from None


def _finite_vec(value: tuple[float, ...]) -> tuple[float, ...]:
    for v in value:
        if not math.isfinite(v):
            raise ValueError("every component must be a finite number")
    return value


Vec3 = Annotated[tuple[Finite, Finite, Finite], AfterValidator(_finite_vec)]
PositiveList = tuple[Positive, ...]
Gain = Positive | Annotated[PositiveList, Field(min_length=1)]
# pairs[i].gains.zeta / psi / kappa: entry i (pair i with itself) is ignored, so it may be 0;
# Scenario._check_own_pair_entries checks the signs (> 0, entry i >= 0)
OwnPairGain = Positive | Annotated[tuple[Finite, ...], Field(min_length=1)]
_OWN_PAIR_IGNORED = ("zeta", "psi", "kappa")


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Body(_Frozen):
    """A UAV or a platform: a sphere of ``radius`` (m) centred at ``position`` (m)."""

    position: Vec3
    velocity: Vec3 = (0.0, 0.0, 0.0)
    radius: Positive


class Platform(Body):
    """A platform: a sphere of ``radius`` with a deck on top (touchdown mode) of
    ``deck_radius`` (m; None: the platform's radius), moved by the law unless ``motion`` makes
    it drive its own way (:mod:`uavland.scenario.motion`: a car on a route, a ship)."""

    deck_radius: Positive | None = None
    motion: PlatformMotionSpec | None = None


class Target(_Frozen):
    """The fixed target of a platform: centre ``position`` and ``radius`` (r_tau, Table I)."""

    position: Vec3
    radius: Positive = 3.0


class Obstacle(_Frozen):
    """A fixed spherical obstacle (eq. 10, 11)."""

    center: Vec3
    radius: Positive


class PairGains(_Frozen):
    """Per-pair overrides; any key left out takes the scenario-wide value."""

    beta: Gain | None = None
    gamma: Gain | None = None
    alpha: Gain | None = None
    varsigma: Gain | None = None
    zeta: OwnPairGain | None = None  # n values: entry i (this pair) is ignored and may be 0
    psi: OwnPairGain | None = None
    kappa: OwnPairGain | None = None
    delta_uav: Gain | None = None
    delta_platform: Gain | None = None


class Gains(_Frozen):
    """Scenario-wide gains; every default is the value of Table I."""

    beta: Gain = 10.0
    gamma: Gain = 10.0
    alpha: Gain = 100.0
    varsigma: Gain = 100.0
    zeta: Gain = 5.0
    psi: Gain = 5.0
    kappa: Gain = 5.0  # UAV i - platform j != i; only with avoid_other_platforms
    delta_uav: Gain = (20.0, 20.0, 20.0)
    delta_platform: Gain = (1.0e3, 1.0e3, 1.0e6)


class Pair(_Frozen):
    """UAV i, the platform it lands on, and the platform's target."""

    uav: Body
    platform: Platform
    target: Target
    gains: PairGains | None = None


class SimulationSettings(_Frozen):
    """Defaults for :func:`uavland.simulate`; arguments and CLI flags override them."""

    t_end: Positive = 2200.0
    law: str = "exact"
    rtol: Positive = 1e-8
    atol: Positive = 1e-10


_GAIN_LENGTH = {
    "beta": "walls",
    "gamma": "walls",
    "alpha": "obstacles",
    "varsigma": "obstacles",
    "zeta": "pairs",
    "psi": "pairs",
    "kappa": "pairs",
    "delta_uav": "axes",
    "delta_platform": "axes",
}


def _broadcast_gain(value, length: int, path: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        return np.full(length, float(arr[0]))
    if arr.size != length:
        raise ScenarioError(path, f"expected 1 or {length} values, got {arr.size}")
    return arr


# The gains that belong to the platform of a pair (they move with it when pairing is "auto").
PLATFORM_GAINS = ("gamma", "varsigma", "psi", "delta_platform")


class Scenario(_Frozen):
    """One landing problem: workspace, pairs, obstacles, gains and simulation defaults.

    Build one in Python, from a file (``Scenario.from_file``), or take a built-in from
    :mod:`uavland.scenario.builtins`. Invalid values raise :class:`ScenarioError` (or pydantic's
    ``ValidationError`` for wrong types), naming the field.
    """

    name: str = "scenario"
    workspace: tuple[Positive, Positive, Positive]
    pairs: Annotated[list[Pair], Field(min_length=1)]
    obstacles: list[Obstacle] = Field(default_factory=list)
    gains: Gains = Field(default_factory=Gains)
    simulation: SimulationSettings = Field(default_factory=SimulationSettings)
    # "fixed": UAV i lands on platform i (the paper); "auto": see assign_platforms
    pairing: Literal["fixed", "auto"] = "fixed"
    vehicles: Vehicles = Field(default_factory=Vehicles)  # limits; none = the paper
    control: ControlSettings = Field(default_factory=ControlSettings)  # rate null = continuous
    disturbances: Disturbances = Field(default_factory=Disturbances)  # all off = the paper
    attraction: Attraction = Field(default_factory=Attraction)  # shaping; default = the paper
    # Not the paper: add Gp_i kappa_ij / Mpv_ij to L, so that UAV i avoids every
    # other pair's platform j (see docs/model.md). False keeps eq. (14) as printed.
    avoid_other_platforms: bool = False
    platform_motion: PlatformMotion = "free"  # planar: held at their height (platform_motion.py)
    landing: Landing = Field(default_factory=Landing)  # hover (default) or touchdown
    plant: Plant = Field(default_factory=Plant)  # point masses (default) or real vehicles
    sensing: Sensing | None = None  # None: the law reads the true states (the paper)
    safety: Safety | None = None  # None: no safety filter (the paper)
    communication: Communication | None = None  # None: the centralised law (the paper)

    @property
    def n(self) -> int:
        return len(self.pairs)

    @property
    def q(self) -> int:
        return len(self.obstacles)

    @model_validator(mode="after")
    def _check_domain(self) -> Scenario:
        # Lengths of per-index gains first: they need n and q.
        counts = {"walls": 6, "obstacles": self.q, "pairs": self.n, "axes": 3}
        for key, kind in _GAIN_LENGTH.items():
            _broadcast_gain(getattr(self.gains, key), counts[kind], f"gains.{key}")
            for i, pair in enumerate(self.pairs):
                if pair.gains is not None and getattr(pair.gains, key) is not None:
                    _broadcast_gain(
                        getattr(pair.gains, key), counts[kind], f"pairs[{i}].gains.{key}"
                    )
        self._check_own_pair_entries()
        self._check_initial_state()
        check_control(self)
        check_landing(self)
        if self.attraction.active and self.simulation.law == "paper":
            raise ScenarioError("attraction", "the printed law (law: paper) has no shaping")
        if (problem := platform_motion_problem(self)) is not None:
            raise ScenarioError(*problem)
        return self

    def _check_own_pair_entries(self) -> None:
        """pairs[i].gains.zeta/psi/kappa lists: every entry but i (a 1-value list: that value,
        for every other pair) must be > 0; entry i is ignored and may be 0."""
        for i, pair in enumerate(self.pairs):
            for key in _OWN_PAIR_IGNORED:
                value = None if pair.gains is None else getattr(pair.gains, key)
                if not isinstance(value, tuple):
                    continue
                for j, v in enumerate(value):
                    path = f"pairs[{i}].gains.{key}[{j}]"
                    if j == i and len(value) == self.n:
                        if v < 0:
                            why = f"ignored: pair {i} with itself"
                            raise ScenarioError(path, f"must be >= 0 ({why}), got {v:g}")
                    elif v <= 0:
                        raise ScenarioError(path, f"must be greater than 0, got {v:g}")

    def _check_initial_state(self) -> None:
        """The initial state must lie in D(L): every W, F, M of eq. (8)-(13) positive.

        Vectorised (k-d trees for the pairwise tests) so that 10,000 pairs validate in well
        under a second. The error reported is the first one in file order: pair by pair (UAV,
        platform, target), walls before obstacles, then UAV-UAV and platform-platform overlaps,
        then a UAV overlapping a platform (its own or another pair's; not a term of L, but a
        contact the run would stop at).
        """
        eta = np.asarray(self.workspace, dtype=float)
        n = self.n
        kinds = ("uav", "platform", "target")
        # spheres[3 i + k] is pairs[i].<kinds[k]>
        centre = np.empty((n, 3, 3))
        radius = np.empty((n, 3))
        for i, pair in enumerate(self.pairs):
            for k, kind in enumerate(kinds):
                body = getattr(pair, kind)
                centre[i, k] = body.position
                radius[i, k] = body.radius
        centre = centre.reshape(3 * n, 3)
        radius = radius.reshape(3 * n)
        low = centre - radius[:, None]
        high = eta - (centre + radius[:, None])
        outside = (low <= 0) | (high <= 0)  # (3n, 3)
        wall_bad = outside.any(axis=1)
        obstacle_hit = np.full(3 * n, -1)  # first obstacle index each sphere is inside, or -1
        if self.q:
            o_centre = np.array([o.center for o in self.obstacles], dtype=float)
            o_radius = np.array([o.radius for o in self.obstacles], dtype=float)
            if 3 * n * self.q <= 1_000_000:
                dist = np.linalg.norm(centre[:, None, :] - o_centre[None, :, :], axis=-1)
                inside = dist <= radius[:, None] + o_radius[None, :]
                rows = np.flatnonzero(inside.any(axis=1))
                obstacle_hit[rows] = inside[rows].argmax(axis=1)
            else:
                tree = cKDTree(o_centre)
                near = tree.query_ball_point(centre, r=radius + o_radius.max())
                for s in np.flatnonzero([len(c) > 0 for c in near]):
                    cand = np.sort(np.asarray(near[s], dtype=int))
                    dist = np.linalg.norm(o_centre[cand] - centre[s], axis=1)
                    hit = cand[dist <= radius[s] + o_radius[cand]]
                    if hit.size:
                        obstacle_hit[s] = hit[0]
        bad = np.flatnonzero(wall_bad | (obstacle_hit >= 0))
        if bad.size:
            s = int(bad[0])
            i, k = divmod(s, 3)
            path = f"pairs[{i}].{kinds[k]}.position"
            if wall_bad[s]:
                axis = int(np.argmax(outside[s]))
                raise ScenarioError(
                    path,
                    f"not strictly inside the workspace along {'xyz'[axis]} "
                    f"(centre {centre[s, axis]:g}, radius {radius[s]:g}, "
                    f"box [0, {eta[axis]:g}])",
                )
            r = int(obstacle_hit[s])
            obstacle = self.obstacles[r]
            dist = float(np.linalg.norm(centre[s] - np.asarray(obstacle.center)))
            reach = radius[s] + obstacle.radius
            raise ScenarioError(path, f"inside obstacle {r} (distance {dist:.4g} <= {reach:.4g})")
        centre = centre.reshape(n, 3, 3)
        radius = radius.reshape(n, 3)
        for k, kind in enumerate(kinds[:2]):
            pair_ij = overlapping_pairs(centre[:, k], radius[:, k])
            if pair_ij is not None:
                i, j = pair_ij
                dist = float(np.linalg.norm(centre[i, k] - centre[j, k]))
                reach = radius[i, k] + radius[j, k]
                raise ScenarioError(
                    f"pairs[{j}].{kind}.position",
                    f"overlaps pairs[{i}].{kind} (distance {dist:.4g} <= {reach:.4g})",
                )
        hit = uav_on_platform(centre[:, 0], radius[:, 0], centre[:, 1], radius[:, 1])
        if hit is not None:
            i, j = hit
            dist = float(np.linalg.norm(centre[i, 0] - centre[j, 1]))
            reach = radius[i, 0] + radius[j, 1]
            whose = "its own platform" if i == j else f"pairs[{j}].platform"
            raise ScenarioError(
                f"pairs[{i}].uav.position",
                f"overlaps {whose} (distance {dist:.4g} <= {reach:.4g})",
            )

    @cached_property
    def assignment(self) -> list[int]:
        """pairing[i] = the index (in the file) of the platform UAV i lands on:
        ``list(range(n))`` for ``pairing: fixed``, :func:`assign_platforms` for ``auto``."""
        if self.pairing == "fixed":
            return list(range(self.n))
        return assign_platforms(
            np.array([p.uav.position for p in self.pairs], dtype=float),
            np.array([p.uav.radius for p in self.pairs], dtype=float),
            np.array([p.platform.position for p in self.pairs], dtype=float),
            np.array([p.platform.radius for p in self.pairs], dtype=float),
        )

    def assigned(self) -> Scenario:
        """This scenario with its platforms reordered by :attr:`assignment`: pair i is UAV i,
        platform ``assignment[i]`` with its target and its platform-side gains
        (``PLATFORM_GAINS``; per-platform psi lists reindexed). The model and the kernels then
        run unchanged. For ``fixed`` (or an assignment that is the file order) it is ``self``."""
        perm = self.assignment
        if perm == list(range(self.n)):
            return self
        data = self.model_dump()
        old = data["pairs"]

        def reindexed(value):  # a per-platform list of n psi values follows the platforms
            if isinstance(value, (list, tuple)) and len(value) == self.n and self.n > 1:
                return [value[perm[j]] for j in range(self.n)]
            return value

        pairs = []
        for i, k in enumerate(perm):
            uav_gains, platform_gains = old[i]["gains"] or {}, old[k]["gains"] or {}
            gains = {key: uav_gains.get(key) for key in PairGains.model_fields}
            for key in PLATFORM_GAINS:
                value = platform_gains.get(key)
                gains[key] = reindexed(value) if key == "psi" else value
            pairs.append(
                {
                    "uav": old[i]["uav"],
                    "platform": old[k]["platform"],
                    "target": old[k]["target"],
                    "gains": gains if any(v is not None for v in gains.values()) else None,
                }
            )
        data["pairs"] = pairs
        data["gains"]["psi"] = reindexed(data["gains"]["psi"])
        return Scenario.model_validate(data)

    @cached_property
    def params(self) -> Params:
        """The scenario as the arrays the model uses (see :class:`Params`)."""
        n, q = self.n, self.q
        counts = {"walls": 6, "obstacles": q, "pairs": n, "axes": 3}
        rows: dict[str, list[np.ndarray]] = {key: [] for key in _GAIN_LENGTH}
        for i, pair in enumerate(self.pairs):
            for key, kind in _GAIN_LENGTH.items():
                value = getattr(self.gains, key)
                path = f"gains.{key}"
                if pair.gains is not None and getattr(pair.gains, key) is not None:
                    value = getattr(pair.gains, key)
                    path = f"pairs[{i}].gains.{key}"
                rows[key].append(_broadcast_gain(value, counts[kind], path))

        def matrix(key: str, width: int) -> np.ndarray:
            return np.array(rows[key], dtype=float).reshape(n, width)

        zeta = matrix("zeta", n)
        psi = matrix("psi", n)
        np.fill_diagonal(zeta, 0.0)
        np.fill_diagonal(psi, 0.0)
        kappa = matrix("kappa", n)
        np.fill_diagonal(kappa, 0.0)
        obstacle_center = np.array([o.center for o in self.obstacles], dtype=float).reshape(q, 3)
        params = Params(
            workspace=np.asarray(self.workspace, dtype=float),
            uav_radius=np.array([p.uav.radius for p in self.pairs], dtype=float),
            platform_radius=np.array([p.platform.radius for p in self.pairs], dtype=float),
            target=np.array([p.target.position for p in self.pairs], dtype=float),
            target_radius=np.array([p.target.radius for p in self.pairs], dtype=float),
            obstacle_center=obstacle_center,
            obstacle_radius=np.array([o.radius for o in self.obstacles], dtype=float),
            beta=matrix("beta", 6),
            gamma=matrix("gamma", 6),
            alpha=matrix("alpha", q),
            varsigma=matrix("varsigma", q),
            zeta=zeta,
            psi=psi,
            delta_uav=matrix("delta_uav", 3),
            delta_platform=matrix("delta_platform", 3),
            attraction=self.attraction.as_array(n) if self.attraction.active else None,
            kappa=kappa if self.avoid_other_platforms else None,
            planar=self.platform_motion == "planar",
        )
        for field in params.__dataclass_fields__:
            if isinstance(getattr(params, field), np.ndarray):
                getattr(params, field).setflags(write=False)
        return params

    def initial_state(self) -> np.ndarray:
        """The initial state vector x0, shape (12 n,); layout in :mod:`uavland.model.state`."""
        return pack(
            uav_pos=np.array([p.uav.position for p in self.pairs], dtype=float),
            uav_vel=np.array([p.uav.velocity for p in self.pairs], dtype=float),
            platform_pos=np.array([p.platform.position for p in self.pairs], dtype=float),
            platform_vel=np.array([p.platform.velocity for p in self.pairs], dtype=float),
        )

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> Scenario:
        """Read a YAML or JSON scenario file (see docs/cli.md for the format).

        Raises :class:`uavland.fileformat.InputError` (a ValueError; also
        ``uavland.fileformat.InputError``) whose message is one line naming the field and the
        problem.
        """
        return load_scenario(path)

    @classmethod
    def from_yaml(cls, text: str) -> Scenario:
        """Parse YAML (or JSON) text; errors as in :meth:`from_file`."""
        return parse_scenario(text)

    def to_yaml(self) -> str:
        """The fully resolved scenario (every default filled in) as YAML text."""
        return scenario_to_yaml(self)

    def to_file(self, path: str | os.PathLike) -> Path:
        """Write the resolved scenario, JSON for ``.json`` and YAML otherwise, atomically."""
        return save_scenario(self, path)

    def with_updates(self, **changes) -> Scenario:
        """A validated copy with top-level fields replaced (``name=``, ``gains=`` ...)."""
        data = self.model_dump()
        for key, value in changes.items():
            data[key] = value.model_dump() if isinstance(value, BaseModel) else value
        return Scenario.model_validate(data)


# -- files in and out (the text itself: uavland.fileformat) -----------------------------------
def format_validation_error(exc: ValidationError) -> ff.InputError:
    """The first problem of a pydantic ``ValidationError`` on a Scenario, as one InputError."""
    return ff.format_validation_error(exc, Scenario)


def _check_law(scenario: Scenario) -> None:
    law = scenario.simulation.law
    if law not in LAWS:
        raise ff.InputError("simulation.law", unknown_law(law))


def unknown_law(law: str) -> str:
    """The problem text for a law name that is not registered."""
    hint = ff.suggest(law, list(LAWS))
    return f"unknown law {law!r}" + (hint or f"; choose one of: {', '.join(sorted(LAWS))}")


def scenario_from_data(data: object, base_dir: str | os.PathLike | None = None) -> Scenario:
    """Validate parsed file content (a mapping) into a Scenario; every problem is InputError.
    ``base_dir``: the folder that relative paths in it (``plant.uav.vehicle``) start from; None
    for the working folder."""
    if not isinstance(data, Mapping):
        kind = "nothing" if data is None else ff.kind_of(data)
        raise ff.InputError(
            "scenario", f"expected a mapping of keys (name, workspace, pairs ...), got {kind}"
        )
    try:
        context = None if base_dir is None else {"base_dir": Path(base_dir)}
        scenario = Scenario.model_validate(dict(data), context=context)
    except ValidationError as exc:
        raise format_validation_error(exc) from None
    except ScenarioError as exc:
        raise ff.InputError(exc.path, exc.problem) from None
    _check_law(scenario)
    return scenario


def parse_scenario(text: str, fmt: str = "yaml", source: str = "<text>") -> Scenario:
    """A Scenario from YAML or JSON text (``fmt`` "yaml" or "json")."""
    return scenario_from_data(ff.parse_document(text, fmt, source))


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Read a scenario file: ``.json`` as JSON, anything else as YAML (JSON is YAML too); a
    relative path inside it is taken from the file's folder."""
    return scenario_from_data(ff.read_document(path), Path(path).absolute().parent)


def _resolved(scenario: Scenario) -> dict:
    # Every default filled in; per-pair gain overrides that were not given are left out.
    return scenario.model_dump(mode="json", exclude_none=True)


_YAML_HEADER = """\
# uavland scenario file (YAML; JSON with the same keys works too).
# Lengths in metres, velocities in m/s, times in seconds. The box is [0, eta_i] per axis.
# Gains (Table I defaults): beta UAV-walls, gamma platform-walls, alpha UAV-obstacles,
# varsigma platform-obstacles, zeta UAV-UAV, psi platform-platform, delta_uav and
# delta_platform the damping (x, y, z). Each may be one number or one per wall (6),
# obstacle (q) or pair (n); pairs[i].gains overrides them for pair i.
# pairing: fixed (UAV i lands on platform i) or auto (Hungarian assignment, docs/model.md).
# Check with `uavland scenario validate FILE`, run with `uavland run FILE`.
"""


def scenario_to_yaml(scenario: Scenario, *, header: bool = True) -> str:
    """The resolved scenario as YAML text; loading it gives back an equal Scenario."""
    return ff.dump_yaml(_resolved(scenario), _YAML_HEADER if header else "")


def scenario_to_json(scenario: Scenario) -> str:
    """The resolved scenario as JSON text (2-space indent, trailing newline)."""
    return ff.dump_json(_resolved(scenario))


def save_scenario(scenario: Scenario, path: str | os.PathLike) -> Path:
    """Write the resolved scenario to ``path`` (JSON for ``.json``, YAML otherwise), atomically."""
    path = Path(path)
    text = (
        scenario_to_json(scenario) if path.suffix.lower() == ".json" else scenario_to_yaml(scenario)
    )
    return ff.atomic_write_text(path, text)


def scenario_schema() -> dict:
    """The JSON Schema of scenario files, generated from the pydantic models."""
    schema = Scenario.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema.setdefault("title", "uavland scenario")
    return schema
