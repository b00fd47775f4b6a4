"""How a run ended: the :class:`Status` of a Result and the one function that decides it.

:func:`preflight` holds the checks that depend on the scenario alone (known before the run);
:func:`classify` turns a back-end's :class:`~uavland.solvers.base.Outcome`, the run's metrics
and the pre-flight findings into (status, message). The priority, highest first:

1. ``UNSTABLE``: the sampled loop is unstable at its rate (delta h >= 2). Known before the run;
   the run is still integrated so that its divergence can be seen, and the message says how
   it ended.
2. ``SOLVER_FAILED``: the integrator gave up or the state became non-finite.
3. ``OUT_OF_BOUNDS`` / ``COLLISION`` / ``HARD_LANDING`` / ``MISSED_DECK`` / ``PLANT_FAILED`` /
   ``PLANT_SATURATED``: the run stopped at a contact (a wall / another body, a platform's side
   included), at a touchdown outside the soft limits, where a UAV met its deck's plane beside
   the deck (touchdown mode), or where a vehicle's plant failed or was held at full thrust.
4. ``ENVELOPE_EXCEEDED``: the run reached t_end over a vehicle limit.
5. ``LANDED`` (every pair landed; with ``landing.stop: touchdown`` the run may end at the last
   soft touchdown, and its message says so) / ``MAX_TIME`` (t_end reached, a pair not landed).

Notes that do not change the status are appended to the message: a sampled run whose L rose
(its continuous-time guarantee does not hold there; in touchdown mode the rise before the
landing phase and during it are told apart, the final descent and the held UAVs being outside
the Lyapunov argument), and the vehicle limits a failed run exceeded. Never a silent success:
a run that is not what it seems says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from uavland.solvers.base import Outcome, RunOutput

__all__ = ["Status", "Preflight", "preflight", "classify"]


class Status(str, Enum):
    """How a run ended."""

    LANDED = "landed"  # reached t_end (or landing.stop's last touchdown), every pair landed
    MAX_TIME = "max_time"  # reached t_end, at least one pair not landed
    COLLISION = "collision"  # a body touched an obstacle or another body; stopped there
    OUT_OF_BOUNDS = "out_of_bounds"  # a body touched a workspace wall; stopped there
    SOLVER_FAILED = "solver_failed"  # the integrator gave up or the state became non-finite
    # reached t_end, but a commanded acceleration or a speed exceeded the scenario's vehicle
    # limits (vehicles: section): the run is not one a real vehicle could fly
    ENVELOPE_EXCEEDED = "envelope_exceeded"
    # a sampled-data run whose loop is unstable at its control rate (delta h >= 2); stopped
    # when the divergence reached a wall, another body or a non-finite state
    UNSTABLE = "unstable"
    # touchdown mode: a UAV met its deck outside the soft limits (speed, offset, tilt, a deck
    # not quiescent), or met the deck's plane beside the deck; stopped there
    HARD_LANDING = "hard_landing"
    MISSED_DECK = "missed_deck"
    # a vehicle's plant (plant: section) failed: a quadrotor flipped or its state diverged, or
    # it was held at full thrust for longer than plant.uav.max_saturation_time; stopped there
    PLANT_FAILED = "plant_failed"
    PLANT_SATURATED = "plant_saturated"

    @property
    def ok(self) -> bool:
        return self in (Status.LANDED, Status.MAX_TIME)


@dataclass(frozen=True)
class Preflight:
    """What the scenario alone says about a run: an unstable sampled loop (its message), or
    None."""

    unstable: str | None = None


def preflight(scenario) -> Preflight:
    """The checks that need no integration: the sampled loop's stability at its rate."""
    from uavland.analysis.feasibility import unstable_gains

    rate = scenario.control.rate
    if rate is None:
        return Preflight()
    bad = unstable_gains(scenario.params, rate)
    if not bad:
        return Preflight()
    name, delta, dh = bad[0]
    return Preflight(
        unstable=(
            f"{name} = {delta:g} at {rate:g} Hz: delta*h = {dh:.3g} > 2, the sampled loop is "
            f"unstable (needs a rate above {delta / 2:g} Hz)"
        )
    )


def _ended(out: RunOutput, metrics) -> tuple[Status, str]:
    """Priorities 2, 3 and 5: what the back-end's outcome and the landing test say."""
    if out.outcome in (Outcome.SOLVER_FAILED, Outcome.DIVERGED):
        return Status.SOLVER_FAILED, out.message
    if out.outcome is Outcome.CONTACT:
        status = Status.OUT_OF_BOUNDS if out.contact.out_of_bounds else Status.COLLISION
        return status, out.message
    if out.outcome is Outcome.HARD_LANDING:
        return Status.HARD_LANDING, out.message
    if out.outcome is Outcome.MISSED_DECK:
        return Status.MISSED_DECK, out.message
    if out.outcome is Outcome.PLANT_FAILED:
        return Status.PLANT_FAILED, out.message
    if out.outcome is Outcome.PLANT_SATURATED:
        return Status.PLANT_SATURATED, out.message
    if out.outcome is Outcome.ALL_LANDED and metrics.all_landed:
        return Status.LANDED, f"{out.message}; every pair landed"
    if metrics.all_landed:
        return Status.LANDED, "reached t_end; every pair landed"
    waiting = [str(p.pair) for p in metrics.pairs if not p.landed]
    return Status.MAX_TIME, f"reached t_end; pair(s) {', '.join(waiting)} not landed"


def _lyapunov_note(summary) -> str:
    """A sampled run whose L rose over its control samples: the guarantee does not hold."""
    if summary is None or summary.samples < 1 or not np.isfinite(summary.lyapunov_first):
        return ""
    rise, scale = summary.lyapunov_max_rise, 1e-9 * abs(summary.lyapunov_first)
    start = summary.landing_phase_start
    if start is not None and start >= 0:  # touchdown mode, a landing phase began
        before = summary.lyapunov_rise_before_landing
        note = (
            f"; from t = {start:.4g} s the landing phase (final descent, UAVs held on their "
            "decks) is outside the Lyapunov argument"
        )
        if rise > scale:
            note += f": L rose by up to {rise:.3g} over the run"
        if before > scale:
            note += (
                f"; before it L rose by {before:.3g}, so the continuous-time guarantee "
                "dL/dt <= 0 does not hold in this sampled run"
            )
        return note
    if rise <= scale:
        return ""
    return (
        f"; L is not monotone in this sampled run: it rose by {rise:.3g} (largest rise, "
        f"reached at t = {summary.lyapunov_rise_time:.4g} s), so the continuous-time "
        "guarantee dL/dt <= 0 does not hold here"
    )


def classify(out: RunOutput, metrics, checks: Preflight) -> tuple[Status, str]:
    """(status, message) of a run, by the priority of the module docstring.

    out: the back-end's output; metrics: the run's :class:`uavland.analysis.metrics.Metrics`;
    checks: :func:`preflight` of its scenario.
    """
    status, message = _ended(out, metrics)
    if checks.unstable is not None:
        status, message = Status.UNSTABLE, f"{checks.unstable}; {message}"
    else:
        message += _lyapunov_note(out.sample_summary)
    safety = getattr(out.sample_summary, "safety", None)
    if safety and safety.get("note"):
        message += "; " + safety["note"]
    if not metrics.envelope_ok:
        if status.ok:
            status = Status.ENVELOPE_EXCEEDED
        message += "; vehicle limits exceeded: " + "; ".join(metrics.envelope_violations)
    return status, message
