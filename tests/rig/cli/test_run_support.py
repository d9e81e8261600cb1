"""What a run is given and shows (rig/cli/commands/run_support.py): the calibration made on its own
card, a --rate that replaces the rig file's rate before the card's limits are checked, and its
progress from the moment it starts."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import pytest

from rig.calibration.history import Calibration, CalibrationHistory
from rig.cli.commands.run_support import calibration_in_force, config_from_args, watch
from rig.config import load_config
from tests.rig.session_helpers import config_with, sim_session


def test_a_run_on_a_card_ignores_tares_made_on_the_simulated_card(tmp_path: Path) -> None:
    config = load_config()
    base = Calibration.datasheet(config)
    history = CalibrationHistory(tmp_path)
    on_sim = dataclasses.replace(base.get("damper_r1"), offset_v=-0.5, method="tare", device="sim")
    history.append([on_sim])
    for device, expected in (("Dev1", base.get("damper_r1").offset_v), ("sim", -0.5)):
        args = argparse.Namespace(device=device, calibration_dir=tmp_path)
        assert calibration_in_force(config, args).get("damper_r1").offset_v == expected


def test_a_rate_option_replaces_the_files_rate_before_the_limits(tmp_path: Path) -> None:
    rig = tmp_path / "fast.toml"
    default = Path(__file__).resolve().parents[3] / "rig" / "data" / "default_rig.toml"
    rig.write_text(
        default.read_text(encoding="utf-8").replace(
            "sample_rate_hz = 10000.0", "sample_rate_hz = 500000.0"
        ),
        encoding="utf-8",
    )
    config = config_from_args(argparse.Namespace(config=rig, rate=10000.0))
    assert config.sample_rate_hz == 10000.0


def test_the_first_progress_line_comes_as_soon_as_the_run_starts(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # A poll far longer than the run: any line before the end can only be the one written at
    # once when the run starts.
    session, _, _ = sim_session(config_with(), 0.5, None)
    session.start()
    watch(session, label="acquire", quiet=False, poll_s=60.0)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2, lines
    assert lines[0].startswith("acquire ") and lines[1].startswith("acquire    0.5/0.5 s")
