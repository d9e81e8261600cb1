"""`hwm calibrate`: a tare on one card leaves another's calibration alone, two-point refuses a
reading outside the channel's range, the tare window is capped, the wording."""

from __future__ import annotations

from pathlib import Path

import pytest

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
