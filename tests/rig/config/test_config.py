"""The rig file: the bundled default, every rule's whole message, and the card's limits."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from daq import DriveRamp
from rig.cli.main import main
from rig.config import (
    ConfigError,
    default_calibration_dir,
    default_config_path,
    load_config,
    parse_config,
    simulated_rig,
)

DEFAULT = default_config_path().read_text(encoding="utf-8")


def _edited(old: str, new: str) -> str:
    assert old in DEFAULT
    return DEFAULT.replace(old, new, 1)


def _message(text: str) -> str:
    with pytest.raises(ConfigError) as caught:
        parse_config(text)
    return str(caught.value)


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


RANGES = "±{10, 5, 2, 1, 0.5, 0.2, 0.1} V"
LVDT_KEYS = (
    "axis, offset_v, physical_channel, range_v, scale, sensor, sensor_model, sensor_output_v, "
    "serial, terminal, units"
)


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (
            "range_v = 5.0",
            "range_v = 3.0",
            f"channels.lvdt_x.range_v = 3.0: must be one of the USB-6251's input ranges {RANGES}",
        ),
        (
            'physical_channel = "ai1"',
            'physical_channel = "ai0"',
            "channels.lvdt_y.physical_channel = 'ai0': already used by channel 'lvdt_x'",
        ),
        (
            'physical_channel = "ai1"',
            'physical_channel = "ai99"',
            "channels.lvdt_y.physical_channel = 'ai99': must be an analog input of the USB-6251, "
            "ai0–ai15",
        ),
        (
            "range_v = 5.0",
            "rnage_v = 5.0",
            "channels.lvdt_x.rnage_v: unknown key (did you mean 'range_v'?); [channels.lvdt_x] "
            f"(sensor = 'lvdt') takes {LVDT_KEYS}",
        ),
        (
            'sensor = "lvdt"\n',
            'sensor = "lvdt"\nspring = "left"\n',
            "channels.lvdt_x.spring: unknown key; [channels.lvdt_x] (sensor = 'lvdt') takes "
            f"{LVDT_KEYS} (sensor = 'spring_cell' takes spring)",
        ),
        (
            'sensor = "lvdt"',
            'sensor = "laser"',
            "channels.lvdt_x.sensor = 'laser': must be one of 'lvdt', 'spring_cell', "
            "'damper_cell', 'voltage'",
        ),
        (
            'sensor = "lvdt"\n',
            "",
            "channels.lvdt_x.sensor: missing (one of 'lvdt' (with axis), 'spring_cell' (with "
            "spring), 'damper_cell' (with damper), 'voltage' (no other key))",
        ),
        ('axis = "x"\n', "", "channels.lvdt_x.axis: missing (one of 'x', 'y')"),
        (
            "damper = 0 ",
            "damper = -1 ",
            "channels.damper_r1.damper = -1: must be >= 0 (the model's dampers are counted from "
            "0, right ones first)",
        ),
        ("scale = 5.0 ", 'scale = "five" ', "channels.lvdt_x.scale = 'five': must be a number"),
        ("scale = 5.0 ", "scale = nan ", "channels.lvdt_x.scale = nan: must be a finite number"),
        ("scale = 5.0 ", "scale = 0 ", "channels.lvdt_x.scale = 0: must be non-zero (mm per volt)"),
        (
            'units = "mm"',
            'units = "N"',
            "channels.lvdt_x.units = 'N': must be one of 'mm', 'm'",
        ),
        (
            "range_v = 5.0",
            "range_v = 5.0\noffset_v = 6.0",
            "channels.lvdt_x.offset_v = 6.0: must be within the input range ±5 V (the volts read "
            "at zero load)",
        ),
        (
            'sensor_model = "MT 1260-50"',
            'sensor_model = "MT\\n1260"',
            "channels.damper_r1.sensor_model = 'MT\\n1260': must not contain control characters "
            "(found '\\n')",
        ),
        (
            "[channels.lvdt_x]",
            '[channels."lvdt\\u0000x"]',
            "channels.\"lvdt\\u0000x\": channel name 'lvdt\\x00x' must be non-empty, without '/' "
            "or control characters (it names the channel's data in a recording)",
        ),
        (
            "sample_rate_hz = 10000.0",
            "sample_rate_hz = -5.0",
            "device.sample_rate_hz = -5.0: must be > 0",
        ),
        (
            "[device]\n",
            "[device]\nblok_size = 500\n",
            "device.blok_size: unknown key (did you mean 'block_size'?); [device] takes "
            "block_size, product, sample_rate_hz",
        ),
        (
            "damper = 2\n",
            "damper = 3\n",
            "channels.damper_l2.damper = 3: the model's 1R2L configuration has dampers 0–2 (right "
            "ones first)",
        ),
        (
            'configuration = "1R2L"',
            'configuration = "1X2L"',
            "model.configuration = '1X2L': damper configuration '1X2L': must be <nR>R<nL>L with "
            "whole numbers, e.g. 1R2L, 2R2L",
        ),
        (
            "theta_d_deg = 33.0",
            "theta_d_deg = 95.0",
            "model.theta_d_deg = 95.0: must be < 90 (the dampers' inclination from vertical)",
        ),
        (
            "tub_mass_kg = 32.5",
            "tub_mass_kg = 0.5",
            "model.unbalance_mass_kg = 0.62: must be less than the tub's mass tub_mass_kg = 0.5 "
            "(it is part of it)",
        ),
        (
            "c2 = 59.243",
            "c2 = -1.0",
            "model.damper_law.c2 = -1.0: must be >= 0 (a damper dissipates energy)",
        ),
        (
            "[model]\n",
            "[model]\ntub = 3\n",
            "model.tub: unknown key; [model] takes configuration, damper_law, spring_angle_deg, "
            "spring_stiffness_n_m, stick_velocity_m_s, theta_d_deg, tub_mass_kg, "
            "unbalance_mass_kg, unbalance_radius_m",
        ),
        ("seed = 0", "seed = -1", "simulated.seed = -1: must be >= 0"),
        ("seed = 0", "seed = 1.5", "simulated.seed = 1.5: must be a whole number"),
        (
            'quantity = "lvdt_x"',
            'quantity = "lvdt_z"',
            "alarms[0].quantity = 'lvdt_z': must be a channel (lvdt_x, lvdt_y, spring_right, "
            "spring_left, damper_r1, damper_l1, damper_l2) or a derived value (displacement_mm, "
            "speed_rpm, speed_error_rpm, damper_force_n, model_residual_mm, model_residual_pct)",
        ),
        (
            "critical = 22.0",
            "critical = 10.0",
            "alarms[0].critical = 10.0: must be above the warning level 15.0 (direction = 'above')",
        ),
        (
            'name = "tub y"',
            'name = "tub x"',
            "alarms[1].name = 'tub x': the name is used twice",
        ),
        (
            "hysteresis = 1.0",
            "hysteresis = -1.0",
            "alarms[0].hysteresis = -1.0: must be >= 0",
        ),
        (
            "warning = 15.0               # mm; the LVDT's stroke ends at 25 mm\ncritical = 22.0",
            "",
            "alarms[0]: give a warning or a critical threshold (or both)",
        ),
        (
            'recording_mode = "all"',
            'recording_mode = "some"',
            "session.recording_mode = 'some': must be one of 'all', 'events'",
        ),
        (
            "display_seconds = 10.0",
            "display_seconds = 1e9",
            "session.display_seconds = 1000000000.0: must be <= 600 (the run keeps that much in "
            "memory)",
        ),
        (
            "[session]\n",
            "[sesion]\n",
            "sesion: unknown key (did you mean 'session'?); the file's top level takes alarms, "
            "calibration, channels, device, drive, drive_enable, heartbeat, model, profile, "
            "session, simulated, speed_input, speed_setpoint",
        ),
        (
            "brake_rpm_per_s = 300.0",
            "brake_rpm_per_s = true",
            "drive.brake_rpm_per_s = true: must be a number",
        ),
        (
            'line = "port0/line0"',
            'line = "port0/line9"',
            "drive_enable.line = 'port0/line9': must be one of "
            + ", ".join(f"'port{p}/line{n}'" for p in range(3) for n in range(8)),
        ),
        (
            "max_volts = 10.0",
            "max_volts = 12.0",
            "speed_setpoint.max_volts = 12.0: must be <= 10 (the USB-6251's analog outputs span "
            "±10 V)",
        ),
        (
            'kind = "washing"',
            'kind = "spin"',
            "profile.kind = 'spin': must be one of 'washing', 'ramp', 'points', 'csv'",
        ),
        (
            'kind = "washing"',
            "rpm = 700",
            "profile.kind: missing (one of 'washing' (no other key), 'ramp' (with hold_s, "
            "ramp_down_s, ramp_s, rpm), 'points' (with rpm, times_s), 'csv' (with file))",
        ),
        (
            "tare_seconds = 2.0",
            "tare_seconds = 0",
            "calibration.tare_seconds = 0: must be > 0",
        ),
        (
            "tare_seconds = 2.0",
            "tare_seconds = 61",
            "calibration.tare_seconds = 61: must be <= 60 (a tare or measurement averages the rig "
            "at rest; a few seconds are enough)",
        ),
    ],
)
def test_every_rule_names_the_key_path_the_value_and_the_limit(
    old: str, new: str, expected: str
) -> None:
    assert _message(_edited(old, new)) == expected


def test_tables_of_the_wrong_shape() -> None:
    assert _message("[channels]\n") == "device: missing table [device]"
    assert _message("device = 3\n") == "device: must be a table, got 3"
    assert _message("[device]\nsample_rate_hz = 1e4\n") == "channels: missing table [channels]"
    assert _message("[device]\nsample_rate_hz = 1e4\n[channels]\n") == (
        "channels: at least one channel is needed"
    )
    assert _message(DEFAULT + "\n[speed_input]\nkind = 'laser'\n") == (
        "speed_input.kind = 'laser': must be one of 'tach', 'monitor'"
    )
    assert _message(DEFAULT + "\n[speed_input]\nmax_frequency_hz = 0.5\nkind = 'tach'\n") == (
        "speed_input.max_frequency_hz = 0.5: must be above min_frequency_hz = 1.0"
    )
    assert _message(DEFAULT.replace("[[alarms]]", "[[alarmz]]", 1)).startswith(
        "alarmz: unknown key (did you mean 'alarms'?)"
    )
    no_alarms = DEFAULT[: DEFAULT.index("[[alarms]]")]
    assert _message("alarms = 3\n" + no_alarms) == (
        "alarms: must be an array of tables ([[alarms]]), got 3"
    )
    assert _message("alarms = [3]\n" + no_alarms) == "alarms[0]: must be a table, got 3"


def test_rate_over_the_cards_aggregate_limit() -> None:
    with pytest.raises(ConfigError, match=r"7 channels = 1,400,000 S/s is over the USB-6251"):
        parse_config(_edited("sample_rate_hz = 10000.0", "sample_rate_hz = 200000.0"))
    with pytest.raises(ConfigError, match="aggregate limit"):
        load_config().with_rate(200_000).acquisition()


def test_not_toml_and_missing_or_unreadable_files(tmp_path: Path) -> None:
    assert _message("[device\n").startswith("<string>: not valid TOML (")
    assert _message("a = " + "[" * 100_000) == "<string>: not valid TOML (nested too deeply)"
    assert str(_raises(tmp_path / "nope.toml")) == f"{tmp_path / 'nope.toml'}: no such rig file"
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"[device]\nproduct = '\xff\xfe'\n")
    assert str(_raises(binary)) == f"{binary} is not UTF-8 text (byte 0xff at offset 20)"
    assert str(_raises(tmp_path)) == f"{tmp_path}: is a folder, not a rig file"
    long_name = tmp_path / ("x" * 300 + ".toml")
    assert str(_raises(long_name)).endswith(": the file name is too long for the filesystem")
    assert (
        str(_raises("a\x00b.toml")) == "'a\\x00b.toml': a file name cannot contain a NUL character"
    )
    # from a file, the message says which file first (`hwm acquire --config FILE`)
    bad = tmp_path / "bad.toml"
    bad.write_text("[device]\nsample_rate_hz = 1e4\n", encoding="utf-8")
    assert str(_raises(bad)) == f"{bad}: channels: missing table [channels]"


def test_a_byte_order_mark_is_allowed(tmp_path: Path) -> None:
    rig = tmp_path / "bom.toml"
    rig.write_bytes(b"\xef\xbb\xbf" + DEFAULT.encode())
    assert load_config(rig).channel_names == load_config().channel_names


def _raises(path: Path | str) -> ConfigError:
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    return caught.value


def test_profile_over_the_setpoint_span() -> None:
    text = _edited('kind = "washing"', 'kind = "ramp"\nrpm = 1200.0').replace(
        "max_volts = 10.0", "max_volts = 5.0"
    )
    assert _message(text) == (
        "profile: its top speed 1200 rpm needs 12 V, over speed_setpoint.max_volts = 5 V"
    )


def test_calibration_directory_resolution(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("HWM_CALIBRATION_DIR", str(tmp_path / "env"))
    assert load_config().calibration_dir() == tmp_path / "env"
    text = _edited("tare_seconds = 2.0", f'tare_seconds = 2.0\ndirectory = "{tmp_path / "cfg"}"')
    assert parse_config(text).calibration_dir() == tmp_path / "cfg"
    monkeypatch.delenv("HWM_CALIBRATION_DIR")
    # The platform's user data folder (platformdirs); on Linux $XDG_DATA_HOME, else ~/.local/share.
    if sys.platform.startswith("linux"):
        monkeypatch.delenv("XDG_DATA_HOME", raising=False)
        monkeypatch.setenv("HOME", str(tmp_path / "home"))
        expected = tmp_path / "home" / ".local" / "share" / "hwm-rig" / "calibration"
        assert load_config().calibration_dir() == expected
        monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
        assert load_config().calibration_dir() == tmp_path / "data" / "hwm-rig" / "calibration"
    assert load_config().calibration_dir() == default_calibration_dir()


# -- dampers, blocks, the speed input ----------------------------------------------------------


def _model_2r2l() -> str:
    return _edited('configuration = "1R2L"', 'configuration = "2R2L"')


def test_two_cells_on_one_damper_are_refused() -> None:
    assert _message(_edited("damper = 1\n", "damper = 0\n")) == (
        "channels.damper_l1.damper = 0: damper 0 is already measured by channel 'damper_r1'; "
        "each damper of the model's 1R2L configuration (0–2) has at most one cell"
    )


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


def test_config_check_of_the_default_has_no_note(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "check", str(default_config_path())]) == 0
    out = capsys.readouterr().out
    assert "note:" not in out and "7 analog inputs at" in out


@pytest.mark.parametrize(("block", "limit"), [("100000000", "10000"), ("10001", "10000")])
def test_block_size_has_an_upper_limit(block: str, limit: str) -> None:
    assert _message(_edited("[device]\n", f"[device]\nblock_size = {block}\n")) == (
        f"device.block_size = {block}: must be <= {limit} samples (at most 10000 samples and at "
        "most 1 s of samples at 10000 S/s: a block must be complete before it is processed, so "
        "its length bounds every latency)"
    )


# A relay that outlasts three 1 s blocks, so the block limits are what these tests meet.
SLOW_RELAY = ("relay_timeout_s = 0.5", "relay_timeout_s = 3.0")


def test_block_size_at_most_one_second_of_samples() -> None:
    text = _edited("sample_rate_hz = 10000.0", "sample_rate_hz = 2000.0").replace(*SLOW_RELAY)
    text = text.replace("[device]\n", "[device]\nblock_size = 2001\n", 1)
    assert _message(text).startswith("device.block_size = 2001: must be <= 2000 samples")
    ok = parse_config(text.replace("block_size = 2001", "block_size = 2000"))
    assert ok.samples_per_block == 2000


def test_block_size_zero_is_refused_and_the_limit_itself_is_fine() -> None:
    assert _message(_edited("[device]\n", "[device]\nblock_size = 0\n")) == (
        "device.block_size = 0: must be >= 1"
    )
    text = _edited("[device]\n", "[device]\nblock_size = 10000\n").replace(*SLOW_RELAY)
    assert parse_config(text).block_size == 10000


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


def test_a_rate_given_replaces_the_files_rate_before_the_cards_limits(tmp_path: Path) -> None:
    rig = tmp_path / "fast.toml"
    rig.write_text(_edited("sample_rate_hz = 10000.0", "sample_rate_hz = 200000.0"), "utf-8")
    with pytest.raises(ConfigError, match="aggregate limit"):
        load_config(rig)
    assert load_config(rig, sample_rate_hz=10_000).sample_rate_hz == 10_000
    with pytest.raises(ConfigError) as caught:
        load_config(rig, sample_rate_hz=-1.0)
    assert str(caught.value) == "--rate -1.0: must be a positive number"


# -- what acquire would refuse or choke on, refused by the file's check ------------------------


def test_a_block_the_session_could_not_keep_up_with_is_refused() -> None:
    assert _message(_edited("[device]\n", "[device]\nblock_size = 1\n")) == (
        "device.block_size = 1: at 10000 S/s that is 10,000 blocks a second; at most 100 (each "
        "block is processed whole, and more would fall behind the card): at least 100 samples"
    )
    assert parse_config(_edited("[device]\n", "[device]\nblock_size = 100\n")).block_size == 100


def test_buffers_that_would_not_fit_in_memory_are_refused() -> None:
    text = _edited("display_seconds = 10.0", "display_seconds = 100.0")
    assert parse_config(text).session.display_seconds == 100.0  # 0.07 GiB at 10 kS/s
    assert _message_at(text, 140_000.0) == (
        "session.display_seconds = 100.0: at 140000 S/s (--rate) the display keeps 100 s × 10 "
        "traces = 1.04 GiB in memory; at most 1 GiB, so at most 95.9 s at this rate"
    )
    events = _edited('recording_mode = "all"', 'recording_mode = "events"').replace(
        "pre_trigger_s = 2.0", "pre_trigger_s = 600.0"
    )
    assert _message_at(events, 30_000.0) == (
        "session.pre_trigger_s = 600.0: at 30000 S/s (--rate) the event recording keeps 600 s × "
        "19 traces = 2.55 GiB in memory; at most 1 GiB, so at most 235 s at this rate"
    )


def _message_at(text: str, rate: float) -> str:
    with pytest.raises(ConfigError) as caught:
        parse_config(text, sample_rate_hz=rate)
    return str(caught.value)


def test_a_friction_band_the_live_model_could_not_follow_is_refused() -> None:
    assert _message(_edited("stick_velocity_m_s = 0.001", "stick_velocity_m_s = 1e-12")) == (
        "model.stick_velocity_m_s = 1e-12: must be >= 0.0001 (the model's step shrinks with it, "
        "and the live model would fall behind the card; docs/model.md: its figures converge by "
        "1e-3)"
    )


def test_a_rate_given_on_the_command_line_is_named_in_the_cards_messages() -> None:
    with pytest.raises(ConfigError) as caught:
        load_config(sample_rate_hz=0.001)
    assert str(caught.value) == "--rate: 0.001 S/s is below the USB-6251's minimum 0.00465661 S/s"
    with pytest.raises(ConfigError) as caught:
        load_config(default_config_path(), sample_rate_hz=0.001, rate_option="--sample-rate")
    assert str(caught.value).startswith("--sample-rate: 0.001 S/s is below")


def test_a_tach_that_cannot_count_the_top_speed_is_refused() -> None:
    tach = _edited("[drive]\n", '[speed_input]\nkind = "tach"\npulses_per_rev = 4.0\n\n[drive]\n')
    assert parse_config(tach).speed_input is not None  # 600 rpm × 4 = 40 Hz, under 2000 Hz
    slow = tach.replace("pulses_per_rev = 4.0", "pulses_per_rev = 4.0\nmax_frequency_hz = 30.0")
    assert _message(slow) == (
        "speed_input.max_frequency_hz = 30.0: the profile's top speed 600 rpm at 4 pulses a "
        "revolution is 40 Hz; raise it to at least that"
    )


def test_a_speed_error_alarm_needs_a_measured_speed_and_a_setpoint() -> None:
    text = _edited('quantity = "speed_rpm"', 'quantity = "speed_error_rpm"')
    assert _message(text) == (
        "alarms[3].quantity = 'speed_error_rpm': compares the measured speed with the drive's "
        "setpoint, and this rig file has no [speed_input]"
    )
    monitor = text.replace("[drive]\n", '[speed_input]\nkind = "monitor"\n\n[drive]\n', 1)
    assert parse_config(monitor).alarms[3].quantity == "speed_error_rpm"


def test_a_setpoint_scale_the_card_cannot_resolve_is_refused() -> None:
    assert _message(_edited("volts_per_rpm = 0.01", "volts_per_rpm = 1e-300")) == (
        "speed_setpoint.volts_per_rpm = 1e-300: must be >= 0.0001 (the card's 16 bits resolve "
        "0.3 mV on ±10 V: below it one step is over 3 rpm)"
    )


def test_a_rate_over_the_cards_fastest_clock_is_refused_by_the_file() -> None:
    assert _message(_edited("sample_rate_hz = 10000.0", "sample_rate_hz = 1e308")) == (
        "device.sample_rate_hz = 1e+308: must be <= 1.25e+06 (the USB-6251's fastest sample clock)"
    )


def test_the_rig_files_drive_is_the_one_ramp_of_the_prior_and_the_simulated_drive() -> None:
    """``[drive]`` resolves to ``daq.DriveRamp`` itself (not a copy of its numbers): the ramp the
    session's prior follows and the simulated drive moves the virtual drum along."""
    text = _edited(
        "accel_rpm_per_s = 150.0\nbrake_rpm_per_s = 300.0\n",
        "accel_rpm_per_s = 120.0\nbrake_rpm_per_s = 240.0\n",
    )
    config = parse_config(text)
    assert isinstance(config.drive, DriveRamp)
    # 120 rpm/s up from rest, 240 rpm/s braking: a known path.
    assert config.drive.path(0.0, 600.0, np.array([1.0, 10.0])).tolist() == [120.0, 600.0]
    assert config.drive.path(600.0, 0.0, np.array([1.0])).tolist() == [360.0]
    assert simulated_rig(config).drive.ramp == config.drive
