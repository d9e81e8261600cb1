"""A replay that plays the recording's model traces back: the figures of a live replay, and
the live model whenever the file does not hold those traces."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pytest

from rig.analysis.revolution import RevolutionFigures
from rig.cli.main import main
from rig.config import default_config_path
from rig.replay.opening import PLAYBACK_BLOCK_S, ReplayPlan, open_replay
from rig.session import RunResult
from rig.session.context import BlockContext, Report
from rig.session.model import ModelStage
from rig.session.playback import PlaybackModelStage, PlaybackSpeedStage
from tests.rig.plot_support import assert_figures_close, make_recording, make_tdms


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("playback") / "run.h5", rpm=600.0, seconds=6.0)


def _replayed(path: Path, *, playback: bool) -> tuple[RunResult, list[RevolutionFigures], float]:
    plan = open_replay(path, playback=playback)
    try:
        result = plan.session.run()
        model_time = plan.session.model.time_s
    finally:
        plan.recording.close()
    return result, list(plan.session.comparison.revolutions), model_time


def test_played_back_revolutions_and_summary_are_hwm_replays(recording: Path) -> None:
    live, live_revs, live_model_time = _replayed(recording, playback=False)
    played, played_revs, played_model_time = _replayed(recording, playback=True)
    assert live.ok and played.ok
    assert live_model_time > 5.0  # the live replay integrated the model ...
    assert played_model_time == 0.0  # ... the played-back one did not
    assert len(live_revs) > 30
    assert len(played_revs) == len(live_revs) == played.revolutions
    for a, b in zip(played_revs, live_revs, strict=True):
        assert_figures_close(a, b)
    assert played.summary is not None and live.summary is not None
    assert_figures_close(played.summary, live.summary)


def _block_sizes(path: Path, *, playback: bool) -> tuple[object, list[int]]:
    plan = open_replay(path, playback=playback)
    sizes: list[int] = []
    stage = plan.session.model_stage
    process = stage.process

    def counting(block: BlockContext) -> Sequence[Report]:
        sizes.append(block.n)
        return process(block)

    stage.process = counting  # type: ignore[method-assign]
    try:
        assert plan.session.run().ok
    finally:
        plan.recording.close()
    return plan, sizes


def test_a_played_back_replay_reads_large_blocks_through_the_playback_stages(
    recording: Path,
) -> None:
    plan, sizes = _block_sizes(recording, playback=True)
    assert isinstance(plan, ReplayPlan)
    assert plan.live_model_because == ""
    assert isinstance(plan.session.model_stage, PlaybackModelStage)
    assert isinstance(plan.session.speed, PlaybackSpeedStage)
    assert sizes[:-1] == [round(PLAYBACK_BLOCK_S * 10_000)] * (len(sizes) - 1)
    assert sum(sizes) == 60_000


def test_without_playback_the_replay_is_the_live_one(recording: Path) -> None:
    plan, sizes = _block_sizes(recording, playback=False)
    assert isinstance(plan, ReplayPlan)
    assert type(plan.session.model_stage) is ModelStage
    assert set(sizes) == {plan.session.config.samples_per_block}


def test_a_tdms_file_falls_back_to_the_live_model(recording: Path, tmp_path: Path) -> None:
    tdms = make_tdms(recording, tmp_path / "lab.tdms")
    plan = open_replay(tdms, playback=True)
    try:
        assert plan.live_model_because == "not an HDF5 recording"
        assert type(plan.session.model_stage) is ModelStage
        result = plan.session.run()
    finally:
        plan.recording.close()
    assert result.ok and result.revolutions > 0
    assert plan.session.model.time_s > 2.0


def test_a_recording_without_model_traces_falls_back_to_the_live_model(
    recording: Path, tmp_path: Path
) -> None:
    text = (
        default_config_path()
        .read_text()
        .replace("[session]\n", "[session]\nrecord_model = false\n", 1)
    )
    rig = tmp_path / "rig.toml"
    rig.write_text(text)
    bare = tmp_path / "bare.h5"
    command = ["acquire", "--device", "sim", "--fast", "--rpm", "600", "--seconds", "4"]
    code = main([*command, "--seed", "3", "--config", str(rig), "--out", str(bare), "--json"])
    assert code == 0
    plan = open_replay(bare, playback=True)
    try:
        assert "holds no model trace" in plan.live_model_because
        assert type(plan.session.model_stage) is ModelStage
        result = plan.session.run()
    finally:
        plan.recording.close()
    assert result.ok and result.revolutions > 0
    assert plan.session.model.time_s > 3.0


def test_the_model_angle_is_stored_in_float64_the_other_traces_in_float32(
    recording: Path,
) -> None:
    """Format 1.3: the model's drum angle keeps the live run's float64 (most of its values are
    not float32 numbers); every other trace is float32 as before."""
    import h5py
    import numpy as np

    with h5py.File(recording, "r") as f:
        assert f.attrs["format_version"] == "1.3"
        sim = f["sim"]
        assert sim["model_angle_rad"].dtype == np.float64
        assert {sim[n].dtype for n in sim if n != "model_angle_rad"} == {np.dtype(np.float32)}
        angle = sim["model_angle_rad"][()]
    moving = angle[np.isfinite(angle) & (angle > 0)]
    assert moving.size > 1000
    assert np.mean(moving.astype(np.float32).astype(np.float64) != moving) > 0.9


def test_a_file_of_format_1_2_with_its_float32_angle_still_plays_back(
    recording: Path, tmp_path: Path
) -> None:
    """An older file's angle (float32, format 1.2) is read and played back: the same
    revolutions as the float64 angle of the same run, within float32 rounding."""
    import shutil

    import h5py
    import numpy as np

    older = tmp_path / "format-1.2.h5"
    shutil.copy(recording, older)
    with h5py.File(older, "r+") as f:
        angle = f["sim/model_angle_rad"][()]
        del f["sim/model_angle_rad"]
        f["sim"].create_dataset(
            "model_angle_rad", data=angle.astype(np.float32), maxshape=(None,), chunks=(4096,)
        )
        del f["result/holds"], f["result/holds_stored"]
        f.attrs["format_version"] = "1.2"
    _, new_revs, _ = _replayed(recording, playback=True)
    old, old_revs, model_time = _replayed(older, playback=True)
    assert old.ok and model_time == 0.0  # played back, not integrated
    assert len(old_revs) == len(new_revs) > 30
    for a, b in zip(old_revs, new_revs, strict=True):
        assert_figures_close(a, b)


def test_a_recovered_copy_keeps_the_model_angle_in_float64(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`hwm recover` of a file left unclosed copies each model trace in its own type: the
    float64 drum angle bit for bit, not narrowed to float32."""
    import shutil

    import h5py
    import numpy as np

    unclosed = tmp_path / "unclosed.h5"
    shutil.copy(recording, unclosed)
    with h5py.File(unclosed, "r+") as f:
        f["complete"][()] = 0
        want = {name: f["sim"][name][()] for name in f["sim"]}
    copy = tmp_path / "copy.h5"
    assert main(["recover", str(unclosed), "-o", str(copy)]) == 0
    capsys.readouterr()
    with h5py.File(copy, "r") as f:
        assert set(f["sim"]) == set(want)
        for name, values in want.items():
            assert f["sim"][name].dtype == values.dtype, name
            np.testing.assert_array_equal(f["sim"][name][()], values)
        assert f["sim/model_angle_rad"].dtype == np.float64
