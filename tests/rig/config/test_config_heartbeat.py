"""The rig file's [heartbeat]: the DO line the session toggles and the relay's timeout."""

from __future__ import annotations

import pytest

from daq import Heartbeat
from rig.config import ConfigError, as_dict, default_config_path, parse_config, to_toml

DEFAULT = default_config_path().read_text(encoding="utf-8")


def test_a_heartbeat_reaches_the_acquisition_and_survives_a_round_trip() -> None:
    config = parse_config(DEFAULT + '\n[heartbeat]\nline = "port0/line2"\nrelay_timeout_s = 0.3\n')
    assert config.acquisition().heartbeat == Heartbeat("port0/line2", 0.3)
    assert parse_config(to_toml(as_dict(config))).heartbeat == config.heartbeat
    assert parse_config(DEFAULT).heartbeat is None  # off unless the rig has the relay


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
