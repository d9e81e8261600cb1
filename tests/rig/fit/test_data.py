"""A fit's input holds the samples and the nominal model, never the simulated card's truth."""

from __future__ import annotations

import dataclasses
import shutil
import tomllib
import typing
from pathlib import Path

import h5py
import numpy as np
import pytest

from recordings.format import CONFIG_DATASET, SIM_GROUP
from rig.config import as_dict, load_config, to_toml
from rig.fit import (
    FitChannel,
    FitInputError,
    FitOptions,
    FitRecording,
    fit,
    load_recording,
    nominal_rig_text,
)
from sim import RigParameters
from tests.rig.fit.conftest import TRUTH_A


def test_the_fit_input_type_has_only_samples_speed_channels_and_the_nominal_model() -> None:
    hints = typing.get_type_hints(FitRecording)
    assert set(hints) == {
        "name",
        "times_s",
        "speed_rad_s",
        "channels",
        "nominal",
        "speed_source",
        "samples_averaged",
    }
    assert hints["nominal"] is RigParameters  # one model: the nominal; no room for a second
    assert set(typing.get_type_hints(FitChannel)) == {"name", "role", "index", "values"}


def test_the_nominal_model_is_the_rig_files_model_not_the_simulated_truth(
    recording_a: Path,
) -> None:
    loaded = load_recording(recording_a)
    assert loaded.nominal == load_config().model
    assert loaded.nominal.unbalance_radius_m == 0.25 != TRUTH_A[0]
    assert [c.role for c in loaded.channels] == [
        "x",
        "y",
        "spring",
        "spring",
        "damper",
        "damper",
        "damper",
    ]
    assert loaded.speed_source == "recorded"


def _with_stored_simulated(source: Path, target: Path, simulated_toml: str) -> Path:
    """A copy of ``source`` whose stored rig file has another [simulated] table."""
    shutil.copy(source, target)
    with h5py.File(target, "r+") as f:
        text = f[CONFIG_DATASET][()].decode()
        data = tomllib.loads(text)
        data.pop("simulated")
        del f[CONFIG_DATASET]
        new = to_toml(data) + "\n" + simulated_toml
        f.create_dataset(CONFIG_DATASET, data=new, dtype=h5py.string_dtype())
    return target


def test_another_or_a_broken_simulated_table_changes_nothing_in_the_fit(
    recording_a: Path, tmp_path: Path
) -> None:
    other = _with_stored_simulated(
        recording_a,
        tmp_path / "other.h5",
        "[simulated]\nunbalance_radius_factor = 3.0\ndamper_law_factor = 0.2\nseed = 9\n",
    )
    broken = _with_stored_simulated(
        recording_a, tmp_path / "broken.h5", "[simulated]\nunbalance_radius_factor = -1\n"
    )
    original = load_recording(recording_a)
    options = FitOptions(prediction=False)
    reference = fit([original], options)
    for copy in (other, broken):
        loaded = load_recording(copy)
        assert loaded.nominal == original.nominal
        np.testing.assert_array_equal(loaded.speed_rad_s, original.speed_rad_s)
        for a, b in zip(loaded.channels, original.channels, strict=True):
            np.testing.assert_array_equal(a.values, b.values)
        result = fit([loaded], options)
        assert [p.value for p in result.parameters] == [p.value for p in reference.parameters]


def test_nominal_rig_text_drops_the_simulated_table_and_keeps_the_rest() -> None:
    data = as_dict(load_config())
    text = nominal_rig_text(to_toml(data))
    parsed = tomllib.loads(text)
    assert "simulated" not in parsed
    assert parsed["model"] == tomllib.loads(to_toml(data))["model"]
    assert parsed["channels"].keys() == data["channels"].keys()


