"""`hwm fit`: its output, exit codes, and a saved rig file that makes the comparison agree."""

from __future__ import annotations

import contextlib
import shutil
import tomllib
from pathlib import Path
from typing import Any

import pytest

from recordings import Recording
from rig.cli.main import main
from tests.cli_support import run_cli, run_cli_json
from tests.platforms import WINDOWS
from tests.rig.fit.conftest import FAST_RATE_HZ, TRUTH_A, _fast
from tests.rig.fit.simulated_runs import record, rig_data
from tests.windows_rules import windows_rules


def _json(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict[str, Any]]:
    """`hwm ARGS --json`: (exit code, the JSON it printed)."""
    code, data = run_cli_json(capsys, *args, "--json")
    return code, data


@pytest.fixture(scope="module")
def ramp_only(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run that ramps to 600 rpm and stops 1 s later: no hold to fit."""
    profile = ((0.0, 4.0, 5.0), (0.0, 600.0, 600.0))
    data = _fast(rig_data(*TRUTH_A, profile=profile, rate_hz=FAST_RATE_HZ, seed=2))
    return record(data, tmp_path_factory.mktemp("ramp") / "ramp.h5")


def test_json_has_the_documented_shape_and_a_determined_fit_exits_0(
    capsys: pytest.CaptureFixture[str], recording_a: Path
) -> None:
    code, data = _json(capsys, "fit", str(recording_a))
    assert code == 0
    assert {"parameters", "correlation", "holds", "prediction", "determined", "message"} <= set(
        data
    )
    assert list(data["parameters"]) == ["unbalance_radius_m", "damper_law_scale"]
    for entry in data["parameters"].values():
        assert set(entry) == {"value", "uncertainty", "nominal"}
    assert data["parameters"]["unbalance_radius_m"]["value"] == pytest.approx(TRUTH_A[0], rel=0.02)
    assert data["parameters"]["damper_law_scale"]["value"] == pytest.approx(TRUTH_A[1], rel=0.03)
    assert data["determined"] is True
    assert len(data["correlation"]) == 2 and len(data["correlation"][0]) == 2
    assert [round(h["speed_rpm"]) for h in data["holds"]] == [600, 800]
    assert data["spin_up"] and all(250 <= b["speed_rpm"] < 800 for b in data["spin_up"])
    for h in data["holds"] + data["spin_up"]:
        assert {"speed_rpm", "residual_before_pct", "residual_after_pct"} <= set(h)
        assert h["residual_after_pct"] < h["residual_before_pct"] / 5
    assert data["prediction"]["available"] is True
    assert len(data["prediction"]["holds"]) == 2


def test_text_output_lists_values_correlation_holds_and_prediction(
    capsys: pytest.CaptureFixture[str], recording_a: Path
) -> None:
    code, out, _ = run_cli(capsys, "fit", str(recording_a), "--params", "unbalance_radius_m")
    assert code == 0
    assert "unbalance_radius_m" in out and "± 1σ" in out
    assert "hold" in out and "600 rpm" in out and "800 rpm" in out
    assert "predicted" in out and "determined:" in out


def test_an_undetermined_fit_exits_1_with_the_reason_and_saves_nothing(
    capsys: pytest.CaptureFixture[str], ramp_only: Path, tmp_path: Path
) -> None:
    saved = tmp_path / "fitted.toml"
    code, data = _json(capsys, "fit", str(ramp_only), "--save", str(saved))
    assert code == 1
    assert data["determined"] is False and "no steady hold" in data["message"]
    assert all(p["value"] is None for p in data["parameters"].values())
    assert not saved.exists()
    code, out, _ = run_cli(capsys, "fit", str(ramp_only))
    assert code == 1 and "NOT DETERMINED: no steady hold" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--params", "radius"], "not a fit parameter"),
        (["--params", "tub_mass_kg,tub_mass_kg"], "given twice"),
        (["--config", "/nonexistent/rig.toml"], "no such rig file"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], recording_a: Path, args: list[str], message: str
) -> None:
    code, out, err = run_cli(capsys, "fit", str(recording_a), *args)
    assert code == 2 and out == ""
    assert message in err and len(err.strip().splitlines()) == 1


def test_bad_files_are_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    text = tmp_path / "notes.h5"
    text.write_text("not a recording", encoding="utf-8")
    for path, message in ((tmp_path / "missing.h5", "no such file"), (text, "notes.h5")):
        code, _, err = run_cli(capsys, "fit", str(path))
        assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_save_refuses_to_overwrite_without_force_and_never_a_recording(
    capsys: pytest.CaptureFixture[str], recording_a: Path, tmp_path: Path
) -> None:
    existing = tmp_path / "rig.toml"
    existing.write_text("# mine\n", encoding="utf-8")
    code, _, err = run_cli(capsys, "fit", str(recording_a), "--save", str(existing))
    assert code == 2 and "--force" in err
    assert existing.read_text(encoding="utf-8") == "# mine\n"
    code, _, err = run_cli(capsys, "fit", str(recording_a), "--save", str(recording_a), "--force")
    assert code == 2 and "reads" in err
    with Recording.open(recording_a) as rec:
        assert rec.n_samples > 0


@pytest.fixture(scope="module")
def saved_rig(recording_a: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`hwm fit --save`, under Windows' rules for files (tests/windows_rules.py) off Windows."""
    target = tmp_path_factory.mktemp("saved") / "fitted.toml"
    with windows_rules() if not WINDOWS else contextlib.nullcontext():
        assert main(["fit", str(recording_a), "--save", str(target)]) == 0
    return target


def test_the_saved_rig_file_has_the_fitted_model_and_says_where_from(
    saved_rig: Path, recording_a: Path
) -> None:
    text = saved_rig.read_text(encoding="utf-8")
    assert text.startswith("# hwm-rig rig file: [model] fitted by `hwm fit` on ")
    assert str(recording_a) in text.splitlines()[1]
    data = tomllib.loads(text)
    assert data["model"]["unbalance_radius_m"] == pytest.approx(TRUTH_A[0], rel=0.02)
    assert data["model"]["damper_law"]["c1"] == pytest.approx(40.734 * TRUTH_A[1], rel=0.03)
    with Recording.open(recording_a) as rec:
        stored = tomllib.loads(rec.metadata.config_text)
    # The rest of the rig is the recording's own: the same card, channels and simulated rig.
    for table in ("device", "channels", "simulated", "profile"):
        assert data[table] == stored[table]


def _orbit_error(capsys: pytest.CaptureFixture[str], *args: str) -> float:
    code, data = _json(capsys, *args)
    assert code == 0
    return float(data["summary"]["orbit_error_pct"])


def test_replay_with_the_saved_rig_file_agrees_better(
    capsys: pytest.CaptureFixture[str], saved_rig: Path, recording_a: Path
) -> None:
    nominal = _orbit_error(capsys, "replay", str(recording_a))
    fitted = _orbit_error(capsys, "replay", str(recording_a), "--config", str(saved_rig))
    assert fitted < nominal / 4


def test_acquire_with_the_saved_rig_file_agrees_better(
    capsys: pytest.CaptureFixture[str],
    saved_rig: Path,
    recording_a: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("HWM_CALIBRATION_DIR", str(tmp_path / "calibration"))
    original = tmp_path / "original.toml"
    with Recording.open(recording_a) as rec:
        original.write_text(rec.metadata.config_text, encoding="utf-8")
    errors = []
    for rig in (original, saved_rig):
        out = tmp_path / f"{rig.stem}.h5"
        args = ("acquire", "--config", str(rig), "--fast", "--seconds", "9", "--out", str(out))
        errors.append(_orbit_error(capsys, *args, "--seed", "4"))
        shutil.rmtree(tmp_path / "calibration", ignore_errors=True)
    assert errors[1] < errors[0] / 4


def test_a_tdms_file_needs_its_channels_mapped(
    capsys: pytest.CaptureFixture[str], recording_a: Path, tmp_path: Path
) -> None:
    from tests.rig.fit.test_data import _as_tdms

    tdms = tmp_path / "logger.tdms"
    channel_map = _as_tdms(recording_a, tdms)
    code, _, err = run_cli(capsys, "fit", str(tdms))
    assert code == 2 and "--map" in err
    maps = [f"--map={name}={channel}" for name, channel in channel_map.items()]
    code, data = _json(capsys, "fit", str(tdms), *maps)
    assert code == 0, data["message"]
    assert data["parameters"]["unbalance_radius_m"]["value"] == pytest.approx(TRUTH_A[0], rel=0.02)
