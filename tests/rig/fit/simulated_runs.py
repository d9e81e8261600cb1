"""Recordings of the simulated card whose true rig differs from the nominal model, for the fit."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from daq import ManualClock
from recordings import RecordingMetadata
from rig.config import RigConfig, as_dict, load_config, parse_config, to_toml
from rig.session import RecordingPlan, Session
from rig.session.device import open_device

# Two holds, 600 and 800 rpm, each long enough to settle (2 s) and compare (>= 1 s).
TWO_HOLDS = ((0.0, 4.0, 8.5, 9.5, 14.0), (0.0, 600.0, 600.0, 800.0, 800.0))
RATE_HZ = 2000.0


def rig_data(
    radius_m: float | None = None,
    damper_scale: float = 1.0,
    profile: tuple[Sequence[float], Sequence[float]] = TWO_HOLDS,
    rate_hz: float = RATE_HZ,
    seed: int = 0,
) -> dict[str, Any]:
    """The bundled rig file as a dict: nominal [model], and a simulated card whose true rig has
    the unbalance radius ``radius_m`` and the damper law times ``damper_scale``."""
    data = copy.deepcopy(as_dict(load_config()))
    data["device"]["sample_rate_hz"] = rate_hz
    data["device"]["block_size"] = round(rate_hz / 20)
    data["profile"] = {"kind": "points", "times_s": list(profile[0]), "rpm": list(profile[1])}
    truth = data["simulated"]["parameters"]
    nominal = data["model"]
    truth["unbalance_radius_m"] = nominal["unbalance_radius_m"] if radius_m is None else radius_m
    for key in ("c0", "c1", "c2"):
        truth["damper_law"][key] = nominal["damper_law"][key] * damper_scale
    data["simulated"]["seed"] = seed
    return data


def record(data: dict[str, Any], out: Path, seconds: float | None = None) -> Path:
    """Run the simulated card through the rig file ``data`` and record it to ``out``."""
    config: RigConfig = parse_config(to_toml(data), "test rig")
    seconds = seconds if seconds is not None else config.profile.duration_s
    samples = round(seconds * config.sample_rate_hz)
    # the simulated card with the rig file's truth and seed, as fast as it can go
    card, outputs = open_device(config, "sim", samples, realtime=False, clock=ManualClock())
    plan = RecordingPlan(
        out,
        RecordingMetadata(
            source=card.description, simulated=True, config_text=to_toml(as_dict(config))
        ),
        "all",
    )
    session = Session(
        config, card, outputs, profile=config.profile, recording=plan, samples_expected=samples
    )
    result = session.run()
    assert result.ok, result.error
    return out
