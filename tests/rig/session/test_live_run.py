"""The window's runs, built Qt-free: the operator's choices, refused clearly when wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from recordings import Recording
from rig.session.live_run import LiveRequest, LiveRunError, build_session, tare_cells


def test_a_recorded_run_carries_the_operators_metadata(tmp_path: Path) -> None:
    out = tmp_path / "run.h5"
    session = build_session(
        LiveRequest(
            rpm=300.0,
            seconds=1.0,
            record=out,
            operator="A. Tester",
            notes="window run",
            test_properties={"load_kg": 2.5, "drum": "B"},
            fast=True,
            calibration_dir=str(tmp_path),
        )
    )
    result = session.run()
    assert result.ok
    with Recording.open(out) as rec:
        assert rec.n_samples == 10_000
        meta = rec.metadata
        assert meta.operator == "A. Tester"
        assert meta.notes == "window run"
        assert meta.simulated
        assert meta.test_properties["load_kg"] == 2.5
        assert meta.test_properties["drum"] == "B"
        assert meta.test_properties["profile"] == "ramp to 300 rpm and hold"


def test_a_constant_speed_ramps_at_the_drives_rate_and_holds() -> None:
    session = build_session(LiveRequest(rpm=600.0, seconds=0.1, fast=True))
    profile = session.profile
    assert profile is not None
    assert profile.rpm_at(2.0) == pytest.approx(300.0)  # 150 rpm/s, the rig file's drive
    assert profile.rpm_at(4.0) == 600.0
    assert profile.rpm_at(1e6) == 600.0  # held until the operator stops the run
    session.source.stop()


@pytest.mark.parametrize(
    ("request_", "message"),
    [
        (LiveRequest(rpm=100.0, profile_path="p.csv"), "a speed or a profile, not both"),
        (LiveRequest(rpm=-5.0), "must be a number >= 0"),
        (LiveRequest(rpm=9000.0), "from 0 to 5000"),
        (LiveRequest(seconds=-1.0), "must be > 0"),
        (LiveRequest(device="Dev9"), "NI-DAQmx driver"),
        (LiveRequest(config_path="/nonexistent/rig.toml"), "rig.toml"),
    ],
)
def test_bad_choices_are_refused_with_the_reason(request_: LiveRequest, message: str) -> None:
    with pytest.raises(LiveRunError, match=message):
        build_session(request_)


def test_an_existing_recording_is_never_overwritten(tmp_path: Path) -> None:
    out = tmp_path / "run.h5"
    out.write_bytes(b"")
    with pytest.raises(LiveRunError, match="never overwritten"):
        build_session(LiveRequest(record=out))


def test_a_tare_zeroes_the_load_cells_at_rest_and_is_kept_in_the_history(tmp_path: Path) -> None:
    entries = tare_cells("sim", seconds=0.5, calibration_dir=str(tmp_path), fast=True)
    names = {e.channel for e in entries}
    assert names == {"spring_right", "spring_left", "damper_r1", "damper_l1", "damper_l2"}
    assert all(e.method == "tare" and e.device == "sim" for e in entries)
    history = (tmp_path / "history.jsonl").read_text()
    assert history.count('"tare"') == 5
    # The springs carry the tub's preload at rest: their zero moves well off 0 V.
    by_name = {e.channel: e for e in entries}
    assert abs(by_name["spring_left"].offset_v) > 0.5
