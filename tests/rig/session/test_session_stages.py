"""The stages one by one, on hand-made block contexts: each takes what it needs from the
context, adds its part, and reports by what it returns."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from daq import Block
from recordings import open_recording
from rig.analysis.run_up import RunUpPoint
from rig.analysis.speed.estimate import SpeedEstimate
from rig.calibration.history import Calibration
from rig.session.alarms import AlarmStage
from rig.session.calibrate import CalibrateStage
from rig.session.compare import CompareStage
from rig.session.context import BlockContext, SessionEvent, Trip
from rig.session.display import DisplayStage
from rig.session.model import ModelStage
from rig.session.record import RecordingPlan, RecordStage, channel_infos, recorded_run_up
from rig.session.rings import RingBuffer
from rig.session.speed import SpeedStage
from tests.rig.session_helpers import config_with, sim_session


def _context(config: Any, volts: np.ndarray, first: int = 0, rate: float = 10_000.0) -> Any:
    names = tuple(c.name for c in config.channels)
    block = Block(first, rate, names, volts)
    n = volts.shape[1]
    return BlockContext(block, 0.0, np.zeros(n), np.full(n, 300.0), has_prior=True)


def test_calibrate_rounds_to_what_is_recorded_and_scales_to_units() -> None:
    config = config_with()
    calibration = Calibration.datasheet(config)
    stage = CalibrateStage(config, calibration, tuple(c.name for c in config.channels))
    volts = np.full((len(config.channels), 4), 0.1 + 1e-9)  # not a float32 value
    ctx = _context(config, volts)
    assert stage.process(ctx) == ()
    assert ctx.volts.dtype == np.float64 and ctx.volts[0, 0] == np.float32(0.1 + 1e-9)
    lvdt = calibration.get(config.channels[0].name)
    expected = (np.float64(np.float32(0.1 + 1e-9)) - lvdt.offset_v) * lvdt.scale
    assert ctx.units[0, 0] == pytest.approx(expected)
    assert ctx.si[0, 0] == pytest.approx(expected * config.channels[0].si_per_unit)
    # A derived quantity is computed only when asked (a function), then is the hypot in mm.
    displacement = ctx.quantities["displacement_mm"]
    assert callable(displacement)
    x, y = ctx.si[0, 0], ctx.si[1, 0]
    assert displacement()[0] == pytest.approx(np.hypot(x, y) * 1e3)


def test_speed_without_lvdts_or_sensor_is_where_the_drive_takes_the_drum() -> None:
    config = config_with()
    stage = SpeedStage(config, 10_000.0, ("none",), drives=True)
    stage._orbit = None  # no LVDT pair: nothing to estimate from
    ctx = _context(config, np.zeros((len(config.channels), 5)))
    stage.process(ctx)
    assert ctx.speed is not None and ctx.speed.source == "setpoint"
    assert ctx.omega == pytest.approx(np.full(5, 300.0 * 2 * np.pi / 60))
    assert ctx.quantities["speed_rpm"] == pytest.approx(np.full(5, 300.0))


def _spinning(config: Any, n: int, first: int, rpm: float = 600.0) -> Any:
    """A block context after calibrate and speed: the tub at rest, the drum at ``rpm``."""
    ctx = _context(config, np.zeros((len(config.channels), n)), first)
    ctx.si = np.zeros((len(config.channels), n))
    ctx.units = ctx.si.copy()
    ctx.speed = SpeedEstimate(np.full(n, rpm * 2 * np.pi / 60), "setpoint", False)
    return ctx


def test_the_model_puts_its_rows_and_its_dissipated_energy_in_the_context() -> None:
    config = config_with()
    stage = ModelStage(config, 10_000.0)
    ctx = _spinning(config, 500, 0)
    assert stage.process(ctx) == ()
    assert ctx.trace is not None and ctx.trace.x_m.shape == (500,)
    assert set(ctx.model_rows) == {
        c.name for c in config.channels if c.sensor in ("lvdt", "spring_cell", "damper_cell")
    }
    # every damper is instrumented on the bundled rig: the compared E_d is the model's own
    assert ctx.model_energy_j.shape == (500,)
    assert ctx.model_energy_j == pytest.approx(ctx.trace.dissipated_energy_j)
    assert ctx.model_energy_j[-1] > 0.0


def test_the_comparison_takes_the_model_energy_from_the_context() -> None:
    """The model energy handed over in the context, 5 J per turn of the model's phase, is the
    model's energy per revolution in every revolution the stage closes."""
    config = config_with()
    model = ModelStage(config, 10_000.0)
    compare = CompareStage(config, 10_000.0, lambda: 0.0)
    for b in range(20):  # 1 s at 600 rpm: about 10 revolutions
        ctx = _spinning(config, 500, b * 500)
        model.process(ctx)
        assert ctx.trace is not None
        ctx.model_energy_j = 5.0 * ctx.trace.phase_rad / (2 * np.pi)
        assert compare.process(ctx) == ()
    revolutions = compare.comparison.revolutions
    assert len(revolutions) >= 5
    for rev in revolutions:
        assert rev.energy_per_rev_model_j == pytest.approx(5.0, rel=1e-3)


