"""Running `hwm` in a test: the real entry point, its exit code and what it printed."""

from __future__ import annotations

import json
from typing import Any

import pytest

from rig.cli.main import main


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """`hwm ARGV`: (exit code, stdout, stderr)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_cli_json(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, Any]:
    """`hwm ARGV` (a command given --json): (exit code, the JSON it printed)."""
    code, out, _ = run_cli(capsys, *argv)
    return code, json.loads(out)


def cli_json(capsys: pytest.CaptureFixture[str], *argv: str) -> Any:
    """The JSON `hwm ARGV` printed, the command having succeeded (its stderr shown if not)."""
    code, out, err = run_cli(capsys, *argv)
    assert code == 0, err
    return json.loads(out)


__all__ = ["cli_json", "run_cli", "run_cli_json"]
