"""Simulated recordings for the fit tests, made once per test run (each takes seconds)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.rig.fit.simulated_runs import record, rig_data

# True rigs of the simulated card, away from the nominal model (r 0.25 m, law × 1) and from the
# bundled simulated rig (r × 1.04, law × 1.1), in both directions.
TRUTH_A = (0.27, 0.90)
TRUTH_B = (0.235, 1.18)
FAST_RATE_HZ = 1000.0


def _fast(data: dict[str, object]) -> dict[str, object]:
    device = data["device"]
    assert isinstance(device, dict)
    device["block_size"] = round(FAST_RATE_HZ / 10)
    return data


@pytest.fixture(scope="session")
def fit_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fit")


@pytest.fixture(scope="session")
def recording_a(fit_dir: Path) -> Path:
    """Truth A, holds at 600 and 800 rpm after a spin-up from rest (14 s)."""
    data = _fast(rig_data(*TRUTH_A, rate_hz=FAST_RATE_HZ, seed=3))
    return record(data, fit_dir / "a.h5")


@pytest.fixture(scope="session")
def recording_b(fit_dir: Path) -> Path:
    """Truth B, holds at 600 and 800 rpm (14 s)."""
    data = _fast(rig_data(*TRUTH_B, rate_hz=FAST_RATE_HZ, seed=5))
    return record(data, fit_dir / "b.h5")


@pytest.fixture(scope="session")
def recording_a_500(fit_dir: Path) -> Path:
    """Truth A again, another run: one hold at 500 rpm (9 s)."""
    profile = ((0.0, 4.0, 9.0), (0.0, 500.0, 500.0))
    data = _fast(rig_data(*TRUTH_A, profile=profile, rate_hz=FAST_RATE_HZ, seed=11))
    return record(data, fit_dir / "a500.h5")
