"""`hwm acquire`, `hwm replay`, `hwm config`, `hwm calibrate` through the real CLI entry point."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from recordings import Recording
from tests.cli_support import cli_json, run_cli


def test_acquire_records_exactly_s_times_r_and_replay_repeats_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "a.h5"
    live = cli_json(
        capsys,
        "acquire",
        "--device",
        "sim",
        "--fast",
        "--rpm",
        "500",
        "--seconds",
        "9.5",
        "--rate",
        "4000",
        "--out",
        str(out),
        "--json",
    )
    assert live["samples_per_channel"] == 38_000 == live["samples_expected"]
    assert live["samples_lost"] == 0 and live["ok"] is True
    amplitudes = live["amplitudes"]
    assert set(amplitudes) == {"x", "y"}
    assert amplitudes["x"]["measured_mm"] > 3.0 and amplitudes["x"]["model_mm"] > 3.0
    with Recording.open(out) as rec:
        assert rec.n_samples == 38_000 and rec.sample_rate_hz == 4000
    replayed = cli_json(capsys, "replay", str(out), "--json")
    assert replayed["config_from_recording"] and replayed["calibration_from_recording"]
    assert replayed["amplitudes"] == amplitudes
    assert replayed["summary"] == live["summary"]
    code, text, _ = run_cli(capsys, "replay", str(out))
    assert code == 0 and "amplitude x (mm)" in text and "error %" in text


def test_acquire_text_progress_note_and_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run_cli(
        capsys,
        *("acquire", "--device", "sim", "--fast", "--rpm", "600", "--seconds", "5"),
        *("--out", str(tmp_path / "p.h5")),
    )
    assert code == 0
    lines = err.splitlines()
    # the drive cannot follow the short run's ramp: said once, in the result's header
    assert "600 rpm is reached at 4.0 s, not 2 s" in out
    assert "is reached at" not in err
    # progress on stderr, ending on the run's last sample with the last revolution's figures
    assert lines[-1].startswith("acquire    5.0/5.0 s") and "(meas/model)" in lines[-1]
    assert "samples per channel: 50000 of 50000, lost: 0" in out
    assert "amplitude x (mm)" in out and "error %" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["acquire", "--device", "sim", "--rate", "200000"], "aggregate limit"),
        (["acquire", "--device", "sim", "--config", "/nonexistent/rig.toml"], "no such rig file"),
        (["acquire", "--device", "Dev1", "--fast"], "NI-DAQmx"),
        (["acquire", "--device", "sim", "--profile", "/nonexistent.csv"], "no such profile file"),
        (["acquire", "--device", "sim", "--rpm", "5000"], "over the setpoint"),
        (["replay", "/nonexistent/run.h5"], "no such file"),
        (["config", "check", "/nonexistent/rig.toml"], "no such rig file"),
    ],
)
def test_bad_input_is_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == ""
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_broken_config_and_not_a_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = tmp_path / "rig.toml"
    code, shown, _ = run_cli(capsys, "config", "show")
    assert code == 0
    rig.write_text(shown.replace("range_v = 5.0", "range_v = 7.0", 1))
    code, _, err = run_cli(capsys, "acquire", "--device", "sim", "--config", str(rig))
    assert code == 2 and "channels.lvdt_x.range_v = 7" in err
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    code, _, err = run_cli(capsys, "replay", str(junk))
    assert code == 2 and "junk.h5" in err
    existing = tmp_path / "exists.h5"
    existing.write_text("")
    code, _, err = run_cli(capsys, "acquire", "--device", "sim", "--out", str(existing))
    assert code == 2 and "never overwritten" in err


def test_config_show_then_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, shown, _ = run_cli(capsys, "config", "show")
    assert code == 0 and "[channels.damper_l2]" in shown
    rig = tmp_path / "resolved.toml"
    rig.write_text(shown)
    code, out, _ = run_cli(capsys, "config", "check", str(rig))
    assert code == 0 and "OK" in out and "1R2L" in out
    data = cli_json(capsys, "config", "show", str(rig), "--json")
    assert data["channels"]["lvdt_x"]["physical_channel"] == "ai0"


def test_calibrate_headless_and_the_calibration_goes_into_the_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    code, out, err = run_cli(
        capsys, "calibrate", "tare", "--device", "sim", "--fast", "--seconds", "0.5", *cal
    )
    assert code == 0, err
    assert "tared 5 channels" in out
    entries = cli_json(capsys, "calibrate", "show", "--json", *cal)
    damper = next(e for e in entries if e["channel"] == "damper_r1")
    assert damper["method"] == "tare" and damper["offset_v"] == pytest.approx(-0.008, abs=5e-4)
    measured = cli_json(
        capsys,
        "calibrate",
        "measure",
        "--device",
        "sim",
        "--fast",
        "--seconds",
        "0.2",
        "--channels",
        "damper_l1",
        "--json",
        *cal,
    )
    assert measured["damper_l1"]["samples"] == 2000
    code, out, _ = run_cli(
        capsys,
        "calibrate",
        "two-point",
        "--channel",
        "damper_l1",
        "--point",
        "0:-0.008",
        "--point",
        "100:1.992",
        *cal,
    )
    assert code == 0 and "two-point" in out
    code, _, err = run_cli(
        capsys,
        "calibrate",
        "two-point",
        "--channel",
        "damper_l1",
        "--point",
        "5:0.1",
        "--point",
        "5:0.2",
        *cal,
    )
    assert code == 2 and "loads are equal" in err
    history = cli_json(capsys, "calibrate", "history", "--json", *cal)
    assert len(history) == 6
    code, out, _ = run_cli(capsys, "calibrate", "datasheet", "--channel", "damper_r1", *cal)
    assert code == 0 and "datasheet" in out

    out_file = tmp_path / "cal.h5"
    run = cli_json(
        capsys,
        "acquire",
        "--device",
        "sim",
        "--fast",
        "--seconds",
        "1",
        "--out",
        str(out_file),
        "--json",
        *cal,
    )
    assert run["samples_per_channel"] == 10_000
    with Recording.open(out_file) as rec:
        by_name = {c.name: c.calibration for c in rec.channels}
        assert by_name["damper_l1"].scale == pytest.approx(50.0)
        assert by_name["damper_l1"].offset == pytest.approx(-0.008)
        assert by_name["damper_r1"].offset == 0.0  # back to the datasheet
        assert by_name["spring_left"].offset > 1.0  # tared with the preload on it


def test_replay_a_tdms_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A TDMS file has no rig file, calibration or commanded speed: the bundled rig file's
    datasheet calibration gives the same volts → mm, and without the commanded speed the model
    only starts once the tub orbits, so it matches once both have settled at the hold."""
    from nptdms import ChannelObject, TdmsWriter

    out = tmp_path / "t.h5"
    cli_json(
        capsys,
        "acquire",
        "--device",
        "sim",
        "--fast",
        "--rpm",
        "500",
        "--seconds",
        "14",
        "--out",
        str(out),
        "--json",
    )
    tdms = tmp_path / "t.tdms"
    with Recording.open(out) as rec, TdmsWriter(tdms) as writer:
        data = rec.read_indices(0, rec.n_samples)
        writer.write_segment(
            [
                ChannelObject(
                    "rig",
                    name,
                    np.asarray(row, dtype=np.float64),
                    properties={"wf_increment": 1.0 / rec.sample_rate_hz},
                )
                for name, row in zip(rec.channel_names, data, strict=True)
            ]
        )
    from_h5 = cli_json(capsys, "replay", str(out), "--json")
    from_tdms = cli_json(capsys, "replay", str(tdms), "--json")
    assert from_tdms["config_from_recording"] is False
    assert from_tdms["samples_per_channel"] == 140_000
    for axis in ("x", "y"):
        assert from_tdms["amplitudes"][axis]["measured_mm"] == pytest.approx(
            from_h5["amplitudes"][axis]["measured_mm"], rel=1e-3
        )
        assert from_tdms["amplitudes"][axis]["model_mm"] == pytest.approx(
            from_h5["amplitudes"][axis]["model_mm"], rel=0.02
        )
