"""A rig that wears during a run: the simulated card's true parameters changing from a time on.

A real rig's dampers weaken and its springs settle; the simulated card reproduces that so that
drift detection can be tested. A ``WearChange`` multiplies one damper's law (its force at every
piston speed: C0, C1 and C2 together) or both springs' stiffness by ``factor`` from ``from_s``
on, reached at once or linearly over ``over_s``. The dampers that share an axis share a piston
velocity, so a worn damper among them carries its factor times the law, and its load cell reads
that (``sim.Damper.law_scale``); the group acts with the sum of its dampers' factors.

The parameters change at block boundaries, as the card produces its blocks (every 50 ms at the
bundled rate): a change at ``from_s`` acts from the first block that starts at or after it, and
a gradual one moves in steps of a block.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from sim import LiveModel, RigParameters

SPRINGS = "springs"


@dataclass(frozen=True, slots=True)
class WearChange:
    """``factor`` on damper ``damper`` (its index among the rig's dampers, right ones first) or,
    with ``damper=None``, on the springs' stiffness, from ``from_s``, fully after ``over_s``."""

    factor: float
    from_s: float
    over_s: float = 0.0
    damper: int | None = None
    name: str = ""

    def __post_init__(self) -> None:
        for what, value in (("factor", self.factor), ("from_s", self.from_s)):
            if not math.isfinite(value):
                raise ValueError(f"wear {self.name or ''} {what} = {value!r}: must be finite")
        if self.factor <= 0:
            raise ValueError(f"wear factor = {self.factor!r}: must be > 0")
        if self.from_s < 0 or not (math.isfinite(self.over_s) and self.over_s >= 0):
            raise ValueError("wear from_s and over_s: must be >= 0")

    def factor_at(self, time_s: float) -> float:
        """The factor in force at ``time_s``: 1 before ``from_s``, ``factor`` after the change."""
        if time_s < self.from_s:
            return 1.0
        if self.over_s <= 0 or time_s >= self.from_s + self.over_s:
            return self.factor
        done = (time_s - self.from_s) / self.over_s
        return 1.0 + (self.factor - 1.0) * done


@dataclass(frozen=True, slots=True)
class WearSchedule:
    """Every change of the run; empty: the rig stays as it is."""

    changes: tuple[WearChange, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.changes)

    def parameters_at(self, base: RigParameters, time_s: float) -> RigParameters:
        """``base`` worn as far as ``time_s`` (``base`` itself when nothing has changed yet)."""
        damper_factors = [1.0] * len(base.dampers)
        spring_factor = 1.0
        for change in self.changes:
            factor = change.factor_at(time_s)
            if change.damper is None:
                spring_factor *= factor
            elif change.damper < len(damper_factors):
                damper_factors[change.damper] *= factor
        if spring_factor == 1.0 and all(f == 1.0 for f in damper_factors):
            return base
        dampers = tuple(
            dataclasses.replace(d, law_scale=d.law_scale * f)
            for d, f in zip(base.dampers, damper_factors, strict=True)
        )
        return dataclasses.replace(
            base,
            spring_stiffness_n_m=base.spring_stiffness_n_m * spring_factor,
            dampers=dampers,
        )


class WornModel:
    """The virtual rig's model with its wear applied: before each stretch it advances, the
    parameters in force at the stretch's first time (unchanged ones are not rebuilt)."""

    def __init__(self, base: RigParameters, wear: WearSchedule) -> None:
        self.base = base
        self.wear = wear
        self.model = LiveModel(base)
        self._in_force = base

    def at(self, time_s: float) -> LiveModel:
        """The model, its parameters those of ``time_s``."""
        if self.wear:
            params = self.wear.parameters_at(self.base, time_s)
            if params != self._in_force:
                self.model.set_parameters(params)
                self._in_force = params
        return self.model


__all__ = ["SPRINGS", "WearChange", "WearSchedule", "WornModel"]
