"""What a run is given (rig/commands/run_support.py): the calibration made on its own card, and
a --rate that replaces the rig file's rate before the card's limits are checked."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from rig.calibration import Calibration, CalibrationHistory
from rig.commands.run_support import calibration_in_force, config_from_args
from rig.config import load_config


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
    default = Path(__file__).resolve().parents[2] / "rig" / "data" / "default_rig.toml"
    rig.write_text(
        default.read_text(encoding="utf-8").replace(
            "sample_rate_hz = 10000.0", "sample_rate_hz = 500000.0"
        ),
        encoding="utf-8",
    )
    config = config_from_args(argparse.Namespace(config=rig, rate=10000.0))
    assert config.sample_rate_hz == 10000.0
