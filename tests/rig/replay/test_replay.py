"""`hwm replay`: it keeps the recording's own calibration and says when it does not use what the
recording stores; a TDMS file, which has no rig file, replays with the bundled one."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from recordings import Recording
from recordings.format import CONFIG_DATASET
from rig.cli.main import main
from rig.config import default_config_path
from rig.replay.opening import ReplayError, open_replay
from tests.cli_support import cli_json, run_cli


@pytest.fixture(scope="module")
def tared_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, float]:
    """A short simulated run recorded after a tare of spring_right; its tared zero (V)."""
    base = tmp_path_factory.mktemp("tared")
    cal = ["--calibration-dir", str(base / "cal")]
    assert main(["calibrate", "tare", "--fast", "--seconds", "0.2", *cal]) == 0
    out = base / "tared.h5"
    argv = ["acquire", "--device", "sim", "--fast", "--rpm", "300", "--seconds", "1"]
    assert main([*argv, "--rate", "2000", "--out", str(out), *cal, "--json"]) == 0
    history = [
        json.loads(line) for line in (base / "cal" / "history.jsonl").read_text().splitlines()
    ]
    zero = next(e["offset_v"] for e in history if e["channel"] == "spring_right")
    # the cell's own zero (the tare keeps the ~162 N preload), distinct from the datasheet's 0 V
    assert 0.001 < abs(zero) < 0.05
    return out, zero


def test_replay_with_config_keeps_the_stored_calibration(
    tared_run: tuple[Path, float], tmp_path: Path
) -> None:
    out, zero = tared_run
    rig = tmp_path / "base.toml"
    shutil.copy(default_config_path(), rig)
    plan = open_replay(out, config_path=rig)
    try:
        assert not plan.config_from_recording and plan.calibration_from_recording
        assert plan.session.calibration.get("spring_right").offset_v == pytest.approx(zero)
        assert len(plan.notices) == 1 and f"--config {rig} given" in plan.notices[0]
    finally:
        plan.recording.close()
    plan = open_replay(out, config_path=rig, calibration="config")
    try:
        assert not plan.calibration_from_recording
        assert plan.session.calibration.get("spring_right").offset_v == 0.0
        assert any("--calibration config" in n for n in plan.notices)
    finally:
        plan.recording.close()
    plan = open_replay(out)  # the recording's own: no notice
    try:
        assert plan.config_from_recording and plan.calibration_from_recording
        assert plan.notices == ()
    finally:
        plan.recording.close()


def test_replay_cli_prints_the_notice_and_json_carries_it(
    tared_run: tuple[Path, float], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, _ = tared_run
    rig = tmp_path / "base.toml"
    shutil.copy(default_config_path(), rig)
    data = cli_json(capsys, "replay", str(out), "--config", str(rig), "--json")
    assert data["calibration_from_recording"] is True and data["config_from_recording"] is False
    assert len(data["notices"]) == 1
    code, text, _ = run_cli(capsys, "replay", str(out), "--config", str(rig))
    notes = [line for line in text.splitlines() if line.startswith("note: ")]
    assert code in (0, 1) and len(notes) == 1 and "stored rig file" in notes[0]
    plain = cli_json(capsys, "replay", str(out), "--json")
    assert plain["notices"] == []
    code, text, _ = run_cli(capsys, "replay", str(out), "--calibration", "config")
    assert "note: --calibration config" in text


def test_a_stored_rig_file_that_does_not_parse_is_said_and_the_calibration_kept(
    tared_run: tuple[Path, float], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source, zero = tared_run
    broken = tmp_path / "broken.h5"
    shutil.copy(source, broken)
    with h5py.File(broken, "r+") as f:
        del f[CONFIG_DATASET]
        f.create_dataset(
            CONFIG_DATASET, data="[device]\nsample_rate_hz = -1\n", dtype=h5py.string_dtype()
        )
    plan = open_replay(broken)
    try:
        assert not plan.config_from_recording and plan.calibration_from_recording
        assert plan.session.calibration.get("spring_right").offset_v == pytest.approx(zero)
        (notice,) = plan.notices
        assert notice.startswith("the stored rig file does not parse (")
        assert "sample_rate_hz" in notice and notice.endswith("using the bundled default rig file")
    finally:
        plan.recording.close()
    data = cli_json(capsys, "replay", str(broken), "--json")
    assert data["notices"] == [notice]


def test_a_tdms_file_has_no_stored_calibration_to_ask_for(
    tared_run: tuple[Path, float], tmp_path: Path
) -> None:
    import numpy as np
    from nptdms import ChannelObject, TdmsWriter

    from recordings import Recording

    source, _ = tared_run
    tdms = tmp_path / "t.tdms"
    with Recording.open(source) as rec, TdmsWriter(tdms) as writer:
        data = rec.read_indices(0, rec.n_samples)
        writer.write_segment(
            [
                ChannelObject(
                    "rig",
                    name,
                    np.asarray(row, dtype=np.float64),
                    properties={"wf_increment": 1.0 / rec.sample_rate_hz},
                )
                for name, row in zip(rec.channel_names, data, strict=True)
            ]
        )
    plan = open_replay(tdms)  # the rig file's datasheet, as documented: nothing to notice
    try:
        assert plan.notices == () and not plan.calibration_from_recording
    finally:
        plan.recording.close()
    with pytest.raises(ReplayError, match="stores no calibration"):
        open_replay(tdms, calibration="recording")
    with pytest.raises(ReplayError, match="calibration 'bogus'"):
        open_replay(tdms, calibration="bogus")  # type: ignore[arg-type]


def test_replay_a_tdms_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A TDMS file has no rig file, calibration or commanded speed: the bundled rig file's
    datasheet calibration gives the same volts → mm, and without the commanded speed the model
    only starts once the tub orbits, so it matches once both have settled at the hold."""
    from nptdms import ChannelObject, TdmsWriter

    out = tmp_path / "t.h5"
    cli_json(
        capsys,
        "acquire",
        "--device",
        "sim",
        "--fast",
        "--rpm",
        "500",
        "--seconds",
        "14",
        "--out",
        str(out),
        "--json",
    )
    tdms = tmp_path / "t.tdms"
    with Recording.open(out) as rec, TdmsWriter(tdms) as writer:
        data = rec.read_indices(0, rec.n_samples)
        writer.write_segment(
            [
                ChannelObject(
                    "rig",
                    name,
                    np.asarray(row, dtype=np.float64),
                    properties={"wf_increment": 1.0 / rec.sample_rate_hz},
                )
                for name, row in zip(rec.channel_names, data, strict=True)
            ]
        )
    from_h5 = cli_json(capsys, "replay", str(out), "--json")
    from_tdms = cli_json(capsys, "replay", str(tdms), "--json")
    assert from_tdms["config_from_recording"] is False
    assert from_tdms["samples_per_channel"] == 140_000
    for axis in ("x", "y"):
        assert from_tdms["amplitudes"][axis]["measured_mm"] == pytest.approx(
            from_h5["amplitudes"][axis]["measured_mm"], rel=1e-3
        )
        assert from_tdms["amplitudes"][axis]["model_mm"] == pytest.approx(
            from_h5["amplitudes"][axis]["model_mm"], rel=0.02
        )


def test_an_hdf5_recording_without_the_rig_files_channels_is_told_to_give_a_rig_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """It was told to give a channel map, which an HDF5 recording refuses ("not a TDMS
    file")."""
    from tests.recordings import support

    path = tmp_path / "three.h5"
    support.write(path, support.blocks([500] * 2))  # lvdt_x, lvdt_y, cell_spring_l
    assert main(["plot", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "has no channel 'spring_right' of the rig file" in err
    assert err.rstrip().endswith("give a rig file that names its channels (--config FILE)")
    assert "channel map" not in err
