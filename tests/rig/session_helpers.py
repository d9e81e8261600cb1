"""Shared helpers for the session tests: rig files with changes, simulated runs."""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path
from typing import Any

from daq import FaultPlan, ManualClock, open_card
from daq.source import RigOutputs
from rig.config import RigConfig, as_dict, load_config, parse_config, simulated_rig, to_toml
from rig.config.profiles import SpinProfile
from rig.session import RecordingPlan, Session


def config_with(change: Callable[[dict[str, Any]], None] | None = None) -> RigConfig:
    """The bundled rig file, resolved, changed by ``change`` on its dict form, re-parsed."""
    data = copy.deepcopy(as_dict(load_config()))
    if change is not None:
        change(data)
    return parse_config(to_toml(data), "test rig")


class RecordingOutputs:
    """Wraps a card's outputs and logs every call (with the card's next sample index)."""

    def __init__(self, inner: RigOutputs, card: Any) -> None:
        self.inner = inner
        self.card = card
        self.calls: list[tuple[str, object, int]] = []
        self.heartbeats = 0

    def set_speed_setpoint_rpm(self, rpm: float) -> None:
        self.calls.append(("setpoint", rpm, self.card._next_index))
        self.inner.set_speed_setpoint_rpm(rpm)

    def set_drive_enable(self, enabled: bool) -> None:
        self.calls.append(("enable", enabled, self.card._next_index))
        self.inner.set_drive_enable(enabled)

    def safe_state(self) -> None:
        self.calls.append(("safe", None, self.card._next_index))
        self.inner.safe_state()

    def heartbeat(self) -> None:
        self.inner.heartbeat()


def sim_session(
    config: RigConfig,
    seconds: float,
    out: Path | None,
    *,
    profile: SpinProfile | None = None,
    faults: FaultPlan | None = None,
    mode: str = "all",
    seed: int = 0,
    **session_kwargs: Any,
) -> tuple[Session, Any, RecordingOutputs]:
    samples = round(seconds * config.sample_rate_hz)
    card, outputs = open_card(
        config.acquisition("sim", samples),
        "sim",
        clock=ManualClock(),
        realtime=False,
        seed=seed,
        true_parameters=config.simulated.true_parameters,
        faults=faults,
        rig=simulated_rig(config),
    )
    logged = RecordingOutputs(outputs, card)
    plan = None
    if out is not None:
        from recordings import RecordingMetadata

        plan = RecordingPlan(
            out,
            RecordingMetadata(
                source=card.description, simulated=True, config_text=to_toml(as_dict(config))
            ),
            mode,  # type: ignore[arg-type]
        )
    session = Session(
        config,
        card,
        logged,
        profile=profile if profile is not None else config.profile,
        recording=plan,
        samples_expected=samples,
        **session_kwargs,
    )
    return session, card, logged
