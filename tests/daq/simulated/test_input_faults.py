"""A dead or miswired sensor on the simulated card (``VirtualRig.input_faults``): railed at the
converter's end code, flat without any noise, floating with large noise and a wandering mean;
the other inputs read exactly what they read without the fault."""

from __future__ import annotations

import numpy as np
import pytest

from daq import DaqConfigurationError, ManualClock, SimulatedCard, VirtualRig
from tests.daq.conftest import rig_config


def _volts(faults: dict[str, str], blocks: int = 10) -> np.ndarray:
    card = SimulatedCard(
        rig_config(), rig=VirtualRig(input_faults=faults), clock=ManualClock(), realtime=False
    )
    card.start()
    volts = np.hstack([card.read_block().volts for _ in range(blocks)])  # type: ignore[union-attr]
    card.stop()
    return volts


def test_each_fault_shows_on_its_input_only() -> None:
    healthy = _volts({})
    faulty = _volts({"ai0": "railed", "ai2": "flat", "ai4": "floating"})
    top = 5.0 - 10.0 / 65536  # the end code of the ±5 V range
    assert np.all(faulty[0] == top)
    assert np.ptp(faulty[2]) == 0.0 and abs(faulty[2, 0] - healthy[2, 0]) < 1e-2
    # Floating: 0.2 V rms of pickup against a healthy cell's 3 mV, its mean wandering.
    assert 0.15 < np.std(np.diff(faulty[4])) / np.sqrt(2) < 0.25
    means = [np.mean(part) for part in np.array_split(faulty[4], 10)]
    assert max(means) - min(means) > 0.05
    assert np.all(np.abs(faulty[4]) <= 5.0)
    untouched = [1, 3, 5, 6, 7]
    assert np.array_equal(faulty[untouched], healthy[untouched])


def test_the_same_seed_gives_the_same_floating_input() -> None:
    assert np.array_equal(_volts({"ai1": "floating"}), _volts({"ai1": "floating"}))


def test_an_unknown_fault_is_refused_naming_the_allowed_ones() -> None:
    with pytest.raises(
        DaqConfigurationError, match="'shorted' is not one of railed, flat, floating"
    ):
        _volts({"ai0": "shorted"})
