"""The ``sensing:`` section: what each UAV knows of its platform (sampled runs; off by default).

With ``sensing:`` given, UAV i's law no longer reads platform i's true state: it reads its own
estimate, a Kalman filter (:mod:`uavland.loop.estimation`) fed by relative fixes (``fix``: a
camera on a fiducial, a beacon: rate, latency with jitter, noise, dropout, outliers, and a field
of view, a cone below the UAV out to a range) and, optionally, the platform's own reports over a
radio link (``link``), each measurement time-stamped at capture and fused at its capture time
(a state buffer and re-propagation); the UAV's own state carries the error of its navigation
filter (``own``). Seeded and reproducible bit for bit (``seed``; by default the scenario's
``disturbances.seed``, so that one seed, a robustness study's trial seed, draws everything).

While its filter has no recent fix (searching, or lost: no fix accepted for
``filter.lost_timeout`` s) a UAV does not descend: it leaves its final descent, climbs back to
the capture height and keeps following the filter's prediction until fixes come back.
docs/practice.md, "Sensing and estimation", has the model, the filter's
equations and the numbers.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from uavland.scenario.numbers import Finite, NonNegative, Positive

__all__ = ["Sensing", "FixSettings", "LinkSettings", "OwnSettings", "FilterSettings"]

Probability = Annotated[Finite, Field(ge=0.0, lt=1.0)]
Std = NonNegative | tuple[NonNegative, NonNegative, NonNegative]


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FixSettings(_Frozen):
    """A relative fix of the platform from the UAV: rate (Hz), latency and its jitter (s,
    uniform or half-gaussian), noise (m per world axis), dropout probability in [0, 1),
    outliers (rate in [0, 1], size m), a field of view: the half-angle (deg) of a cone below the
    UAV and a range (m, None: unlimited)."""

    rate: Positive = 10.0
    latency: NonNegative = 0.1
    jitter: NonNegative = 0.0
    jitter_kind: Literal["uniform", "gaussian"] = "uniform"
    noise: Std = 0.05
    dropout: Probability = 0.0
    outlier_rate: Annotated[Finite, Field(ge=0.0, le=1.0)] = 0.0
    outlier_size: NonNegative = 0.0
    half_angle: Annotated[Finite, Field(gt=0.0, lt=90.0)] = 60.0
    max_range: Positive | None = None


class LinkSettings(_Frozen):
    """The platform's reported state over a radio link: rate (Hz), latency and jitter (s),
    position (m) and velocity (m/s) noise per axis, loss probability in [0, 1), outliers."""

    rate: Positive = 5.0
    latency: NonNegative = 0.1
    jitter: NonNegative = 0.0
    jitter_kind: Literal["uniform", "gaussian"] = "uniform"
    position_noise: Std = 0.5
    velocity_noise: Std = 0.1
    dropout: Probability = 0.0
    outlier_rate: Annotated[Finite, Field(ge=0.0, le=1.0)] = 0.0
    outlier_size: NonNegative = 0.0


class OwnSettings(_Frozen):
    """The error of each UAV's own-state estimate: std per axis (m, m/s), correlation time
    (s; 0: white)."""

    position_noise: Std = 0.0
    velocity_noise: Std = 0.0
    correlation_time: NonNegative = 0.0


class FilterSettings(_Frozen):
    """The platform filter: ``cv`` (constant velocity) or ``ca`` (constant acceleration), its
    process noise q, the innovation gate's chi-square probability (1: no gate), the lost-target
    timeout (s), ``ignore_latency`` (fuse each fix at its arrival, as a filter unaware of the
    delay does), the prior's and a re-acquisition's std (position m, velocity m/s,
    acceleration m/s^2). ``process_noise`` is one q for every pair or a list of one per pair
    (a platform that drives straight and one that manoeuvres need different q)."""

    model: Literal["cv", "ca"] = "cv"
    process_noise: Positive | Annotated[tuple[Positive, ...], Field(min_length=1)] = 1.0
    gate: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.999
    lost_timeout: Positive = 1.0
    ignore_latency: bool = False
    use_link_velocity: bool = True
    initial_std: tuple[Positive, Positive, NonNegative] = (1.0, 1.0, 1.0)
    reacquire_std: tuple[NonNegative, NonNegative, NonNegative] = (0.0, 1.0, 1.0)


class Sensing(_Frozen):
    """The ``sensing:`` section (see the module docstring)."""

    fix: FixSettings | None = Field(default_factory=FixSettings)
    link: LinkSettings | None = None
    own: OwnSettings = Field(default_factory=OwnSettings)
    filter: FilterSettings = Field(default_factory=FilterSettings)
    seed: Annotated[int, Field(ge=0)] | None = None  # None: disturbances.seed

    def specs(self, disturbance_seed: int = 0):
        """(the sensing spec, the filter spec) of :mod:`uavland.loop` (ValueError naming the
        field for what only they check)."""
        from uavland.loop.estimation import FilterSpec
        from uavland.loop.sensing import FixSource, LinkSource, OwnState, SensingSpec

        def triple(v):
            return tuple(v) if isinstance(v, tuple) else v

        fix = None
        if self.fix is not None:
            data = self.fix.model_dump()
            data["noise"] = triple(data["noise"])
            data["max_range"] = float("inf") if data["max_range"] is None else data["max_range"]
            fix = FixSource(**data)
        link = None
        if self.link is not None:
            data = self.link.model_dump()
            for key in ("position_noise", "velocity_noise"):
                data[key] = triple(data[key])
            link = LinkSource(**data)
        own = OwnState(**{k: triple(v) for k, v in self.own.model_dump().items()})
        seed = disturbance_seed if self.seed is None else self.seed
        spec = SensingSpec(fix=fix, link=link, own=own, seed=seed)
        f = self.filter.model_dump()
        f["initial_std"] = tuple(f["initial_std"])
        f["reacquire_std"] = tuple(f["reacquire_std"])
        return spec, FilterSpec(**f)
