"""When a pair counts as landed: ``landing:`` in a scenario, and the hover test's tolerances.

``landing: {mode: hover}`` (the default; the paper's scenario keeps it, so Table I does not
move) is the criterion of :mod:`uavland.analysis.metrics`: a pair is landed from the first time
its UAV stays within ``LandingCriteria.position_tol`` of the landing point and
``LandingCriteria.speed_tol`` of its platform's velocity to the end of the run.

``landing: {mode: touchdown}`` (sampled runs) makes the landing an event: each platform carries
a deck, the horizontal disc of radius ``deck_radius`` (``pairs[i].platform.deck_radius``,
default the platform's radius) in the plane rv above the platform centre, tilting with a ship's
hull; a touchdown is the UAV's lowest point meeting that plane with its centre over the disc.
It is *soft* when the UAV's speed relative to the deck, across and along the deck's normal, its
offset from the deck centre and (6-DoF plants) its tilt are within the limits below, and the
deck is quiescent (a ship's deck: ``quiescent``); the UAV is then held on the deck and carried
with it for the rest of the run (its law is off). A *hard* touchdown ends the run
(``Status.HARD_LANDING``), so does meeting the deck's plane just outside the disc
(``Status.MISSED_DECK``) or striking the platform's side (``Status.COLLISION``). A final
descent brings the UAV down in finite time (:class:`Descent`). ``stop: touchdown`` ends the run
at the last pair's soft touchdown (``Status.LANDED``, its message says where it stopped)
instead of carrying the landed UAVs on to t_end: the studies' cheaper question "did every pair
land", with no metric of what happens after (platforms reaching their targets).
docs/model.md, "Touchdown", says what the phase does to L.

Defaults and where they come from: a descent at 0.3 m/s (ArduPilot's final LAND_SPEED is
0.5 m/s, PX4's MPC_LAND_SPEED 0.7 m/s); a soft touchdown within 1 m/s vertical (the hard-landing
speed of :class:`LandingCriteria`), 0.5 m/s horizontal, 15 deg of tilt; a quiescent ship deck
within 2.5 deg roll, 1.5 deg pitch and 1 m/s heave rate (the kind of limits NATO STANAG 4154
sets for helicopter operations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict

from uavland.scenario.numbers import Positive

__all__ = ["LandingCriteria", "Landing", "Descent", "Quiescent"]


@dataclass(frozen=True)
class LandingCriteria:
    """Tolerances of the hover landing test: distance (m) and relative speed (m/s); and the
    relative speed at touchdown above which a touchdown counts as hard (m/s)."""

    position_tol: float = 0.1
    speed_tol: float = 0.05
    hard_landing_speed: float = 1.0

    def __post_init__(self):
        for name in ("position_tol", "speed_tol", "hard_landing_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"landing.{name}: must be a positive finite number, got {value}")


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Descent(_Frozen):
    """The final descent of touchdown mode: once a UAV is within ``capture_radius`` (m) of its
    deck's centre across the deck, within ``capture_speed`` (m/s) of the deck's velocity and at
    most ``capture_height`` (m) above it, its command along the deck's normal becomes the deck's
    acceleration plus ``gain`` (1/s) times the error to a descent at ``speed`` (m/s) relative to
    the deck, and across the deck the deck's acceleration plus a critically damped PD on its
    offset and relative velocity (gains gain^2 / 4, gain: the UAV tracks the deck). It leaves
    the descent (the law takes over again) if its offset grows beyond twice the capture radius
    (and half the platform's radius) or the deck stops being quiescent. Before that, a UAV over
    its deck or within ``align_radius`` (m) beyond the deck's edge (its sphere's included)
    aligns over the deck (tracking it as in the descent, at no more than ``align_speed`` m/s
    relative to it) and is held at least ``capture_height`` above it (climbing back at no more
    than ``speed``): approach, align over the deck, descend."""

    capture_radius: Positive = 0.3
    capture_speed: Positive = 0.3
    capture_height: Positive = 5.0
    speed: Positive = 0.3
    gain: Positive = 2.0
    align_radius: Positive = 2.0
    align_speed: Positive = 1.0


class Quiescent(_Frozen):
    """A deck still enough for a touchdown: |roll| and |pitch| (deg) and the deck's vertical
    speed (m/s) within these."""

    roll: Positive = 2.5
    pitch: Positive = 1.5
    heave_rate: Positive = 1.0


class Landing(_Frozen):
    """The ``landing:`` section (see the module docstring)."""

    mode: Literal["hover", "touchdown"] = "hover"
    max_vertical_speed: Positive = 1.0
    max_horizontal_speed: Positive = 0.5
    max_offset: Positive | None = None  # m; None: the deck radius
    max_tilt: Positive = 15.0  # deg, 6-DoF plants
    descent: Descent = Descent()
    quiescent: Quiescent = Quiescent()
    # t_end: the run goes on to t_end (the landed UAVs carried on their decks); touchdown:
    # touchdown mode only, the run ends at the last pair's soft touchdown
    stop: Literal["t_end", "touchdown"] = "t_end"

    @property
    def touchdown(self) -> bool:
        return self.mode == "touchdown"
