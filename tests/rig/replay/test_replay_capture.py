"""The replayed run kept for pictures: the pipeline's own traces, bounded in memory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from recordings import Recording
from rig.replay.capture import ReplayedRun, replay_run
from rig.replay.opening import ReplayError, open_replay
from tests.rig.plot_support import assert_figures_close, make_recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("capture") / "run.h5")


@pytest.fixture(scope="module")
def whole(recording: Path) -> ReplayedRun:
    return replay_run(recording)


def test_model_traces_are_the_live_runs_recorded_ones(recording: Path, whole: ReplayedRun) -> None:
    """A replay repeats the live run's arithmetic: the captured model traces are the ones the
    live run recorded (float32 in the file)."""
    run = whole
    assert run.window is not None
    with Recording.open(recording) as rec:
        sim = rec.read_sim()
        measured = rec.read(units="engineering")
    for name in ("lvdt_x", "lvdt_y", "spring_left", "damper_r1"):
        np.testing.assert_allclose(
            run.window.data[run.row(name, "model")], sim[f"model_{name}"], rtol=1e-6, atol=1e-6
        )
        np.testing.assert_allclose(
            run.window.data[run.row(name, "measured")],
            measured.channel(name),
            rtol=1e-5,
            atol=1e-5,
        )
    np.testing.assert_allclose(
        run.window.data[run.row("speed_rpm", "speed")], sim["speed_rpm"], rtol=1e-6
    )


def test_revolutions_and_summary_are_those_of_hwm_replay(
    recording: Path, whole: ReplayedRun
) -> None:
    """The recorded model traces played back (the default) give `hwm replay`'s figures,
    revolution by revolution, within float32 rounding."""
    run = whole
    plan = open_replay(recording)
    try:
        reference = plan.session.run()
    finally:
        plan.recording.close()
    assert run.result is not None and run.origin == "replay"
    assert run.result.revolutions == reference.revolutions == len(run.revolutions)
    for played, live in zip(run.revolutions, plan.session.comparison.revolutions, strict=True):
        assert_figures_close(played, live)
    assert run.result.summary is not None and reference.summary is not None
    assert_figures_close(run.result.summary, reference.summary)


def test_the_live_model_gives_hwm_replays_summary_exactly(recording: Path) -> None:
    run = replay_run(recording, playback=False)
    assert run.result is not None
    plan = open_replay(recording)
    try:
        reference = plan.session.run()
    finally:
        plan.recording.close()
    assert run.result.summary == reference.summary


def test_the_envelope_is_the_min_and_max_of_every_bin(recording: Path, whole: ReplayedRun) -> None:
    run = whole
    env = run.envelope
    with Recording.open(recording) as rec:
        x = rec.read(units="engineering").channel("lvdt_x")
    spb = env.samples_per_bin
    bins = -(-x.size // spb)
    assert env.min.shape[1] == bins
    row = env.position(run.row("lvdt_x", "measured"))
    for b in (0, bins // 3, bins - 1):
        chunk = x[b * spb : (b + 1) * spb]
        assert env.min[row, b] == pytest.approx(chunk.min(), abs=1e-5)
        assert env.max[row, b] == pytest.approx(chunk.max(), abs=1e-5)


def test_the_hold_is_found_at_the_profiles_speed(whole: ReplayedRun) -> None:
    """400 rpm at the drive's 150 rpm/s: the drum is there after 2.7 s and holds to the end."""
    run = whole
    holds = [h for h in run.holds if h.rpm > 100]
    assert len(holds) == 1
    hold = holds[0]
    assert hold.rpm == pytest.approx(400.0, rel=0.01)
    assert 2.6 <= hold.start_s <= 3.2
    assert hold.end_s == pytest.approx(5.5)
    # the tail is the hold's end (all of it here: shorter than the 5 s kept)
    assert hold.tail.n_samples == round((hold.end_s - hold.start_s) * run.sample_rate_hz)
    assert hold.tail.times_s()[-1] == pytest.approx(5.5 - 1.0 / run.sample_rate_hz)


def test_only_the_last_seconds_of_a_hold_are_kept(recording: Path) -> None:
    run = replay_run(recording, hold_capture_s=1.0, max_window_s=2.0, start_s=3.0)
    (hold,) = [h for h in run.holds if h.rpm > 100]
    assert hold.tail.n_samples == round(1.0 * run.sample_rate_hz)
    assert hold.tail.times_s()[-1] == pytest.approx(5.5 - 1.0 / run.sample_rate_hz)
    assert run.window is None  # 2.5 s asked, 2 s allowed: the envelope only
    assert run.window_s == (3.0, pytest.approx(5.5))


@pytest.mark.parametrize(
    ("start", "end", "message"),
    [
        (6.0, None, "outside the recording"),
        (3.0, 2.0, "must be after"),
        (5.49995, None, "holds 0 sample"),
    ],
)
def test_a_window_outside_the_recording_is_refused(
    recording: Path, start: float, end: float | None, message: str
) -> None:
    with pytest.raises(ReplayError, match=message):
        replay_run(recording, start_s=start, end_s=end)
