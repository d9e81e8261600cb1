"""The examples run as tests (fast mode), so they cannot rot."""

from __future__ import annotations

import importlib.util
import pathlib
from typing import Any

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
    assert example.main(["--device", "_NoSuchDev", "--seconds", "1"]) == 2  # type: ignore[attr-defined]
    out = capsys.readouterr().out
    assert out.startswith("cannot open _NoSuchDev: ") and "driver is not installed" in out
    assert missing_driver.attempts


class _WatchedOutputs:
    """The simulated card's outputs, with every enable the example asks for noted."""

    def __init__(self, outputs: Any) -> None:
        self.outputs = outputs
        self.enables: list[bool] = []
        self.safe_states = 0

    def set_drive_enable(self, enabled: bool) -> None:
        self.enables.append(enabled)
        self.outputs.set_drive_enable(enabled)

    def safe_state(self) -> None:
        self.safe_states += 1
        self.outputs.safe_state()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.outputs, name)


def _example_on_a_named_card(monkeypatch: pytest.MonkeyPatch) -> tuple[Any, list[_WatchedOutputs]]:
    """The example with a card named "_NoSuchDev" that is the simulated one underneath."""
    example: Any = _load("acquire_simulated")
    opened: list[_WatchedOutputs] = []
    real_open = example.open_card

    def open_named(config: Any, device: str, realtime: bool = True) -> Any:
        source, outputs = real_open(config, "sim", realtime=False)
        opened.append(_WatchedOutputs(outputs))
        return source, opened[-1]

    monkeypatch.setattr(example, "open_card", open_named)
    return example, opened


def test_on_a_real_card_the_drive_stays_disabled_unless_asked(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    example, opened = _example_on_a_named_card(monkeypatch)
    assert example.main(["--device", "_NoSuchDev", "--seconds", "1", "--fast"]) == 0
    assert opened[0].enables == [] and opened[0].safe_states == 1
    assert "the drive stays disabled (give --enable-drive" in capsys.readouterr().out
    assert (
        example.main(["--device", "_NoSuchDev", "--seconds", "1", "--fast", "--enable-drive"]) == 0
    )
    assert opened[1].enables == [True] and opened[1].safe_states == 1


def test_a_start_that_fails_leaves_the_outputs_safe(monkeypatch: pytest.MonkeyPatch) -> None:
    example, opened = _example_on_a_named_card(monkeypatch)
    real_open = example.open_card

    def failing_start(config: Any, device: str, realtime: bool = True) -> Any:
        source, outputs = real_open(config, device, realtime)

        def start() -> None:
            raise RuntimeError("the card refused to start")

        monkeypatch.setattr(source, "start", start)
        return source, outputs

    monkeypatch.setattr(example, "open_card", failing_start)
    with pytest.raises(RuntimeError, match="refused to start"):
        example.main(["--device", "_NoSuchDev", "--seconds", "1", "--enable-drive"])
    assert opened[0].enables == [True] and opened[0].safe_states == 1
    assert opened[0].outputs.enabled is False and opened[0].outputs.setpoint_v == 0.0
