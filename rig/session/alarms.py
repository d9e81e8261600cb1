"""Stage 4, alarms: every rule (rig/session/alarm_rules.py) fed its quantity from the block context,
where the stages before put it (the channels, the displacement and the damper force by calibrate,
the speed and its error by speed, the model's residual by model). A transition is an event; a
critical level asks for a trip. A reset does not outlast a critical alarm: while a rule is still
at its critical level (it leaves it only ``hysteresis`` back), the interlock trips again.

A trip acts within the block that crossed: the runner trips the interlock (safe state) as soon
as this stage returns, before the block is recorded or compared.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from rig.config import AlarmConfig
from rig.session.alarm_rules import AlarmMonitor, Level
from rig.session.context import BlockContext, Quantity, Report, SessionEvent, Trip


@dataclass(frozen=True, slots=True)
class AlarmCount:
    """One alarm over a run: how often it rose (to warning or critical), the worst level."""

    name: str
    raised: int
    worst: str  # "warning" or "critical"


class AlarmStage:
    name = "alarms"
    trace_names: tuple[str, ...] = ()

    def __init__(self, rules: Sequence[AlarmConfig], tripped: Callable[[], bool]) -> None:
        self.monitor = AlarmMonitor(rules)
        self._tripped = tripped  # the interlock's state (a reset re-arms the trip)
        self.transitions = 0
        # Per rule: how often it rose to a warning or critical level, and the worst it reached.
        self._raised = {rule.config.name: 0 for rule in self.monitor.rules}
        self._worst = {rule.config.name: Level.NORMAL for rule in self.monitor.rules}

    def summary(self) -> tuple[AlarmCount, ...]:
        """Every rule that left its normal level: how often it rose, the worst level reached."""
        return tuple(
            AlarmCount(name, self._raised[name], self._worst[name].name.lower())
            for name in self._raised
            if self._raised[name]
        )

    def process(self, block: BlockContext) -> Sequence[Report]:
        if not self.monitor.rules:
            return ()
        wanted = {rule.config.quantity for rule in self.monitor.rules}
        quantities: dict[str, Quantity] = {}
        for name in wanted:
            source = block.quantities.get(name)
            if source is not None:
                quantities[name] = source() if callable(source) else source
        reports: list[Report] = []
        for t in self.monitor.evaluate(quantities, block.first_index, block.end_index):
            self.transitions += 1
            if t.level > t.previous:
                self._raised[t.alarm] += 1
                self._worst[t.alarm] = max(self._worst[t.alarm], t.level)
            reports.append(SessionEvent(t.sample_index, "alarm", t.message))
            if t.level == Level.CRITICAL:
                reports.append(Trip(t.sample_index, t.message))
        critical_trip = any(isinstance(r, Trip) for r in reports)
        if not critical_trip and not self._tripped() and self.monitor.worst() == Level.CRITICAL:
            names = [r.config.name for r in self.monitor.rules if r.level == Level.CRITICAL]
            reports.append(Trip(block.end_index - 1, f"{', '.join(names)}: still CRITICAL"))
        return reports