def test_a_recording_without_its_speed_trace_has_the_speed_from_the_orbit(
    recording_a: Path, tmp_path: Path
) -> None:
    copy = tmp_path / "no-speed.h5"
    shutil.copy(recording_a, copy)
    with h5py.File(copy, "r+") as f:
        sim = f[SIM_GROUP]
        del sim["speed_rpm"]
    loaded = load_recording(copy)
    assert loaded.speed_source == "orbit"
    recorded = load_recording(recording_a)
    steady = (recorded.times_s > 6.0) & (recorded.times_s < 8.0)
    np.testing.assert_allclose(loaded.speed_rad_s[steady], recorded.speed_rad_s[steady], rtol=0.01)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: d / "missing.h5", "no such file"),
        (lambda d: _write(d / "text.h5", "not a recording"), "text.h5"),
    ],
)
def test_a_file_that_is_not_a_recording_is_refused_by_name(
    tmp_path: Path, make: typing.Callable[[Path], Path], message: str
) -> None:
    with pytest.raises(FitInputError, match=message):
        load_recording(make(tmp_path))


def test_a_rig_file_without_the_lvdts_is_refused(recording_a: Path, tmp_path: Path) -> None:
    data = as_dict(load_config())
    for name in ("lvdt_x", "lvdt_y"):
        del data["channels"][name]
    data["alarms"] = [a for a in data["alarms"] if not a["quantity"].startswith("lvdt")]
    rig = _write(tmp_path / "rig.toml", to_toml(data))
    with pytest.raises(FitInputError, match="needs both LVDTs"):
        load_recording(recording_a, config_path=rig)


def test_a_bad_rig_file_is_named_with_its_error(recording_a: Path, tmp_path: Path) -> None:
    rig = _write(tmp_path / "rig.toml", "[device]\nsample_rate_hz = -1\n")
    with pytest.raises(FitInputError, match=r"rig.toml.*sample_rate_hz"):
        load_recording(recording_a, config_path=rig)


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_the_input_is_frozen(recording_a: Path) -> None:
    loaded = load_recording(recording_a)
    with pytest.raises(dataclasses.FrozenInstanceError):
        loaded.nominal = RigParameters(unbalance_radius_m=TRUTH_A[0])  # type: ignore[misc]


def _as_tdms(recording: Path, target: Path) -> dict[str, str]:
    """The recording's volts as a logger's TDMS file (channels Dev1_ai0…, no speed trace);
    returns the channel map rig name → TDMS name."""
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    from recordings import Recording

    with Recording.open(recording) as rec:
        volts = rec.read_indices(0, rec.n_samples)
        names = rec.channel_names
        props = {"wf_increment": 1.0 / rec.sample_rate_hz}
    tdms_names = [f"Dev1_ai{i}" for i in range(len(names))]
    with TdmsWriter(target) as writer:
        writer.write_segment(
            [
                GroupObject("Analog", properties={}),
                *[
                    ChannelObject("Analog", tdms, row, properties=props)
                    for tdms, row in zip(tdms_names, volts, strict=True)
                ],
            ]
        )
    return dict(zip(names, tdms_names, strict=True))


def test_a_tdms_file_is_fitted_with_the_rig_files_calibration_and_the_orbit_speed(
    recording_a: Path, tmp_path: Path
) -> None:
    tdms = tmp_path / "logger.tdms"
    channel_map = _as_tdms(recording_a, tdms)
    with pytest.raises(FitInputError, match="--map"):
        load_recording(tdms)
    loaded = load_recording(tdms, channel_map=channel_map)
    assert loaded.speed_source == "orbit"
    assert loaded.nominal == load_config().model
    result = fit([loaded], FitOptions(prediction=False))
    assert result.determined, result.message
    assert result.value("unbalance_radius_m") == pytest.approx(TRUTH_A[0], rel=0.02)
    assert result.value("damper_law_scale") == pytest.approx(TRUTH_A[1], rel=0.03)


def test_fit_of_recordings_of_different_nominal_models_is_refused(recording_a: Path) -> None:
    loaded = load_recording(recording_a)
    other = dataclasses.replace(
        loaded, nominal=dataclasses.replace(loaded.nominal, unbalance_radius_m=0.3)
    )
    with pytest.raises(FitInputError, match="nominal unbalance_radius_m"):
        fit([loaded, other])
