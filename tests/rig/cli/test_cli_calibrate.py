"""`hwm calibrate` headless, and the calibration a run uses goes into its recording with its
method and date; a tare sets each cell to read what it carries at rest; a tare on one card leaves
another's calibration alone, two-point refuses a reading outside the channel's range, the tare
window is capped, the wording."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest

from recordings import Recording
from rig.cli.main import main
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
        assert by_name["damper_r1"].method == "datasheet"
        # tared to read its static load at rest: the zero is the cell's own, the preload kept
        assert by_name["spring_left"].method == "tare"
        assert 0.001 < abs(by_name["spring_left"].offset) < 0.05


# The paper's rig: the pair of springs carries the 32.5 kg tub, each 10° from vertical.
SPRING_LOAD_N = 32.5 * 9.80665 / (2 * np.cos(np.radians(10.0)))  # 161.82 N


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    code, out, err = run_cli(capsys, *argv)
    assert code == 0, err
    return out


def _at_rest(capsys: pytest.CaptureFixture[str], cal: list[str]) -> dict[str, float]:
    """Each cell's reading at rest, in N, through the calibration in force (a fresh read)."""
    shown: list[dict[str, Any]] = json.loads(_run(capsys, "calibrate", "show", "--json", *cal))
    by_name = {e["channel"]: e for e in shown}
    names = "spring_right,spring_left,damper_r1"
    measured = json.loads(
        _run(capsys, "calibrate", "measure", "--fast", "--channels", names, "--json", *cal)
    )
    return {
        name: (figures["mean_v"] - by_name[name]["offset_v"]) * by_name[name]["scale"]
        for name, figures in measured.items()
    }


def test_a_tare_leaves_the_spring_cells_reading_the_tubs_weight(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    out = _run(capsys, "calibrate", "tare", "--fast", "--seconds", "0.5", *cal)
    lines = out.splitlines()
    assert lines[0].startswith("tared 5 channels on sim")
    spring = next(
        line for line in lines if line.lstrip().startswith("spring_right") and "reads" in line
    )
    assert spring.split("reads ", 1)[1] == (
        "161.8 N at rest: the model's static spring load M·g / (2 cos θs) = 32.5 kg × "
        "9.80665 m/s² / (2 cos 10°) (--rest-load spring_right=LOAD for another)"
    )
    assert any(line.split() == ["damper_r1", "reads", "0", "N", "at", "rest"] for line in lines)
    readings = _at_rest(capsys, cal)
    assert readings["spring_right"] == pytest.approx(SPRING_LOAD_N, abs=0.5)
    assert readings["spring_left"] == pytest.approx(SPRING_LOAD_N, abs=0.5)
    assert readings["damper_r1"] == pytest.approx(0.0, abs=0.5)


def test_a_rest_load_given_replaces_the_models(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    out = _run(
        capsys,
        "calibrate",
        "tare",
        "--fast",
        "--seconds",
        "0.5",
        "--rest-load",
        "spring_right=150",
        *cal,
    )
    assert "spring_right   reads 150 N at rest (--rest-load)" in out
    assert _at_rest(capsys, cal)["spring_right"] == pytest.approx(150.0, abs=0.5)
    with pytest.raises(SystemExit):
        main(["calibrate", "tare", "--rest-load", "spring_right", *cal])
    assert "expected NAME=LOAD, e.g. spring_right=162" in capsys.readouterr().err


def test_a_recording_keeps_each_channels_method_and_date(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    _run(capsys, "calibrate", "tare", "--fast", "--seconds", "0.2", "--channels", "damper_r1", *cal)
    out = tmp_path / "run.h5"
    assert (
        main(
            [
                "acquire",
                "--device",
                "sim",
                "--fast",
                "--rpm",
                "0",
                "--seconds",
                "0.5",
                "--out",
                str(out),
                *cal,
            ]
        )
        == 0
    )
    capsys.readouterr()
    with h5py.File(out, "r") as f:
        tared = dict(f["channels/damper_r1"].attrs)
        sheet = dict(f["channels/lvdt_x"].attrs)
    assert tared["calibration_method"] == "tare" and tared["calibration_date"].startswith("20")
    assert sheet["calibration_method"] == "datasheet" and sheet["calibration_date"] == ""
