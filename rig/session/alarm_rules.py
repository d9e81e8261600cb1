"""Alarms with warning and critical levels and hysteresis, and the interlock they trip.

A rule watches one quantity: a channel in its calibrated unit (mm, N) sample by sample, or a
derived value the session computes once per block (``rig.config.DERIVED_QUANTITIES``). A level is
entered as soon as the value reaches its threshold and left only once the value has gone
``hysteresis`` back past it, so a signal hovering at the threshold does not chatter. Reaching the
critical level trips the ``Interlock``: drive enable off, setpoint 0, an event recorded; it stays
tripped (latched) until the operator resets it.

Rules are evaluated per block, vectorised: each transition is found at its exact sample index,
so the trip happens while the block holding the crossing sample is processed, within one block.
"""

from __future__ import annotations

import contextlib
import enum
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from daq.source import RigOutputs
from rig.config import AlarmConfig

FloatArray = npt.NDArray[np.float64]


class Level(enum.IntEnum):
    NORMAL = 0
    WARNING = 1
    CRITICAL = 2


@dataclass(frozen=True, slots=True)
class AlarmTransition:
    """A rule changed level at ``sample_index`` (the first sample that made it change)."""

    alarm: str
    quantity: str
    previous: Level
    level: Level
    value: float
    sample_index: int

    @property
    def message(self) -> str:
        word = {Level.NORMAL: "cleared", Level.WARNING: "warning", Level.CRITICAL: "CRITICAL"}
        return (
            f"{self.alarm}: {word[self.level]} ({self.quantity} = {self.value:.4g}, was "
            f"{self.previous.name.lower()})"
        )


class AlarmRule:
    """One rule's state machine (see the module doc)."""

    def __init__(self, config: AlarmConfig) -> None:
        self.config = config
        self.level = Level.NORMAL
        self.last_value = float("nan")
        sign = 1.0 if config.direction == "above" else -1.0
        self._sign = sign
        # Thresholds on the sign-adjusted value, so "below" rules use the same comparisons.
        self._thresholds = {
            Level.WARNING: None if config.warning is None else sign * config.warning,
            Level.CRITICAL: None if config.critical is None else sign * config.critical,
        }

    def _prepared(self, values: FloatArray) -> FloatArray:
        v = np.abs(values) if self.config.absolute else np.asarray(values, dtype=np.float64)
        return v if self._sign == 1.0 else v * self._sign  # read only: no copy needed

    def _level_of(self, value: float, current: Level) -> Level:
        """The level for one value given the current level (hysteresis on the way down)."""
        new = Level.NORMAL
        for level in (Level.WARNING, Level.CRITICAL):
            threshold = self._thresholds[level]
            if threshold is None:
                continue
            if value >= threshold or (
                level <= current and value > threshold - self.config.hysteresis
            ):
                new = level
        return new

    def _quiet(self, v: FloatArray) -> bool:
        """Whether no sample of ``v`` (sign-adjusted) can change the level: every known value
        below each higher threshold and above the current level's hysteresis band, judged from
        the block's extremes (NaN left out) rather than sample by sample. Most blocks."""
        if not v.size:
            return True
        highest = lowest = None
        for level in (Level.WARNING, Level.CRITICAL):
            threshold = self._thresholds[level]
            if threshold is None:
                continue
            if level > self.level:
                highest = np.fmax.reduce(v) if highest is None else highest
                if not highest < threshold:  # NaN (every value unknown) is not judged here
                    return False
            elif level == self.level:
                lowest = np.fmin.reduce(v) if lowest is None else lowest
                if not lowest > threshold - self.config.hysteresis:
                    return False
        return True

    def update(self, values: FloatArray, first_index: int) -> list[AlarmTransition]:
        """Feed consecutive samples starting at ``first_index``; return the level changes."""
        v = self._prepared(values)
        if v.size:
            self.last_value = float(values[-1])
        if self._quiet(v):
            return []
        known = ~np.isnan(v)  # NaN (a lost or unknown value) never changes a level
        out: list[AlarmTransition] = []
        position = 0
        while position < v.size:
            rest = v[position:]
            change = np.zeros(rest.shape, dtype=bool)
            for level in (Level.WARNING, Level.CRITICAL):
                threshold = self._thresholds[level]
                if threshold is None:
                    continue
                if level > self.level:
                    change |= rest >= threshold
                elif level == self.level:
                    change |= rest <= threshold - self.config.hysteresis
            hits = np.flatnonzero(change & known[position:])
            if hits.size == 0:
                break
            at = position + int(hits[0])
            new = self._level_of(float(v[at]), self.level)
            if new != self.level:
                out.append(
                    AlarmTransition(
                        self.config.name,
                        self.config.quantity,
                        self.level,
                        new,
                        float(values[at]),
                        first_index + at,
                    )
                )
                self.level = new
            position = at + 1
        return out


class AlarmMonitor:
    """Every rule of a rig; ``evaluate`` feeds each rule its quantity for one block."""

    def __init__(self, configs: Sequence[AlarmConfig]) -> None:
        self.rules = tuple(AlarmRule(c) for c in configs)

    def evaluate(
        self, quantities: Mapping[str, FloatArray | float], first_index: int, end_index: int
    ) -> list[AlarmTransition]:
        """Per-sample quantities are arrays from ``first_index``; a per-block scalar is taken at
        the block's last sample (it is known once the block is). Missing quantities are skipped
        (e.g. a speed error without a speed sensor)."""
        out: list[AlarmTransition] = []
        for rule in self.rules:
            value = quantities.get(rule.config.quantity)
            if value is None:
                continue
            if isinstance(value, np.ndarray):
                out.extend(rule.update(value, first_index))
            else:
                out.extend(rule.update(np.array([float(value)]), end_index - 1))
        out.sort(key=lambda t: t.sample_index)
        return out

    def levels(self) -> dict[str, str]:
        return {r.config.name: r.level.name.lower() for r in self.rules}

    def worst(self) -> Level:
        return max((r.level for r in self.rules), default=Level.NORMAL)


class Interlock:
    """Puts the rig in its safe state (enable off, setpoint 0) and records why; latched.

    ``on_trip(sample_index, reason)`` records the event (the session writes it to the recording).
    Tripping never raises: it runs on every fault path, possibly with a dead card.
    """

    def __init__(
        self,
        outputs: RigOutputs | None,
        on_trip: Callable[[int, str], None] | None = None,
    ) -> None:
        self._outputs = outputs
        self._on_trip = on_trip
        self._lock = threading.Lock()
        self.tripped = False
        self.reason = ""
        self.sample_index: int | None = None

    def trip(self, sample_index: int, reason: str) -> bool:
        """Trip now; returns False if it was already tripped (the safe state is applied again,
        which is harmless, but the first reason is kept)."""
        with self._lock:
            first = not self.tripped
            if first:
                self.tripped = True
                self.reason = reason
                self.sample_index = sample_index
        if self._outputs is not None:
            with contextlib.suppress(Exception):  # safe_state must not raise; be sure anyway
                self._outputs.safe_state()
        if first and self._on_trip is not None:
            self._on_trip(sample_index, reason)
        return first

    def reset(self) -> None:
        """The operator clears a trip; the outputs stay safe until commanded again."""
        with self._lock:
            self.tripped = False
            self.reason = ""
            self.sample_index = None
