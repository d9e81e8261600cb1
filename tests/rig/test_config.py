"""The rig file: the bundled default, the round trip through `config show`, and the messages."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.config import (
    ConfigError,
    as_dict,
    default_config_path,
    load_config,
    parse_config,
    to_toml,
)

DEFAULT = default_config_path().read_text(encoding="utf-8")


def test_bundled_default_is_the_papers_rig() -> None:
    config = load_config()
    assert config.sample_rate_hz == 10_000
    assert config.channel_names == (
        "lvdt_x",
        "lvdt_y",
        "spring_right",
        "spring_left",
        "damper_r1",
        "damper_l1",
        "damper_l2",
    )
    assert [c.physical_channel for c in config.channels] == [f"ai{i}" for i in range(7)]
    assert all(c.terminal == "differential" for c in config.channels)
    assert config.model.configuration == "1R2L" and config.model.theta_d_deg == 33.0
    assert config.speed_setpoint is not None and config.speed_setpoint.physical_channel == "ao0"
    assert config.drive_enable is not None and config.speed_input is None
    assert config.profile.max_rpm == 600 and config.profile.duration_s == 20
    true = config.simulated.true_parameters
    assert true.unbalance_radius_m == pytest.approx(config.model.unbalance_radius_m * 1.04)
    assert true.damper_law.c2 == pytest.approx(config.model.damper_law.c2 * 1.1)
    acq = config.acquisition("sim", 1000)
    assert acq.samples_per_channel == 1000 and acq.samples_per_block == 500  # 20 reads a second


def test_show_output_is_a_valid_rig_file_that_resolves_the_same() -> None:
    config = load_config()
    again = parse_config(to_toml(as_dict(config)))
    for name in ("channels", "model", "simulated", "session", "alarms", "speed_setpoint"):
        assert getattr(again, name) == getattr(config, name)
    assert again.profile.times_s == config.profile.times_s


def _broken(old: str, new: str) -> str:
    assert old in DEFAULT
    return DEFAULT.replace(old, new, 1)


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("range_v = 5.0", "range_v = 3.0", "channels.lvdt_x.range_v = 3: must be one of"),
        (
            'physical_channel = "ai1"',
            'physical_channel = "ai0"',
            "channels.lvdt_y.physical_channel",
        ),
        ('physical_channel = "ai1"', 'physical_channel = "ai99"', "must be an analog input"),
        ("rnage", "rnage", ""),  # placeholder replaced below
        ('sensor = "lvdt"', 'sensor = "laser"', "channels.lvdt_x.sensor = 'laser': must be one of"),
        ("scale = 5.0 ", 'scale = "five" ', "channels.lvdt_x.scale = 'five': must be a number"),
        ("sample_rate_hz = 10000.0", "sample_rate_hz = -5.0", "device.sample_rate_hz = -5.0"),
        ("damper = 2\n", "damper = 3\n", "channels.damper_l2.damper = 3: the model's 1R2L"),
        ('configuration = "1R2L"', 'configuration = "1X2L"', "model.configuration"),
        ("theta_d_deg = 33.0", "theta_d_deg = 95.0", "θD"),
        ('quantity = "lvdt_x"', 'quantity = "lvdt_z"', "alarms[0].quantity = 'lvdt_z'"),
        ("critical = 22.0", "critical = 10.0", "alarms[0].critical = 10: must be above"),
        ('recording_mode = "all"', 'recording_mode = "some"', "session.recording_mode"),
        ('line = "port0/line0"', 'line = "port9/line0"', "drive_enable.line = 'port9/line0'"),
        ('kind = "washing"', 'kind = "spin"', "profile.kind = 'spin'"),
    ],
)
def test_bad_values_are_named_with_their_key_path(old: str, new: str, expected: str) -> None:
    if old == "rnage":
        text = _broken("range_v = 5.0", "rnage_v = 5.0")
        expected = "channels.lvdt_x.rnage_v: unknown key"
    else:
        text = _broken(old, new)
    with pytest.raises(ConfigError) as info:
        parse_config(text)
    assert expected in str(info.value)


def test_rate_over_the_cards_aggregate_limit() -> None:
    with pytest.raises(ConfigError, match=r"7 channels = 1,400,000 S/s is over the USB-6251"):
        parse_config(_broken("sample_rate_hz = 10000.0", "sample_rate_hz = 200000.0"))
    with pytest.raises(ConfigError, match="aggregate limit"):
        load_config().with_rate(200_000).acquisition()


def test_not_toml_and_missing_or_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not valid TOML"):
        parse_config("[device\n")
    with pytest.raises(ConfigError, match="no such rig file"):
        load_config(tmp_path / "nope.toml")
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ConfigError, match="not a text file"):
        load_config(binary)
    with pytest.raises(ConfigError, match=r"device: missing table \[device\]"):
        parse_config("[channels]\n")
    # from a file, the message says which file first (`hwm acquire --config FILE`)
    bad = tmp_path / "bad.toml"
    bad.write_text("[device]\nsample_rate_hz = 1e4\n", encoding="utf-8")
    with pytest.raises(ConfigError) as error:
        load_config(bad)
    assert str(error.value) == f"{bad}: channels: missing table [channels]"


def test_profile_over_the_setpoint_span() -> None:
    text = _broken('kind = "washing"', 'kind = "ramp"\nrpm = 1200.0').replace(
        "max_volts = 10.0", "max_volts = 5.0"
    )
    with pytest.raises(ConfigError, match=r"1200 rpm needs 12 V, over speed_setpoint\.max_volts"):
        parse_config(text)


def test_calibration_directory_resolution(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("HWM_CALIBRATION_DIR", str(tmp_path / "env"))
    assert load_config().calibration_dir() == tmp_path / "env"
    text = _broken("tare_seconds = 2.0", f'tare_seconds = 2.0\ndirectory = "{tmp_path / "cfg"}"')
    assert parse_config(text).calibration_dir() == tmp_path / "cfg"
    monkeypatch.delenv("HWM_CALIBRATION_DIR")
    assert str(load_config().calibration_dir()).endswith(".local/share/hwm-rig/calibration")
