"""`config show`: a valid rig file that resolves the same, numbers as written, comments kept."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import pytest

from rig.cli.main import main
from rig.config import as_dict, default_config_path, load_config, parse_config, to_toml
from rig.config.writer import _rounded


def _close(a: Any, b: Any) -> bool:
    """Equal, floats to 12 significant digits (what `config show` prints)."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(
            _close(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float):
        return math.isclose(a, b, rel_tol=1e-11)
    return bool(a == b)


def test_show_output_is_a_valid_rig_file_that_resolves_the_same() -> None:
    config = load_config()
    again = parse_config(to_toml(as_dict(config), comments_from=config.text))
    for name in ("channels", "model", "simulated", "session", "alarms", "speed_setpoint"):
        assert _close(getattr(again, name), getattr(config, name)), name
    assert again.profile == config.profile
    assert again.profile.name == "washing spin-up to 600 rpm"
    assert as_dict(config)["profile"] == {"kind": "washing"}


def test_numbers_are_printed_as_a_person_writes_them() -> None:
    config = load_config()
    assert config.simulated.true_parameters.damper_law.c0 == -14.305 * 1.1  # -15.735500000000002
    shown = to_toml(as_dict(config))
    assert "c0 = -15.7355\n" in shown and "000000" not in shown
    assert "unbalance_radius_m = 0.26\n" in shown
    assert _rounded({"a": [0.1 + 0.2, 1e-3, 1e20, 3]}) == {"a": [0.3, 0.001, 1e20, 3]}


def test_the_bundled_files_comments_are_kept(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "show"]) == 0
    shown = capsys.readouterr().out
    lines = shown.splitlines()
    assert lines[0] == f"# resolved from {default_config_path()}"
    assert "# hwm-rig: the paper's rig" in lines[1]
    scale = next(line for line in lines if line.startswith("scale = 5.0"))
    assert scale.endswith("# mm/V: RDP DCT 1000A, ±25 mm stroke on ±5 V")
    assert scale.index("#") == 29  # the column the file put it in
    model = lines.index("[model]")
    assert lines[model - 1] == "# The live model: the nominal rig (paper values, SI units)."
    calibration = lines.index("[calibration]")
    assert lines[calibration + 2].startswith('# directory = "/path/to/calibration"')
    assert tomllib.loads(shown)  # still TOML


def test_a_users_comments_follow_their_keys(tmp_path: Path) -> None:
    text = default_config_path().read_text(encoding="utf-8")
    text = text.replace("[drive]\n", "# the new drive, fitted in May\n[drive]\n", 1)
    text = text.replace("brake_rpm_per_s = 300.0", "brake_rpm_per_s = 250.0 # measured", 1)
    rig = tmp_path / "rig.toml"
    rig.write_text(text, encoding="utf-8")
    config = load_config(rig)
    shown = to_toml(as_dict(config), comments_from=config.text).splitlines()
    drive = shown.index("[drive]")
    assert shown[drive - 1] == "# the new drive, fitted in May"
    assert "brake_rpm_per_s = 250.0 # measured" in shown
    assert "# measured" not in to_toml(as_dict(config))  # no source, no comments


def test_comment_marks_inside_strings_are_not_comments(tmp_path: Path) -> None:
    text = default_config_path().read_text(encoding="utf-8")
    text = text.replace('sensor_model = "MT 1260-50"', 'sensor_model = "MT #1260" # cell 1', 1)
    config = parse_config(text)
    shown = to_toml(as_dict(config), comments_from=text)
    assert 'sensor_model = "MT #1260" # cell 1' in shown
    assert parse_config(shown).channel("damper_r1").sensor_model == "MT #1260"


def test_a_key_left_to_its_default_is_shown_once_with_the_default_explained(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    text = default_config_path().read_text(encoding="utf-8")
    explained = next(line for line in text.splitlines() if line.startswith("# block_size ="))
    column = explained.index("#", 1)
    text = text.replace("sample_rate_hz = 10000.0", "sample_rate_hz = 20000.0", 1)
    rig = tmp_path / "rig.toml"
    rig.write_text(text, encoding="utf-8")
    assert main(["config", "show", str(rig)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert not any(line.lstrip().startswith("# block_size") for line in lines)
    (shown,) = (line for line in lines if line.startswith("block_size"))
    assert shown.startswith("block_size = 1000 ") and shown.index("#") == column
    assert shown[column:] == explained[column:]
    after = lines[lines.index(shown) + 1]
    assert after.index("#") == column and "≤ 200 ms" in after  # its continuation follows it
    assert parse_config("\n".join(lines)).block_size == 1000
