"""The model's angle as recorded: wrapped, so float32 keeps its resolution in a run of any
length, and made continuous again on playback, for new recordings and for old ones that hold it
unwrapped."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from recordings import Recording
from rig.replay.opening import open_replay
from rig.session.context import MODEL_ANGLE_TRACE, MODEL_PHASE_TRACE
from rig.session.stored_phase import PhaseUnwrapper, wrapped_phase
from tests.rig.plot_support import assert_figures_close, make_recording

RATE_HZ = 10_000.0
BLOCK = 500


def _late_phase(hours: float, rpm: float = 800.0, seconds: float = 2.0) -> np.ndarray:
    """The model's angle over ``seconds`` that start ``hours`` into a run at ``rpm``."""
    omega = rpm * 2 * math.pi / 60
    t = hours * 3600 + np.arange(round(seconds * RATE_HZ)) / RATE_HZ
    return omega * t


def _played_back(recorded: np.ndarray) -> np.ndarray:
    unwrapper = PhaseUnwrapper()
    blocks = [recorded[i : i + BLOCK] for i in range(0, recorded.size, BLOCK)]
    return np.concatenate([unwrapper.unwrap(b) for b in blocks])


def test_an_hour_into_a_run_the_recorded_angle_keeps_its_resolution() -> None:
    phase = _late_phase(hours=1.0)
    stored = wrapped_phase(phase).astype(np.float32)  # what the file keeps
    assert float(stored.min()) >= 0.0 and float(stored.max()) <= np.float32(2 * math.pi)
    back = _played_back(stored)
    # Whole turns before the first sample are not in a wrapped trace: compare the advance.
    np.testing.assert_allclose(back - back[0], phase - phase[0], atol=2e-6)
    # The unwrapped angle in float32, as recordings before format 1.2 kept it, is far off.
    old = phase.astype(np.float32).astype(np.float64)
    assert np.max(np.abs((old - old[0]) - (phase - phase[0]))) > 0.01


def test_an_angle_recorded_unwrapped_plays_back_as_it_was() -> None:
    old = _late_phase(hours=0.1).astype(np.float32)
    np.testing.assert_array_equal(_played_back(old), old.astype(np.float64))


def test_lost_samples_stay_lost_and_keep_the_turn_count() -> None:
    phase = _late_phase(hours=0.0, rpm=600.0, seconds=0.5)
    stored = wrapped_phase(phase)
    stored[1230:1240] = np.nan  # 10 samples: 0.06 rad of advance, well under π
    stored[BLOCK - 3 : BLOCK + 3] = np.nan  # across a block's end
    back = _played_back(stored)
    lost = np.isnan(stored)
    assert np.isnan(back[lost]).all()
    np.testing.assert_allclose(back[~lost], phase[~lost], atol=1e-12)


def test_an_angle_that_steps_back_a_little_is_not_a_turn() -> None:
    """The phase lock moves the model's angle back a little at times: no turn is taken off."""
    phase = np.concatenate((np.linspace(6.0, 6.28, 50), np.linspace(6.2, 7.0, 50)))
    np.testing.assert_allclose(_played_back(wrapped_phase(phase)), phase, atol=1e-12)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("angle") / "run.h5", rpm=600.0, seconds=5.0)


def _as_before_format_1_2(path: Path, target: Path) -> Path:
    """``path`` as a recording of format 1.1 holds it: the unwrapped angle in float32 under
    its old name (unwrapped here by numpy, not by the code under test)."""
    shutil.copy(path, target)
    with h5py.File(target, "r+") as f:
        sim = f["sim"]
        wrapped = sim[MODEL_ANGLE_TRACE][...].astype(np.float64)
        unwrapped = np.unwrap(wrapped).astype(np.float32)
        del sim[MODEL_ANGLE_TRACE]
        sim.create_dataset(MODEL_PHASE_TRACE, data=unwrapped, maxshape=(None,), chunks=True)
        names = json.loads(f.attrs["sim_trace_names"])
        f.attrs["sim_trace_names"] = json.dumps(
            [MODEL_PHASE_TRACE if n == MODEL_ANGLE_TRACE else n for n in names]
        )
        f.attrs["format_version"] = "1.1"
    return target


def test_a_recording_keeps_the_angle_wrapped(recording: Path) -> None:
    with Recording.open(recording) as rec:
        assert MODEL_ANGLE_TRACE in rec.sim_trace_names
        assert MODEL_PHASE_TRACE not in rec.sim_trace_names
        angle = rec.read_sim(0.0, None)[MODEL_ANGLE_TRACE]
    finite = angle[np.isfinite(angle)]
    assert finite.size > 40_000
    assert float(finite.min()) >= 0.0 and float(finite.max()) <= np.float32(2 * math.pi)


def test_an_older_recording_with_the_unwrapped_angle_plays_back_the_same(
    recording: Path, tmp_path: Path
) -> None:
    old = _as_before_format_1_2(recording, tmp_path / "old.h5")
    results = []
    for path in (recording, old):
        plan = open_replay(path, playback=True)
        try:
            assert plan.live_model_because == ""
            result = plan.session.run()
            results.append((result, list(plan.session.comparison.revolutions)))
        finally:
            plan.recording.close()
    (new, new_revs), (before, before_revs) = results
    assert new.ok and before.ok
    assert len(new_revs) == len(before_revs) > 20
    for a, b in zip(new_revs, before_revs, strict=True):
        assert_figures_close(a, b)
    assert new.summary is not None and before.summary is not None
    assert_figures_close(new.summary, before.summary)