class _Names:
    """What ``channel_infos`` asks of a source: its channel names."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.channel_names = names


def test_the_record_stage_keeps_the_volts_its_declared_traces_and_the_run_up(
    tmp_path: Path,
) -> None:
    config = config_with()
    names = tuple(c.name for c in config.channels)
    infos = channel_infos(config, Calibration.datasheet(config), _Names(names), tach=False)
    stage = RecordStage(
        RecordingPlan(tmp_path / "r.h5"), config, infos, ("speed_rpm",), 10_000.0, paced=False
    )
    stage.open(datetime.now(UTC))
    rng = np.random.default_rng(0)
    volts = rng.uniform(-1.0, 1.0, (len(names), 3000))
    for first in (0, 1000, 2000):
        ctx = _context(config, volts[:, first : first + 1000], first)
        ctx.traces["speed_rpm"] = np.full(1000, 300.0 + first)
        ctx.traces["not_declared"] = np.ones(1000)  # a trace no stage declared is not kept
        assert stage.process(ctx) == ()
    point = RunUpPoint(300.0, 4, 1.0, 1.1, 2.0, 2.2, 3.0, 3.3)
    stage.store_run_up([point])
    assert stage.close() is None
    with open_recording(tmp_path / "r.h5") as rec:
        # the volts as float32, as the calibrate stage rounds them
        assert np.array_equal(rec.read_indices(0, 3000), volts.astype(np.float32))
        sim = rec.read_sim_indices(0, 3000)
        assert set(sim) == {"speed_rpm"}
        assert sim["speed_rpm"].tolist() == [300.0] * 1000 + [1300.0] * 1000 + [2300.0] * 1000
        assert recorded_run_up(rec) == (point,)


def test_alarms_report_the_crossing_and_a_trip_and_trip_again_while_critical() -> None:
    def change(d: dict[str, Any]) -> None:
        d["alarms"] = [{"name": "tub x", "quantity": "lvdt_x", "warning": 1.0, "critical": 2.0}]

    config = config_with(change)
    tripped = {"now": False}
    stage = AlarmStage(config.alarms, lambda: tripped["now"])
    ctx = _context(config, np.zeros((len(config.channels), 4)))
    ctx.quantities["lvdt_x"] = np.array([0.5, 1.5, 2.5, 2.4])
    reports = stage.process(ctx)
    kinds = [type(r).__name__ for r in reports]
    assert kinds == ["SessionEvent", "SessionEvent", "Trip"]
    trip = reports[2]
    assert isinstance(trip, Trip) and trip.sample_index == 2 and "CRITICAL" in trip.reason
    assert all(isinstance(r, SessionEvent) and r.kind == "alarm" for r in reports[:2])
    # Next block, still critical (hysteresis 0: 2.0 is still critical) and the interlock reset:
    later = _context(config, np.zeros((len(config.channels), 2)), first=4)
    later.quantities["lvdt_x"] = np.array([2.2, 2.3])
    again = stage.process(later)
    assert [type(r) for r in again] == [Trip] and "still CRITICAL" in again[0].reason
    tripped["now"] = True
    assert stage.process(later) == []  # tripped: no repeat


def test_display_at_full_rate_keeps_every_fourteenth_sample_on_the_sample_grid() -> None:
    config = config_with()
    rate = 142_857.0
    stage = DisplayStage(config, rate)
    assert stage.every == 14 and stage.ring.rate == pytest.approx(rate / 14)
    channels = len(config.channels)
    for first in (0, 7143, 14286):  # blocks not a multiple of the stride long
        volts = np.tile(np.arange(first, first + 7143, dtype=np.float64), (channels, 1))
        ctx = _context(config, volts, first, rate)
        ctx.units = volts  # the sample index as the value
        from rig.analysis.speed.estimate import SpeedEstimate

        ctx.speed = SpeedEstimate(np.zeros(7143), "setpoint", False)
        stage.process(ctx)
    times, rows = stage.ring.read()
    indices = rows[0]
    assert np.all(indices % 14 == 0) and np.all(np.diff(indices) == 14)
    assert times == pytest.approx(indices / rate)


def test_a_ring_read_that_overlaps_a_write_is_retried() -> None:
    ring = RingBuffer(("a",), 8, 10.0)
    ring.write(5, np.arange(5, dtype=np.float64)[None, :])
    original = ring._data

    class Interrupted:
        """The first copy overlaps a write (the version moves), the second does not."""

        calls = 0

        def __getitem__(self, index: Any) -> Any:
            Interrupted.calls += 1
            if Interrupted.calls == 1:
                ring._version += 2
            return original[index]

    ring._data = Interrupted()  # type: ignore[assignment]
    times, rows = ring.read()
    assert Interrupted.calls == 2
    assert rows[0].tolist() == [0, 1, 2, 3, 4] and times.tolist() == [0.0, 0.1, 0.2, 0.3, 0.4]
    ring._data = original
    ring.write(11, np.arange(5, 11, dtype=np.float64)[None, :])  # wraps
    times, rows = ring.read()
    assert rows[0].tolist() == [3, 4, 5, 6, 7, 8, 9, 10]


@pytest.mark.parametrize("recording", [True, False])
def test_the_session_runs_the_stages_in_the_stated_order(tmp_path: Path, recording: bool) -> None:
    """docs/session.md's order: an alarm's trip acts before the block is recorded or compared,
    and the display shows what was compared."""
    session, _, _ = sim_session(config_with(), 0.1, tmp_path / "r.h5" if recording else None)
    order = ["calibrate", "speed", "model", "alarms", "record", "compare", "display"]
    assert [s.name for s in session.stages] == [n for n in order if recording or n != "record"]
