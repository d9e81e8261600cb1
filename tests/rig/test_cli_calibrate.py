"""`hwm calibrate` headless, and the calibration a run uses goes into its recording; a tare on
one card leaves another's calibration alone, two-point refuses a reading outside the channel's
range, the tare window is capped, the wording."""

from __future__ import annotations

from pathlib import Path

import pytest

from recordings import Recording
from rig.cli import main
from tests.cli_support import cli_json, run_cli


def test_cli_tare_on_sim_does_not_change_the_real_cards_calibration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    code, out, err = run_cli(
        capsys, "calibrate", "tare", "--fast", "--seconds", "0.2", "--channels", "damper_r1", *cal
    )
    assert code == 0, err
    assert "tared 1 channel on sim;" in out  # not "1 channels"
    history = cli_json(capsys, "calibrate", "history", "--json", *cal)
    assert [e["device"] for e in history] == ["sim"]
    code, text, _ = run_cli(capsys, "calibrate", "history", *cal)
    assert "on sim" in text
    real = cli_json(capsys, "calibrate", "show", "--device", "Dev1", "--json", *cal)
    damper = next(e for e in real if e["channel"] == "damper_r1")
    assert damper["method"] == "datasheet" and damper["offset_v"] == 0.0
    sim = cli_json(capsys, "calibrate", "show", "--device", "sim", "--json", *cal)
    assert next(e for e in sim if e["channel"] == "damper_r1")["method"] == "tare"
    assert cli_json(capsys, "calibrate", "history", "--device", "Dev1", "--json", *cal) == []
    code, shown, _ = run_cli(capsys, "calibrate", "show", "--device", "sim", *cal)
    assert code == 0 and "on sim" in shown and "any card" in shown


def test_two_point_refuses_a_reading_outside_the_channels_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    code, out, err = run_cli(
        capsys,
        "calibrate",
        "two-point",
        "--channel",
        "damper_l1",
        "--point",
        "0:0",
        "--point",
        "100:20",
        *cal,
    )
    assert code == 2 and out == ""
    assert "damper_l1" in err and "20 V" in err and "±5 V" in err
    assert not (tmp_path / "cal" / "history.jsonl").exists()
    history = [
        "calibrate", "two-point", "--channel", "damper_l1", "--point", "0:0", "--point", "100:2",
    ]  # fmt: skip
    code, out, err = run_cli(capsys, *history, "--device", "Dev1", *cal)
    assert code == 0, err
    assert cli_json(capsys, "calibrate", "history", "--json", *cal)[0]["device"] == "Dev1"


def test_tare_refuses_a_huge_window_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    for argv in (
        ["tare", "--fast", "--seconds", "1e6"],
        ["measure", "--fast", "--seconds", "61", "--channels", "damper_r1"],
    ):
        with pytest.raises(SystemExit) as exit_:
            main(["calibrate", *argv, *cal])
        out, err = capsys.readouterr()
        assert exit_.value.code == 2 and out == ""
        assert f"argument --seconds: {argv[3]}: must be <= 60 s (a tare or measurement" in err
    assert not (tmp_path / "cal").exists()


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
