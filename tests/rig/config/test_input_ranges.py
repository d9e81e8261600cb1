"""`hwm config check` holds every channel's input range against its sensor's output."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.cli.main import main
from rig.config import default_config_path, parse_config
from rig.config.input_ranges import range_findings

DEFAULT = default_config_path().read_text(encoding="utf-8")


def _with_lvdt_x(range_v: float, output: float | None) -> str:
    stated = "" if output is None else f"\nsensor_output_v = {output:g}"
    lines = DEFAULT.split("\n")
    start = lines.index("[channels.lvdt_x]")
    end = next(i for i in range(start + 1, len(lines)) if lines[i].startswith("["))
    body = [
        line
        for line in lines[start + 1 : end]
        if not line.startswith(("range_v", "sensor_output_v"))
    ]
    table = ["[channels.lvdt_x]", f"range_v = {range_v:g}{stated}", *body]
    return "\n".join([*lines[:start], *table, *lines[end:]])


def test_the_bundled_rig_reads_every_sensor_on_a_range_that_holds_it() -> None:
    assert range_findings(parse_config(DEFAULT)) == ([], [])


def test_a_10_v_conditioner_read_on_5_v_is_a_warning_that_says_the_fix() -> None:
    warnings, notes = range_findings(parse_config(_with_lvdt_x(5.0, 10.0)))
    assert warnings == [
        "channels.lvdt_x: its sensor outputs up to ±10 V but range_v = 5: readings beyond ±5 V "
        "would clip; set range_v = 10"
    ]
    assert notes == []
    # 6 V needs the next range up: ±10 V (the USB-6251 has no ±6 V range).
    (warning,) = range_findings(parse_config(_with_lvdt_x(5.0, 6.0)))[0]
    assert warning.endswith("set range_v = 10")
    # More than the card's widest range: no range holds it.
    (warning,) = range_findings(parse_config(_with_lvdt_x(10.0, 12.0)))[0]
    assert warning.endswith("no range of the card holds it")


def test_a_range_far_wider_than_the_sensor_is_a_note_and_an_exact_fit_is_fine() -> None:
    assert range_findings(parse_config(_with_lvdt_x(10.0, 1.0))) == (
        [],
        [
            "channels.lvdt_x: its sensor outputs up to ±1 V on range_v = 10: range_v = 1 would "
            "resolve it 10× finer"
        ],
    )
    assert range_findings(parse_config(_with_lvdt_x(10.0, 5.0))) == ([], [])  # 2×: fine
    assert range_findings(parse_config(_with_lvdt_x(1.0, 1.0))) == ([], [])


def test_a_channel_without_its_sensor_output_is_named_as_not_checked() -> None:
    warnings, notes = range_findings(parse_config(_with_lvdt_x(5.0, None)))
    assert warnings == [] and notes == [
        "no sensor_output_v for lvdt_x: their input ranges are not checked against their sensors"
    ]


def test_config_check_prints_the_warning_and_still_passes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = tmp_path / "rig.toml"
    rig.write_text(_with_lvdt_x(5.0, 10.0), encoding="utf-8")
    assert main(["config", "check", str(rig)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "OK" in lines[0]
    assert lines[1].startswith("warning: channels.lvdt_x: its sensor outputs up to ±10 V")


def test_a_sensor_output_that_is_not_a_voltage_is_refused() -> None:
    from rig.config import ConfigError

    with pytest.raises(ConfigError, match=r"channels\.lvdt_x\.sensor_output_v = -5"):
        parse_config(_with_lvdt_x(5.0, -5.0))
