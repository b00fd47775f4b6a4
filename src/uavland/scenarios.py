"""Built-in scenarios. ``paper()`` is Table I of the paper, exactly."""

from __future__ import annotations

from uavland.scenario import Scenario

__all__ = ["paper", "BUILTIN", "get"]


def paper() -> Scenario:
    """Table I: n = 2 pairs, q = 2 obstacles, workspace 210 x 150 x 120, zero initial velocity.

    Every gain is the Table I value (the defaults of :class:`uavland.scenario.Gains`).
    """
    return Scenario(
        name="paper",
        workspace=(210.0, 150.0, 120.0),
        pairs=[
            {
                "uav": {"position": (30, 20, 100), "radius": 1},
                "platform": {"position": (30, 20, 10), "radius": 4},
                "target": {"position": (200, 130, 10), "radius": 3},
            },
            {
                "uav": {"position": (10, 100, 100), "radius": 1},
                "platform": {"position": (20, 100, 10), "radius": 4},
                "target": {"position": (200, 40, 10), "radius": 3},
            },
        ],
        obstacles=[
            {"center": (150, 100, 21), "radius": 20},
            {"center": (80, 80, 21), "radius": 20},
        ],
        gains={
            "beta": 10,
            "gamma": 10,
            "alpha": 100,
            "varsigma": 100,
            "zeta": 5,
            "psi": 5,
            "delta_uav": (20, 20, 20),
            "delta_platform": (1e3, 1e3, 1e6),
        },
    )


BUILTIN = {"paper": paper}


def get(name: str) -> Scenario:
    """A built-in scenario by name."""
    try:
        return BUILTIN[name]()
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; built-in: {sorted(BUILTIN)}") from None
