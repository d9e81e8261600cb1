"""Recordings of the simulated card for the fit benchmarks (``bench_fit.py``,
``bench_fit_coverage.py``): a rig file's profile run through the simulated card, as
`hwm acquire --fast` does, and recorded with all channels.
"""

from __future__ import annotations

from pathlib import Path

from daq import ManualClock
from recordings import RecordingMetadata
from rig.config import RigConfig, as_dict, to_toml
from rig.session import RecordingPlan, Session
from rig.session.device import open_device


def record(config: RigConfig, out: Path) -> Path:
    """Run the simulated card (its true rig and seed from ``config``) through ``config``'s
    profile, without waiting for real time, and record every channel to ``out``."""
    samples = round(config.profile.duration_s * config.sample_rate_hz)
    # the simulated card with the rig file's truth and seed, as fast as it can go
    card, outputs = open_device(config, "sim", samples, realtime=False, clock=ManualClock())
    metadata = RecordingMetadata(
        source=card.description, simulated=True, config_text=to_toml(as_dict(config))
    )
    session = Session(
        config,
        card,
        outputs,
        profile=config.profile,
        recording=RecordingPlan(out, metadata, "all"),
        samples_expected=samples,
    )
    result = session.run()
    if not result.ok:
        raise SystemExit(f"the simulated run failed: {result.error}")
    return out
