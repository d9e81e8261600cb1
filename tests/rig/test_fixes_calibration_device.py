"""Calibration history per card, two-point range checks, the tare window cap, wording."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rig.calibration import Calibration, CalibrationHistory, tare, two_point
from rig.cli import main
from rig.config import load_config


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> Any:
    code, out, err = _run(capsys, *argv)
    assert code == 0, err
    return json.loads(out)


def test_in_force_takes_only_the_devices_entries_and_cardless_ones(tmp_path: Path) -> None:
    config = load_config()
    base = Calibration.datasheet(config)
    history = CalibrationHistory(tmp_path / "cal")
    old = dataclasses.replace(base.get("spring_left"), offset_v=0.3, method="tare")  # no card
    on_real = dataclasses.replace(
        base.get("damper_r1"), offset_v=-0.01, method="tare", device="Dev1"
    )
    on_sim = dataclasses.replace(base.get("damper_r1"), offset_v=-0.5, method="tare", device="sim")
    history.append([old, on_real, on_sim])
    assert [e.device for e in history.entries()] == ["", "Dev1", "sim"]
    real = history.in_force(config, "Dev1")
    assert real.get("damper_r1").offset_v == -0.01  # the later sim tare is not the real zero
    assert real.get("spring_left").offset_v == 0.3  # an entry without a card counts everywhere
    sim = history.in_force(config, "sim")
    assert sim.get("damper_r1").offset_v == -0.5 and sim.get("spring_left").offset_v == 0.3
    assert history.in_force(config, "Dev2").get("damper_r1") == base.get("damper_r1")
    assert history.in_force(config).get("damper_r1").offset_v == -0.5  # no card: the latest


def test_an_older_history_line_without_a_device_is_read_and_counts_for_every_card(
    tmp_path: Path,
) -> None:
    config = load_config()
    history = CalibrationHistory(tmp_path)
    record = Calibration.datasheet(config).get("damper_l1").as_record()
    del record["device"]
    record.update(offset_v=0.02, method="tare")
    history.path.write_text(json.dumps(record) + "\n", encoding="utf-8")
    assert history.in_force(config, "Dev1").get("damper_l1").offset_v == 0.02


def test_tare_and_two_point_record_the_card() -> None:
    config = load_config()
    base = Calibration.datasheet(config)
    entries = tare(base, {"damper_r1": np.full(10, 0.01)}, device="Dev1")
    assert entries[0].device == "Dev1" and entries[0].as_record()["device"] == "Dev1"
    entry = two_point(base, "damper_l1", [(0.0, 0.0), (100.0, 2.0)], device="sim")
    assert entry.device == "sim"


def test_cli_tare_on_sim_does_not_change_the_real_cards_calibration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    code, out, err = _run(
        capsys, "calibrate", "tare", "--fast", "--seconds", "0.2", "--channels", "damper_r1", *cal
    )
    assert code == 0, err
    assert "tared 1 channel on sim;" in out  # not "1 channels"
    history = _json(capsys, "calibrate", "history", "--json", *cal)
    assert [e["device"] for e in history] == ["sim"]
    code, text, _ = _run(capsys, "calibrate", "history", *cal)
    assert "on sim" in text
    real = _json(capsys, "calibrate", "show", "--device", "Dev1", "--json", *cal)
    damper = next(e for e in real if e["channel"] == "damper_r1")
    assert damper["method"] == "datasheet" and damper["offset_v"] == 0.0
    sim = _json(capsys, "calibrate", "show", "--device", "sim", "--json", *cal)
    assert next(e for e in sim if e["channel"] == "damper_r1")["method"] == "tare"
    assert _json(capsys, "calibrate", "history", "--device", "Dev1", "--json", *cal) == []
    code, shown, _ = _run(capsys, "calibrate", "show", "--device", "sim", *cal)
    assert code == 0 and "on sim" in shown and "any card" in shown


def test_two_point_refuses_a_reading_outside_the_channels_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    code, out, err = _run(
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
    code, out, err = _run(capsys, *history, "--device", "Dev1", *cal)
    assert code == 0, err
    assert _json(capsys, "calibrate", "history", "--json", *cal)[0]["device"] == "Dev1"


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
