"""The examples run as tests (fast mode), so they cannot rot."""

from __future__ import annotations

import importlib.util
import pathlib

import pytest

from tests.conftest import DriverGuard

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"


def _load(name: str) -> object:
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_acquire_simulated_runs(capsys: pytest.CaptureFixture[str]) -> None:
    example = _load("acquire_simulated")
    assert example.main(["--fast", "--seconds", "6", "--rpm", "600"]) == 0  # type: ignore[attr-defined]
    out = capsys.readouterr().out
    assert "simulated NI USB-6251" in out
    last = out.strip().splitlines()[-2]
    assert "speed  600.0 rpm" in last
    assert "done: 0 samples left" in out


def test_acquire_simulated_says_when_the_device_cannot_open(
    capsys: pytest.CaptureFixture[str], missing_driver: DriverGuard
) -> None:
    # On a machine without the driver (the suite's guard makes every machine one), so the
    # example never reaches a card: on the rig's PC it would enable the drive.
    example = _load("acquire_simulated")
    assert example.main(["--device", "Dev1", "--seconds", "1"]) == 2  # type: ignore[attr-defined]
    out = capsys.readouterr().out
    assert out.startswith("cannot open Dev1: ") and "driver is not installed" in out
    assert missing_driver.attempts
