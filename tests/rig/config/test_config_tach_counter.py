"""The rig file's tach options for the counter: the PFI it is wired to and a digital filter."""

from __future__ import annotations

import pytest

from rig.config import ConfigError, as_dict, default_config_path, parse_config, to_toml

DEFAULT = default_config_path().read_text(encoding="utf-8")
TACH = "\n[speed_input]\nkind = 'tach'\ncounter = 'ctr0'\n"


def _message(text: str) -> str:
    with pytest.raises(ConfigError) as caught:
        parse_config(text)
    return str(caught.value)


def test_terminal_and_filter_reach_the_acquisition_and_survive_a_round_trip() -> None:
    config = parse_config(
        DEFAULT + TACH + "input_terminal = 'PFI3'\nfilter_min_pulse_s = 6.425e-6\n"
    )
    speed = config.acquisition().speed_input
    assert speed is not None
    assert speed.input_terminal == "PFI3" and speed.filter_min_pulse_s == 6.425e-6
    again = parse_config(to_toml(as_dict(config))).acquisition().speed_input
    assert again == speed


def test_without_them_the_counter_keeps_its_own_source_and_no_filter() -> None:
    config = parse_config(DEFAULT + TACH)
    speed = config.acquisition().speed_input
    assert speed is not None and speed.input_terminal is None and speed.filter_min_pulse_s is None
    assert "input_terminal" not in as_dict(config)["speed_input"]


def test_a_terminal_that_is_not_a_pfi_line_or_a_filter_too_long_is_refused() -> None:
    message = _message(DEFAULT + TACH + "input_terminal = 'PFI16'\n")
    assert message.startswith("speed_input.input_terminal = 'PFI16': must be one of")
    assert "PFI15" in message
    message = _message(DEFAULT + TACH + "filter_min_pulse_s = 0.01\n")
    assert message.startswith("speed_input.filter_min_pulse_s = 0.01")
    assert "2.56 ms" in message
