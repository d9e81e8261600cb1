"""`hwm config`: the configuration shown is itself a rig file that checks."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.cli_support import cli_json, run_cli


def test_config_show_then_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, shown, _ = run_cli(capsys, "config", "show")
    assert code == 0 and "[channels.damper_l2]" in shown
    rig = tmp_path / "resolved.toml"
    rig.write_text(shown)
    code, out, _ = run_cli(capsys, "config", "check", str(rig))
    assert code == 0 and "OK" in out and "1R2L" in out
    data = cli_json(capsys, "config", "show", str(rig), "--json")
    assert data["channels"]["lvdt_x"]["physical_channel"] == "ai0"


def test_config_check_notes_faulty_sensors_on_the_simulated_card(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, shown, _ = run_cli(capsys, "config", "show")
    rig = tmp_path / "training.toml"
    rig.write_text(shown + '\n[simulated.wiring]\nlvdt_x = "railed"\ndamper_l1 = "floating"\n')
    code, out, _ = run_cli(capsys, "config", "check", str(rig))
    assert code == 0
    assert out.splitlines()[-1] == (
        "note: [simulated.wiring] puts faulty sensors on the simulated card (lvdt_x railed, "
        "damper_l1 floating): `hwm selftest --device sim` fails them, and its recordings carry "
        "them"
    )
