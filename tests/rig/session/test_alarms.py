"""Alarm levels, hysteresis, exact sample indices, and the latched interlock."""

from __future__ import annotations

import numpy as np

from rig.config import AlarmConfig
from rig.session.alarm_rules import AlarmMonitor, AlarmRule, Interlock, Level


def _rule(**kw: object) -> AlarmRule:
    base: dict[str, object] = {
        "name": "a",
        "quantity": "q",
        "warning": 1.0,
        "critical": 2.0,
        "hysteresis": 0.2,
    }
    base.update(kw)
    return AlarmRule(AlarmConfig(**base))  # type: ignore[arg-type]


def test_levels_at_exact_indices_with_hysteresis() -> None:
    rule = _rule()
    values = np.array([0.0, 0.5, 1.0, 1.5, 2.1, 1.9, 1.85, 1.7, 0.9, 0.85, 0.7, 1.0])
    t = rule.update(values, 100)
    assert [(x.sample_index, x.level) for x in t] == [
        (102, Level.WARNING),
        (104, Level.CRITICAL),
        (107, Level.WARNING),  # 1.9 and 1.85 stay critical: within the 0.2 hysteresis
        (110, Level.NORMAL),
        (111, Level.WARNING),
    ]
    assert "CRITICAL" in t[1].message


def test_across_blocks_and_absolute_and_below() -> None:
    rule = _rule(warning=None, critical=3.0, hysteresis=0.0)
    assert rule.update(np.array([1.0, -2.0]), 0) == []
    (t,) = rule.update(np.array([-3.5, 3.2]), 2)  # |−3.5| ≥ 3
    assert t.sample_index == 2 and t.level == Level.CRITICAL and t.value == -3.5
    low = _rule(warning=100.0, critical=50.0, direction="below", absolute=False, hysteresis=5.0)
    t2 = low.update(np.array([120.0, 99.0, 102.0, 106.0, 40.0]), 0)
    assert [(x.sample_index, x.level) for x in t2] == [
        (1, Level.WARNING),
        (3, Level.NORMAL),
        (4, Level.CRITICAL),
    ]


def test_nan_never_changes_a_level() -> None:
    rule = _rule()
    assert rule.update(np.array([np.nan, np.nan]), 0) == []
    rule.update(np.array([1.5]), 2)
    assert rule.update(np.array([np.nan]), 3) == [] and rule.level == Level.WARNING


def test_monitor_scalars_at_the_blocks_last_sample() -> None:
    monitor = AlarmMonitor(
        [
            AlarmConfig("r", "model_residual_mm", 2.0, None),
            AlarmConfig("x", "lvdt_x", 1.0, 5.0),
        ]
    )
    t = monitor.evaluate({"model_residual_mm": 3.0, "lvdt_x": np.array([0.0, 6.0])}, 10, 12)
    assert [(x.alarm, x.sample_index, x.level) for x in t] == [
        ("r", 11, Level.WARNING),
        ("x", 11, Level.CRITICAL),
    ]
    assert monitor.levels() == {"r": "warning", "x": "critical"}
    assert monitor.worst() == Level.CRITICAL
    assert monitor.evaluate({}, 12, 14) == []  # a quantity not available is skipped


class _Outputs:
    def __init__(self) -> None:
        self.safe = 0

    def set_speed_setpoint_rpm(self, rpm: float) -> None:
        raise AssertionError("never commanded")

    def set_drive_enable(self, enabled: bool) -> None:
        raise AssertionError("never commanded")

    def safe_state(self) -> None:
        self.safe += 1
        raise RuntimeError("a dead card")  # the interlock must survive it

    def heartbeat(self) -> None:
        raise AssertionError("never driven")


def test_interlock_trips_once_and_latches() -> None:
    outputs = _Outputs()
    trips: list[tuple[int, str]] = []
    lock = Interlock(outputs, lambda i, r: trips.append((i, r)))
    assert lock.trip(5, "first") is True
    assert lock.trip(9, "second") is False
    assert outputs.safe == 2 and trips == [(5, "first")]
    assert lock.tripped and lock.reason == "first" and lock.sample_index == 5
    lock.reset()
    assert not lock.tripped


def _reference_levels(
    values: np.ndarray, warning: float | None, critical: float | None, hysteresis: float
) -> list[tuple[int, Level]]:
    """Sample by sample: a level is entered at its threshold and left only ``hysteresis``
    back from it; NaN changes nothing."""
    level, out = Level.NORMAL, []
    for i, value in enumerate(values):
        if np.isnan(value):
            continue
        new = Level.NORMAL
        for candidate, threshold in ((Level.WARNING, warning), (Level.CRITICAL, critical)):
            if threshold is None:
                continue
            held = candidate <= level and value > threshold - hysteresis
            if value >= threshold or held:
                new = candidate
        if new != level:
            out.append((i, new))
            level = new
    return out


def test_levels_over_blocks_of_any_size_equal_a_sample_by_sample_reference() -> None:
    """Random walks through the thresholds, in blocks of random sizes (most blocks change
    nothing, some change it several times), NaN here and there: the same transitions."""
    rng = np.random.default_rng(4)
    for trial in range(40):
        warning = None if trial % 5 == 0 else 1.0
        critical = None if trial % 7 == 3 else 2.0
        hysteresis = float(rng.choice([0.0, 0.1, 0.3]))
        rule = _rule(warning=warning, critical=critical, hysteresis=hysteresis, absolute=False)
        values = np.cumsum(rng.normal(0.0, 0.08, 3000)) % 3.0
        values[rng.random(values.size) < 0.01] = np.nan
        found: list[tuple[int, Level]] = []
        at = 0
        while at < values.size:
            size = int(rng.integers(1, 400))
            found += [(t.sample_index, t.level) for t in rule.update(values[at : at + size], at)]
            at += size
        assert found == _reference_levels(values, warning, critical, hysteresis)
