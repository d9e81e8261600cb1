"""The rig file's [heartbeat]: the DO line the session toggles and the relay's timeout."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from daq import Heartbeat
from recordings import Recording
from rig.cli.main import main
from rig.config import ConfigError, as_dict, default_config_path, parse_config, to_toml

BUNDLED = default_config_path().read_text(encoding="utf-8")
# The bundled rig file without its [heartbeat] table (its lines up to the blank one after it).
DEFAULT = re.sub(r"\n\[heartbeat\]\n(?:[^\n\[][^\n]*\n)*", "\n", BUNDLED)


def test_the_bundled_rig_file_has_its_heartbeat_in_force_on_p0_1() -> None:
    assert DEFAULT != BUNDLED and "\n[heartbeat]\n" not in DEFAULT
    config = parse_config(BUNDLED)
    assert config.heartbeat == Heartbeat("port0/line1", 0.5)  # docs/hardware.md's wiring
    assert config.acquisition().heartbeat == config.heartbeat
    assert config.drive_enable is not None and not config.drive_enable.run_without_heartbeat


def test_a_heartbeat_reaches_the_acquisition_and_survives_a_round_trip() -> None:
    config = parse_config(DEFAULT + '\n[heartbeat]\nline = "port0/line2"\nrelay_timeout_s = 0.3\n')
    assert config.acquisition().heartbeat == Heartbeat("port0/line2", 0.3)
    assert parse_config(to_toml(as_dict(config))).heartbeat == config.heartbeat
    assert parse_config(DEFAULT).heartbeat is None  # off unless the rig has the relay


def _opted_out() -> str:
    """The bundled rig without its heartbeat, saying so in [drive_enable]."""
    stated = DEFAULT.replace(
        '[drive_enable]\nline = "port0/line0"\n',
        '[drive_enable]\nline = "port0/line0"\nrun_without_heartbeat = true\n',
    )
    assert stated != DEFAULT
    return stated


def test_the_opt_out_of_the_heartbeat_is_stated_kept_and_validated() -> None:
    stated = _opted_out()
    config = parse_config(stated)
    assert config.drive_enable is not None and config.drive_enable.run_without_heartbeat
    assert config.acquisition().drive_enable == config.drive_enable
    # Written into every copy of the configuration (a recording's config_text among them) ...
    assert "run_without_heartbeat = true" in to_toml(as_dict(config))
    assert parse_config(to_toml(as_dict(config))).drive_enable == config.drive_enable
    # ... and absent where the rig file does not say it.
    assert "run_without_heartbeat" not in to_toml(as_dict(parse_config(BUNDLED)))
    said = stated.replace("run_without_heartbeat = true", 'run_without_heartbeat = "yes"')
    with pytest.raises(ConfigError, match=r"drive_enable\.run_without_heartbeat"):
        parse_config(said)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ('line = "port0/line9"', "heartbeat.line = 'port0/line9': must be one of"),
        ('line = "port0/line0"', "heartbeat: line port0/line0 is the drive_enable line"),
        # The bundled rig reads 500-sample blocks at 10 kS/s: three of them are 0.15 s.
        ("relay_timeout_s = 0.1", "relay_timeout_s 0.1 s must be at least three block periods"),
        ("relay_timeout_s = 0", "heartbeat.relay_timeout_s = 0: must be > 0"),
    ],
)
def test_a_heartbeat_the_rig_cannot_use_is_refused(table: str, message: str) -> None:
    with pytest.raises(ConfigError) as error:
        parse_config(DEFAULT + f"\n[heartbeat]\n{table}\n").acquisition()
    assert message in str(error.value)


def test_config_check_warns_of_a_drive_without_the_heartbeat_relay(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = tmp_path / "rig.toml"
    for text, warning in (
        (BUNDLED, None),
        (DEFAULT, "warning: drive_enable without a [heartbeat]: only --device sim will run"),
        (_opted_out(), "warning: the drive runs without a heartbeat relay"),
    ):
        rig.write_text(text, encoding="utf-8")
        assert main(["config", "check", str(rig)]) == 0
        out = capsys.readouterr().out
        if warning is None:
            assert "heartbeat" not in out
        else:
            assert warning in out


def test_a_run_of_a_rig_file_that_opts_out_records_it_in_its_events_and_configuration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = tmp_path / "rig.toml"
    rig.write_text(_opted_out(), encoding="utf-8")
    out = tmp_path / "unguarded.h5"
    argv = ["acquire", "--device", "sim", "--fast", "--rpm", "100", "--seconds", "1"]
    assert main([*argv, "--config", str(rig), "--rate", "2000", "--out", str(out)]) == 0
    capsys.readouterr()
    with Recording.open(out) as rec:
        safety = [e.message for e in rec.events if e.kind == "safety"]
        config_text = rec.metadata.config_text
    assert safety == [
        "the drive runs without a heartbeat relay (drive_enable.run_without_heartbeat = true in "
        "the rig file): if the program dies the card keeps its last outputs"
    ]
    assert "run_without_heartbeat = true" in config_text
