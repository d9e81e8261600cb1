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
