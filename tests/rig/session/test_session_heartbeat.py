"""The session beats the heartbeat once per block it has processed, so a rig file's [heartbeat]
keeps the drive's relay closed for exactly as long as the session keeps up."""

from __future__ import annotations

from typing import Any

from tests.rig.session_helpers import config_with, sim_session


def _with_heartbeat(data: dict[str, Any]) -> None:
    data["heartbeat"] = {"line": "port0/line1", "relay_timeout_s": 0.5}


def test_a_run_beats_once_per_block_and_its_drive_turns_as_without_a_relay() -> None:
    config = config_with(_with_heartbeat)
    assert config.heartbeat is not None and config.acquisition().heartbeat == config.heartbeat
    session, card, _ = sim_session(config, 12.0, None)
    result = session.run()
    assert result.ok, result.error
    blocks = round(12.0 * config.sample_rate_hz / config.samples_per_block)
    assert card.outputs.heartbeats == blocks  # every block read in the loop, none after
    # The relay held the drive's enable closed all run: the drum turned as it does wired
    # straight (the relay closes at the first block's pulse, 0.05 s after the enable).
    plain, _, _ = sim_session(config_with(), 12.0, None)
    reference = plain.run()
    assert reference.revolutions > 50
    assert abs(result.revolutions - reference.revolutions) <= 1
