"""The session end to end on the simulated card: physics, replay, recording, faults, alarms."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from daq import FaultPlan
from recordings import RecorderError, Recording, RecordingWriter
from rig.analysis.comparison import Comparison
from rig.config.profiles import ramp_hold
from rig.replay.opening import open_replay
from rig.session import RunResult, Session
from rig.session.record import RecordStage, recorded_run_up
from sim import simulate
from tests.rig.session_helpers import config_with, sim_session


def _record(session: Session) -> RecordStage:
    assert session.record is not None
    return session.record


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Session, RunResult, Path]:
    """The main job: the bundled rig, its washing spin-up to 600 rpm, 20 s, recorded."""
    out = tmp_path_factory.mktemp("run") / "run.h5"
    session, _, _ = sim_session(config_with(), 20.0, out)
    result = session.run()
    return session, result, out


def test_default_run_records_every_sample(default_run: tuple[Session, RunResult, Path]) -> None:
    _session, result, out = default_run
    assert result.ok, result.error
    assert result.samples_per_channel == 200_000 == result.samples_expected
    assert result.samples_lost == 0 and result.gaps == ()
    assert result.recordings == (str(out),)
    with Recording.open(out) as rec:
        assert rec.complete
        assert rec.n_samples == 200_000
        assert rec.channel_names[:2] == ("lvdt_x", "lvdt_y")
        # The calibration in force is in the file.
        cal = rec.channels[4].calibration
        assert (cal.scale, cal.units, cal.sensor_model) == (50.0, "N", "MT 1260-50")
        sim = rec.read_sim(15.0, 15.5)
        assert {"model_lvdt_x", "model_damper_r1", "setpoint_rpm", "speed_rpm"} <= set(sim)
        assert np.all(np.isfinite(sim["model_lvdt_x"]))
        assert "[channels.lvdt_x]" in rec.metadata.config_text
        kinds = [e.kind for e in rec.events]
        assert kinds[0] == "start" and "calibration" in kinds and kinds[-1] == "end"
        # The default alarms stay quiet on a healthy rig: no warning during the spin-up (the
        # model-residual warning used to fire on every run while the tub broke free).
        assert "alarm" not in kinds


def test_model_residual_warns_in_steady_spin_only() -> None:
    def change(d: dict[str, Any]) -> None:  # the rig's unbalance twice the model's
        d["simulated"]["parameters"]["unbalance_radius_m"] = 0.5

    config = config_with(change)
    session, _, _ = sim_session(config, 7.0, None, profile=ramp_hold(400, ramp_s=3.0, hold_s=10))
    result = session.run()
    alarms = [e for e in result.events if e.kind == "alarm"]
    assert [e.message.split(":")[0] for e in alarms] == ["model residual"]
    # armed once the drive has held 400 rpm (from 3.0 s) for residual_settle_s (2 s)
    assert alarms[0].sample_index == pytest.approx(5.0 * config.sample_rate_hz, abs=1000)
    value = float(alarms[0].message.split("model_residual_pct = ")[1].split(",")[0])
    assert "warning" in alarms[0].message and value > 100.0  # healthy: ~4 %


def test_measured_follows_true_physics_and_model_the_nominal(
    default_run: tuple[Session, RunResult, Path],
) -> None:
    session, result, _ = default_run
    s = result.summary
    assert s is not None and s.steady
    assert s.speed_rpm == pytest.approx(600.0, abs=1.0)
    config = session.config
    true = simulate(config.simulated.true_parameters, 600.0, 12.0).steady
    nominal = simulate(config.model, 600.0, 12.0).steady
    assert s.amplitude_x_measured_mm == pytest.approx(true.amplitude_x_m * 1e3, rel=0.01)
    assert s.amplitude_y_measured_mm == pytest.approx(true.amplitude_y_m * 1e3, rel=0.01)
    assert s.amplitude_x_model_mm == pytest.approx(nominal.amplitude_x_m * 1e3, rel=0.01)
    assert s.amplitude_y_model_mm == pytest.approx(nominal.amplitude_y_m * 1e3, rel=0.01)
    # The true rig's larger unbalance shows: the model under-predicts by a few per cent.
    assert -6.0 < s.error_x_pct < -1.0 and -6.0 < s.error_y_pct < -1.0
    # Energy per revolution: true dampers are 10 % stronger.
    assert s.energy_per_rev_measured_j == pytest.approx(true.dissipation_power_w / 10.0, rel=0.03)
    assert s.energy_per_rev_model_j == pytest.approx(nominal.dissipation_power_w / 10.0, rel=0.03)
    # Phase alignment settled: the orbits coincide in phase.
    assert abs(s.orbit_phase_deg) < 2.0
    assert s.orbit_error_pct < 10.0
    assert 150.0 < s.phase_lag_x_model_deg < 200.0  # above resonance: nearly in anti-phase
    damper = next(f for f in s.forces if f.channel == "damper_r1")
    assert damper.error_pct == pytest.approx(-9.6, abs=2.0)


def test_speed_from_the_orbit_once_the_tub_moves(
    default_run: tuple[Session, RunResult, Path],
) -> None:
    _, result, _ = default_run
    # Stuck at 90 rpm (friction holds the tub): the commanded speed; orbiting: the LVDTs.
    assert result.speed_sources == ("orbit", "setpoint")


def test_replay_reproduces_the_live_figures(default_run: tuple[Session, RunResult, Path]) -> None:
    _, live, out = default_run
    plan = open_replay(out)
    try:
        assert plan.config_from_recording and plan.calibration_from_recording
        replayed = plan.session.run()
    finally:
        plan.recording.close()
    assert replayed.ok
    assert replayed.samples_per_channel == live.samples_per_channel
    assert replayed.summary == live.summary
    assert replayed.revolutions == live.revolutions
    assert replayed.holds == live.holds and replayed.run_up == live.run_up


def test_the_recording_keeps_the_run_up_curve_of_the_run(
    default_run: tuple[Session, RunResult, Path],
) -> None:
    _, live, out = default_run
    with Recording.open(out) as rec:
        kept = recorded_run_up(rec)
    assert kept is not None and len(kept) >= 5
    # What the recording gives back is the run's own curve, number for number.
    assert kept == live.run_up
    speeds = [p.speed_rpm for p in kept]
    assert speeds == sorted(speeds) and speeds[-1] > 500.0  # the spin-up to 600 rpm
    assert sum(p.revolutions for p in kept) <= live.revolutions


def test_snapshot_display_and_frames(default_run: tuple[Session, RunResult, Path]) -> None:
    session, _, _ = default_run
    snap = session.snapshot()
    assert snap.state == "finished" and snap.samples_acquired == 200_000
    assert snap.last_revolution is not None
    assert snap.running_summary is not None and snap.revolutions == len(
        session.comparison.revolutions
    )
    times, data = session.display.read()
    assert data.shape == (len(session.display.names), 100_000)
    assert times[-1] == pytest.approx(19.9999)
    # Nobody read the frames: the queue kept the newest, the session never waited.
    assert session.frames_skipped > 100
    assert session.frames.qsize() == session.config.session.display_queue_frames
    orbit = session.orbit()
    assert orbit is not None and orbit[0].shape == (2, 64)
    assert not [t for t in threading.enumerate() if t.name.startswith(("hwm-session", "recorder"))]


def _readable(path: Path) -> Recording:
    rec = Recording.open(path)
    assert rec.complete
    return rec


def _assert_safe(logged: Any, card: Any) -> None:
    assert logged.calls[-1][0] == "safe"
    assert card.outputs.enabled is False and card.outputs.setpoint_v == 0.0


def test_device_lost_mid_run_ends_safe_with_a_readable_recording(tmp_path: Path) -> None:
    out = tmp_path / "lost.h5"
    session, card, logged = sim_session(
        config_with(), 4.0, out, faults=FaultPlan(device_lost_after_samples=25_000)
    )
    result = session.run()
    assert result.state == "failed" and result.error and "device lost" in result.error
    assert result.samples_per_channel == 25_000
    assert "device lost" in result.interlock_reason
    _assert_safe(logged, card)
    with _readable(out) as rec:
        assert rec.n_samples == 25_000
        assert any(e.kind == "interlock" for e in rec.events)
        assert any(e.kind == "fault" and "device lost" in e.message for e in rec.events)


def test_overflow_ends_safe(tmp_path: Path) -> None:
    out = tmp_path / "overflow.h5"
    session, card, logged = sim_session(
        config_with(), 3.0, out, faults=FaultPlan(overflow_after_samples=12_000)
    )
    result = session.run()
    assert result.state == "failed" and "overflow" in (result.error or "")
    _assert_safe(logged, card)
    with _readable(out) as rec:
        assert rec.n_samples == 12_000
        assert any("overflow" in e.message for e in rec.events)


def test_stalled_card_ends_safe(tmp_path: Path) -> None:
    session, card, logged = sim_session(
        config_with(), 3.0, tmp_path / "stall.h5", faults=FaultPlan(stall_after_samples=5_000)
    )
    result = session.run()
    assert result.state == "failed" and "stalled" in (result.error or "")
    _assert_safe(logged, card)


class _FailingWriter(RecordingWriter):
    """A writer whose disk 'fills up' after some blocks: submit raises as a full queue does."""

    fail_after = 15

    def submit(self, block: Any, *, timeout_s: float = 0.0) -> None:
        if block.first_index >= self.fail_after * 1000:
            raise RecorderError("recorder queue full (test): the disk is not keeping up")
        super().submit(block, timeout_s=timeout_s)


def test_recorder_error_is_reported_recorded_and_safe(tmp_path: Path) -> None:
    out = tmp_path / "rec.h5"
    config = config_with()

    def factory(path: Path, first_index: int) -> RecordingWriter:
        infos = _record(session).infos
        from recordings import RecordingMetadata

        return _FailingWriter(
            path,
            infos,
            config.sample_rate_hz,
            RecordingMetadata(),
            sim_trace_names=_record(session).sim_names,
            first_index=first_index,
        )

    session, card, logged = sim_session(config, 3.0, out, writer_factory=factory)
    result = session.run()
    assert result.state == "failed" and "recorder error" in (result.error or "")
    # The refused block is a recorded loss, not a silent one.
    assert result.samples_lost == 500 and result.gaps == ((15_000, 500),)  # one 0.05 s block
    _assert_safe(logged, card)
    with _readable(out) as rec:
        assert rec.n_samples == 15_000
        assert any(e.kind == "fault" and "recorder" in e.message for e in rec.events)
        assert any(g.first_index == 15_000 for g in rec.gaps)


def test_an_exception_in_the_session_ends_safe(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    session, card, logged = sim_session(config_with(), 3.0, tmp_path / "exc.h5")
    calls = {"n": 0}
    original = Comparison.update

    def broken(self: Comparison, *args: Any, **kwargs: Any) -> Any:
        calls["n"] += 1
        if calls["n"] == 5:
            raise ZeroDivisionError("injected")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Comparison, "update", broken)
    result = session.run()
    assert result.state == "failed"
    assert "ZeroDivisionError: injected" in (result.error or "")
    _assert_safe(logged, card)
    with _readable(tmp_path / "exc.h5") as rec:
        assert any(e.kind == "fault" for e in rec.events)


def test_critical_alarm_trips_the_interlock_within_one_block(tmp_path: Path) -> None:
    def change(d: dict[str, Any]) -> None:
        d["alarms"] = [
            {
                "name": "tub x",
                "quantity": "lvdt_x",
                "warning": 1.5,
                "critical": 2.0,
                "hysteresis": 0.2,
            }
        ]

    config = config_with(change)
    out = tmp_path / "trip.h5"
    session, card, logged = sim_session(config, 8.0, out, profile=ramp_hold(500, hold_s=10))
    result = session.run()
    assert result.ok  # a trip is not a failure: the run goes on recording the spin-down
    trip_index = session.interlock.sample_index
    assert trip_index is not None and "CRITICAL" in result.interlock_reason
    with _readable(out) as rec:
        x_mm = rec.read_indices(0, rec.n_samples)[0].astype(np.float32) * 5.0
        first_over = int(np.flatnonzero(np.abs(x_mm) >= 2.0)[0])
        assert trip_index == first_over
        trips = [e for e in rec.events if e.kind == "interlock"]
        assert len(trips) == 1 and trips[0].sample_index == first_over
        warnings = [e for e in rec.events if e.kind == "alarm" and "warning" in e.message]
        assert warnings and warnings[0].sample_index < first_over
    safe = [c for c in logged.calls if c[0] == "safe"]
    # safe_state was applied while the card had produced the crossing sample's block, not later.
    block = config.acquisition().samples_per_block
    assert first_over < safe[0][2] <= first_over + block
    # No setpoint was written after the trip.
    assert not [c for c in logged.calls if c[0] == "setpoint" and c[2] > safe[0][2]]
    assert card.outputs.enabled is False


def test_event_mode_records_windows_around_events(tmp_path: Path) -> None:
    def change(d: dict[str, Any]) -> None:
        d["session"]["recording_mode"] = "events"
        d["session"]["pre_trigger_s"] = 0.5
        d["session"]["post_trigger_s"] = 0.5
        d["alarms"] = [{"name": "speed", "quantity": "speed_rpm", "warning": 250.0}]

    config = config_with(change)
    base = tmp_path / "ev.h5"
    session, _, _ = sim_session(config, 6.0, base, profile=ramp_hold(400, hold_s=3), mode="events")
    result = session.run()
    assert result.ok
    paths = [Path(p) for p in result.recordings]
    assert paths and paths[0].name == "ev-001.h5" and not base.exists()
    alarm = next(e for e in result.events if e.kind == "alarm")
    with _readable(paths[1]) as rec:  # the first window is the start event
        assert rec.first_sample_index <= alarm.sample_index - 5000
        assert rec.gaps == ()
        assert rec.n_samples < 30_000
        assert any(e.kind == "alarm" for e in rec.events)
    assert result.run_up  # the run has a curve, but a window is only a part of the run
    for path in paths:
        with _readable(path) as rec:
            assert rec.run_up is None


def test_stop_drains_and_ends_cleanly(tmp_path: Path) -> None:
    out = tmp_path / "stop.h5"
    session, card, logged = sim_session(config_with(), 10.0, out)
    original = card.read_block

    def read_and_stop(timeout_s: float = 1.0) -> Any:
        block = original(timeout_s)
        if block is not None and block.end_index >= 20_000:
            session.stop()
        return block

    card.read_block = read_and_stop
    result = session.run()
    assert result.ok and result.samples_per_channel == 20_000
    _assert_safe(logged, card)
    with _readable(out) as rec:
        assert rec.n_samples == 20_000


@pytest.mark.parametrize(
    ("speed_input", "tolerance"),
    [
        ({"kind": "tach", "name": "tach", "counter": "ctr0", "pulses_per_rev": 1.0}, 0.02),
        (
            {"kind": "monitor", "name": "speed", "physical_channel": "ai7", "volts_per_rpm": 0.01},
            0.01,
        ),
    ],
    ids=["tach", "monitor"],
)
def test_a_speed_sensor_is_used_when_configured(
    speed_input: dict[str, Any], tolerance: float
) -> None:
    config = config_with(lambda d: d.update(speed_input=speed_input))
    session, _, _ = sim_session(config, 6.0, None, profile=ramp_hold(300, hold_s=10))
    result = session.run()
    assert result.ok and result.speed_sources == (speed_input["kind"],)
    assert session.snapshot().speed_rpm == pytest.approx(300.0, rel=tolerance)


def test_display_ring_buffer_wraps_in_order() -> None:
    from rig.session import RingBuffer

    ring = RingBuffer(("a", "b"), 5, 10.0)
    ring.write(3, np.array([[0.0, 1, 2], [10, 11, 12]]))
    times, data = ring.read()
    assert times.tolist() == [0.0, 0.1, 0.2] and data[0].tolist() == [0, 1, 2]
    ring.write(7, np.array([[3.0, 4, 5, 6], [13, 14, 15, 16]]))
    times, data = ring.read()
    assert data[0].tolist() == [2, 3, 4, 5, 6] and data[1].tolist() == [12, 13, 14, 15, 16]
    assert times[-1] == pytest.approx(0.6)
    ring.write(20, np.arange(26.0).reshape(2, 13))
    assert ring.read()[1][0].tolist() == [8, 9, 10, 11, 12]


def _tripping(d: dict[str, Any]) -> None:
    d["alarms"] = [
        {"name": "tub x", "quantity": "lvdt_x", "warning": 1.5, "critical": 2.0, "hysteresis": 0.2}
    ]


def test_a_trip_is_in_the_result_and_the_end_event(tmp_path: Path) -> None:
    out = tmp_path / "trip.h5"
    session, _, _ = sim_session(config_with(_tripping), 6.0, out, profile=ramp_hold(500, hold_s=10))
    result = session.run()
    assert result.ok and result.interlock_tripped and result.stopped == ""
    first = result.trips[0]
    assert first.sample_index == session.interlock.sample_index
    assert first.time_s == first.sample_index / session.rate
    assert first.reason.startswith("tub x: CRITICAL")
    with Recording.open(out) as rec:
        end = rec.events[-1]
    assert end.kind == "end"
    assert end.message.startswith(f"run ended after an interlock trip at {first.time_s:.2f} s")


def test_a_fault_is_not_counted_as_an_alarm_trip(tmp_path: Path) -> None:
    session, _, _ = sim_session(
        config_with(), 3.0, tmp_path / "lost.h5", faults=FaultPlan(device_lost_after_samples=9_000)
    )
    result = session.run()
    assert result.state == "failed" and not result.interlock_tripped
    assert result.events[-1].kind == "fault"


def test_a_stop_says_who_stopped_the_run(tmp_path: Path) -> None:
    out = tmp_path / "stop.h5"
    session, _, _ = sim_session(config_with(), 3.0, out)
    session.stop()  # before the first block: a GUI's stop button
    session.start()
    session.wait()
    result = session.result
    assert result is not None and result.ok and result.stopped == "stopped by the operator"
    with Recording.open(out) as rec:
        assert rec.events[-1].message == "run stopped by the operator"


def _model_2r2l(data: dict[str, Any]) -> None:
    data["model"]["configuration"] = "2R2L"
    data["simulated"]["parameters"]["configuration"] = "2R2L"


def test_model_energy_covers_only_the_instrumented_dampers() -> None:
    config = config_with(_model_2r2l)
    assert config.uninstrumented_dampers == (3,)
    session, _, _ = sim_session(config, 14.0, None)
    summary = session.run().summary
    assert summary is not None
    # The simulated truth's dampers are 10 % stronger than the model's: over the same three
    # cells the model's E_d per revolution is a little below the measured one. Summing all four
    # modelled dampers instead would put it about a third above.
    ratio = summary.energy_per_rev_model_j / summary.energy_per_rev_measured_j
    assert 0.8 < ratio < 1.0
