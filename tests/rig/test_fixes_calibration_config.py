"""Rig file validation fixes: damper indices, block_size limits, `config check` wording."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.cli import main
from rig.config import ConfigError, default_config_path, parse_config

DEFAULT = default_config_path().read_text(encoding="utf-8")


def _edited(old: str, new: str) -> str:
    assert old in DEFAULT
    return DEFAULT.replace(old, new, 1)


def _model_2r2l() -> str:
    assert 'configuration = "1R2L"' in DEFAULT
    return DEFAULT.replace('configuration = "1R2L"', 'configuration = "2R2L"', 1)


def test_two_cells_on_one_damper_are_refused() -> None:
    text = _edited("damper = 1\n", "damper = 0\n")
    with pytest.raises(ConfigError) as caught:
        parse_config(text)
    message = str(caught.value)
    assert message.startswith("channels.damper_l1.damper = 0:")
    assert "damper_r1" in message and "0–2" in message


def test_damper_index_outside_the_configuration_names_the_allowed_ones() -> None:
    text = _edited("damper = 2\n", "damper = 3\n")
    with pytest.raises(ConfigError, match=r"^channels\.damper_l2\.damper = 3: .*1R2L.*0–2"):
        parse_config(text)


def test_uninstrumented_dampers_are_allowed_and_config_check_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = parse_config(_model_2r2l())
    assert config.instrumented_dampers == (0, 1, 2)
    assert config.uninstrumented_dampers == (3,)
    assert parse_config(DEFAULT).uninstrumented_dampers == ()
    rig = tmp_path / "rig.toml"
    rig.write_text(_model_2r2l(), encoding="utf-8")
    assert main(["config", "check", str(rig)]) == 0
    out = capsys.readouterr().out
    assert "OK" in out
    note = [line for line in out.splitlines() if line.startswith("note:")]
    assert len(note) == 1 and "3 (L)" in note[0] and "not instrumented" in note[0]


def test_config_check_of_the_default_has_no_note(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["config", "check", str(default_config_path())]) == 0
    out = capsys.readouterr().out
    assert "note:" not in out and "7 analog inputs at" in out


@pytest.mark.parametrize(
    ("block", "limit"),
    [("100000000", "10000"), ("10001", "10000")],
)
def test_block_size_has_an_upper_limit(block: str, limit: str) -> None:
    text = _edited("[device]\n", f"[device]\nblock_size = {block}\n")
    with pytest.raises(ConfigError) as caught:
        parse_config(text)
    message = str(caught.value)
    assert message.startswith(f"device.block_size = {block}: must be <= {limit}")


def test_block_size_at_most_one_second_of_samples() -> None:
    text = _edited("sample_rate_hz = 10000.0", "sample_rate_hz = 2000.0")
    text = text.replace("[device]\n", "[device]\nblock_size = 2001\n", 1)
    with pytest.raises(ConfigError, match=r"^device\.block_size = 2001: must be <= 2000"):
        parse_config(text)
    ok = parse_config(text.replace("block_size = 2001", "block_size = 2000"))
    assert ok.samples_per_block == 2000


def test_block_size_zero_is_refused_and_the_limit_itself_is_fine() -> None:
    with pytest.raises(ConfigError, match=r"^device\.block_size = 0: must be >= 1"):
        parse_config(_edited("[device]\n", "[device]\nblock_size = 0\n"))
    assert parse_config(_edited("[device]\n", "[device]\nblock_size = 10000\n")).block_size == 10000


def test_config_check_counts_the_speed_monitor(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = tmp_path / "rig.toml"
    text = DEFAULT + '\n[speed_input]\nkind = "monitor"\nphysical_channel = "ai7"\n'
    assert parse_config(DEFAULT).speed_input is None
    rig.write_text(text, encoding="utf-8")
    assert main(["config", "check", str(rig)]) == 0
    out = capsys.readouterr().out
    assert "7 analog inputs + speed monitor on ai7" in out


def test_config_show_keeps_the_profile_name() -> None:
    from rig.config import as_dict, load_config, to_toml

    config = load_config()
    shown = as_dict(config)
    assert shown["profile"] == {"kind": "washing"}
    again = parse_config(to_toml(shown))
    assert again.profile.name == config.profile.name == "washing spin-up to 600 rpm"
    assert again.profile == config.profile
    assert again.simulated == config.simulated


def test_a_rate_given_replaces_the_files_rate_before_the_cards_limits(tmp_path: Path) -> None:
    from rig.config import load_config

    rig = tmp_path / "fast.toml"
    rig.write_text(_edited("sample_rate_hz = 10000.0", "sample_rate_hz = 200000.0"), "utf-8")
    with pytest.raises(ConfigError, match="aggregate limit"):
        load_config(rig)
    assert load_config(rig, sample_rate_hz=10_000).sample_rate_hz == 10_000
    with pytest.raises(ConfigError, match="must be a positive number"):
        load_config(rig, sample_rate_hz=-1.0)
