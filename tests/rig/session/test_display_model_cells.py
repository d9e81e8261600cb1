"""The display ring carries the model's force on every load cell beside the measurement."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from recordings import Recording
from rig.session.live_run import LiveRequest, build_session


def test_the_ring_holds_each_cells_model_force_as_recorded(tmp_path: Path) -> None:
    out = tmp_path / "run.h5"
    session = build_session(
        LiveRequest(rpm=400.0, seconds=3.0, record=out, fast=True, calibration_dir=str(tmp_path))
    )
    cells = ["spring_right", "spring_left", "damper_r1", "damper_l1", "damper_l2"]
    names = session.display.names
    assert all(f"model_{c}" in names for c in cells)
    assert session.run().ok
    times, rows = session.display.read()
    with Recording.open(out) as rec:
        sim = rec.read_sim(float(times[0]), float(times[-1]) + 0.5 / rec.sample_rate_hz)
    for cell in cells:
        ring = rows[names.index(f"model_{cell}")]
        recorded = sim[f"model_{cell}"]
        assert ring.shape == recorded.shape
        # the recording keeps float32; the ring the session's float64
        np.testing.assert_allclose(ring, recorded, rtol=1e-6, atol=1e-4)
        assert np.ptp(ring) > 1.0  # N: the cells carry a varying force at 400 rpm
