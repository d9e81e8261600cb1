"""The comparison's figures at 10 kS/s against those recorded from an earlier build of the
session on the same seeded runs (tests/rig/session/data/session_figures_10k.json): a change to the
pipeline (its stages, the model's output stride, the vectorised projections) may move no figure
by more than 0.1 % (angles: 0.1 % of a turn, 0.36°; a figure near zero: 0.1 % of its scale)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from rig.config.profiles import ramp_hold
from tests.rig.session_helpers import config_with, sim_session

REFERENCE = json.loads((Path(__file__).parent / "data" / "session_figures_10k.json").read_text())
RUNS = {
    "washing_20s_seed3": (None, 20.0, 3),
    "hold_500_12s_seed5": (ramp_hold(500, hold_s=8), 12.0, 5),
}
# A figure's scale, for the ones that can be near zero.
SCALES = {"_pct": 100.0, "_deg": 360.0, "_mm": 1.0, "_j": 1.0, "_n": 10.0}


def _close(name: str, ours: Any, reference: Any, where: str) -> None:
    if isinstance(reference, dict):
        for key, value in reference.items():
            _close(key, ours[key], value, f"{where}.{key}")
        return
    if isinstance(reference, list):
        assert len(ours) == len(reference), where
        for i, (a, b) in enumerate(zip(ours, reference, strict=True)):
            _close(name, a, b, f"{where}[{i}]")
        return
    if not isinstance(reference, float):
        assert ours == reference, where
        return
    if math.isnan(reference):
        assert math.isnan(ours), where
        return
    if name.endswith("_deg"):
        difference = abs((ours - reference + 180.0) % 360.0 - 180.0)
        assert difference <= 0.36, f"{where}: {ours} vs {reference}"
        return
    scale = next((s for suffix, s in SCALES.items() if name.endswith(suffix)), abs(reference))
    tolerance = 1e-3 * max(abs(reference), 1e-3 * scale)
    if name.endswith("_pct"):  # an error in % of a figure: 0.1 % of that figure is 0.1 point
        tolerance = max(tolerance, 0.1)
    assert abs(ours - reference) <= tolerance, f"{where}: {ours} vs {reference}"


@pytest.mark.parametrize("run", sorted(RUNS))
def test_the_figures_at_10_ks_s_are_within_a_thousandth_of_the_reference(run: str) -> None:
    profile, seconds, seed = RUNS[run]
    session, _, _ = sim_session(config_with(), seconds, None, profile=profile, seed=seed)
    result = session.run()
    reference = REFERENCE[run]
    assert result.summary is not None
    _close("summary", result.summary.as_dict(), reference["summary"], "summary")
    revolutions = [r.as_dict() for r in session.revolutions()]
    _close("revolutions", revolutions, reference["revolutions"], "revolutions")


def _write_reference() -> None:
    """Record the reference anew
    (``python -m tests.rig.session.test_session_reference_figures``): only for a change that is
    meant to move the figures, named with its reason in the commit."""
    figures = {}
    for run in sorted(RUNS):
        profile, seconds, seed = RUNS[run]
        session, _, _ = sim_session(config_with(), seconds, None, profile=profile, seed=seed)
        result = session.run()
        assert result.summary is not None
        figures[run] = {
            "summary": result.summary.as_dict(),
            "revolutions": [r.as_dict() for r in session.revolutions()],
        }
    path = Path(__file__).parent / "data" / "session_figures_10k.json"
    path.write_text(json.dumps(_rounded(figures), separators=(",", ":")))


def _rounded(value: Any) -> Any:
    """Eight significant digits, as the reference keeps them."""
    if isinstance(value, dict):
        return {key: _rounded(v) for key, v in value.items()}
    if isinstance(value, list | tuple):
        return [_rounded(v) for v in value]
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.8g}")
    return value


if __name__ == "__main__":
    _write_reference()
