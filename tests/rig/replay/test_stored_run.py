"""A recorded run read from what the recording stores gives the figures a replay gives."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import h5py
import matplotlib
import numpy as np
import pytest

from recordings import Recording
from rig.cli.main import main
from rig.figures.run_figures import FIGURES
from rig.replay.capture import (
    SETPOINT_TRACE,
    SPEED_TRACE,
    ReplayedRun,
    SteadySpeed,
    replay_run,
)
from rig.replay.stored_run import NotStored, read_run, run_for_figures
from rig.session import SETPOINT_TRACE as SESSION_SETPOINT
from rig.session import SPEED_TRACE as SESSION_SPEED
from tests.rig.plot_support import make_recording, make_tdms

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("stored") / "run.h5")


WINDOWS = [
    pytest.param({}, id="whole run"),
    pytest.param({"start_s": 3.2, "end_s": 4.1}, id="short window"),
    pytest.param({"start_s": 1.0, "end_s": 5.0, "max_window_s": 2.0}, id="envelope window"),
    pytest.param({"hold_capture_s": 1.0}, id="short hold capture"),
]


def _assert_same_run(read: ReplayedRun, replayed: ReplayedRun) -> None:
    assert read.rows == replayed.rows
    assert read.window_s == replayed.window_s
    a, b = read.envelope, replayed.envelope
    assert (a.samples_per_bin, a.first_bin, a.rows) == (b.samples_per_bin, b.first_bin, b.rows)
    np.testing.assert_array_equal(a.min, b.min)
    np.testing.assert_array_equal(a.max, b.max)
    assert (read.window is None) == (replayed.window is None)
    if read.window is not None and replayed.window is not None:
        assert read.window.first_index == replayed.window.first_index
        np.testing.assert_array_equal(read.window.data, replayed.window.data)
    assert len(read.holds) == len(replayed.holds) >= 1
    for h, k in zip(read.holds, replayed.holds, strict=True):
        assert (h.start_s, h.end_s, h.rpm) == (k.start_s, k.end_s, k.rpm)
        assert h.tail.first_index == k.tail.first_index
        np.testing.assert_array_equal(h.tail.data, k.tail.data)
    assert read.run_up == replayed.run_up and read.run_up_recorded


@pytest.mark.parametrize("window", WINDOWS)
def test_the_stored_run_is_the_played_back_replays_number_for_number(
    recording: Path, window: dict[str, float]
) -> None:
    read = read_run(recording, **window)
    replayed = replay_run(recording, **window)
    assert read.origin == "recording" and replayed.origin == "replay"
    _assert_same_run(read, replayed)


def _figure_numbers(fig: Any) -> list[np.ndarray[Any, Any]]:
    """Every number a figure draws: each line's x and y, each filled band's outline."""
    out: list[np.ndarray[Any, Any]] = []
    for ax in fig.axes:
        for line in ax.get_lines():
            out += [np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)]
        for collection in ax.collections:
            out += [np.asarray(p.vertices, float) for p in collection.get_paths()]
    return out


@pytest.mark.parametrize("window", WINDOWS[:2])
def test_every_figure_draws_the_same_numbers_from_the_stored_run(
    recording: Path, window: dict[str, float]
) -> None:
    read = read_run(recording, **window)
    replayed = replay_run(recording, **window)
    drawn = 0
    for name, make, _ in FIGURES:
        a, b = make(read), make(replayed)
        assert (a is None) == (b is None), name
        if a is None or b is None:
            continue
        numbers_a, numbers_b = _figure_numbers(a), _figure_numbers(b)
        assert len(numbers_a) == len(numbers_b) > 0, name
        for x, y in zip(numbers_a, numbers_b, strict=True):
            np.testing.assert_array_equal(x, y, err_msg=name)
        assert a.get_suptitle() == b.get_suptitle(), name
        drawn += 1
    assert drawn >= 4


def test_the_stored_envelope_is_the_min_and_max_of_every_bin(recording: Path) -> None:
    """Against the samples themselves: the stored overview converted bin by bin is the
    extremes of the calibrated samples, the model's bins the extremes of its trace."""
    run = read_run(recording)
    env = run.envelope
    with Recording.open(recording) as rec:
        x = rec.read(units="engineering").channel("lvdt_x")
        model_y = rec.read_sim()["model_lvdt_y"]
    spb = env.samples_per_bin
    assert env.first_bin == 0 and env.min.shape[1] == -(-x.size // spb)
    measured = env.position(run.row("lvdt_x", "measured"))
    model = env.position(run.row("lvdt_y", "model"))
    for b in range(env.min.shape[1]):
        chunk = x[b * spb : (b + 1) * spb]
        assert env.min[measured, b] == pytest.approx(chunk.min(), abs=1e-9)
        assert env.max[measured, b] == pytest.approx(chunk.max(), abs=1e-9)
        chunk = model_y[b * spb : (b + 1) * spb]
        assert env.min[model, b] == chunk.min() and env.max[model, b] == chunk.max()
    with pytest.raises(KeyError):
        env.position(run.row("spring_left", "model"))  # not drawn at screen resolution


def test_the_stored_run_keeps_the_curve_the_recording_keeps(
    recording: Path, tmp_path: Path
) -> None:
    copy = tmp_path / "kept.h5"
    shutil.copyfile(recording, copy)
    with h5py.File(copy, "r+") as f:
        column = f["result/run_up/amplitude_y_model_mm"]
        marked = 10.0 + np.arange(column.shape[0])
        column[:] = marked
    run = read_run(copy)
    assert [p.amplitude_y_model_mm for p in run.run_up] == marked.tolist()


def _without_result(source: Path, out: Path) -> Path:
    shutil.copyfile(source, out)
    with h5py.File(out, "r+") as f:  # as a recording of format 1.0 is
        del f["result"]
        f.attrs["format_version"] = "1.0"
    return out


def _without_model_trace(source: Path, out: Path) -> Path:
    import json

    shutil.copyfile(source, out)
    with h5py.File(out, "r+") as f:  # as a run that did not record this trace
        del f["sim/model_lvdt_y"]
        names = [n for n in json.loads(f.attrs["sim_trace_names"]) if n != "model_lvdt_y"]
        f.attrs["sim_trace_names"] = json.dumps(names)
    return out


def _damaged_speed(source: Path, out: Path) -> Path:
    shutil.copyfile(source, out)
    with h5py.File(out, "r") as f:
        offset = f["sim/speed_rpm"].id.get_chunk_info(2).byte_offset
    with out.open("r+b") as f:
        f.seek(offset + 100)
        byte = f.read(1)[0]
        f.seek(offset + 100)
        f.write(bytes([byte ^ 0x08]))
    return out


@pytest.mark.parametrize(
    ("make", "because"),
    [
        (_without_result, "keeps no run-up curve"),
        (_without_model_trace, "no trace 'model_lvdt_y'"),
        (_damaged_speed, "cannot be read"),
    ],
)
def test_a_recording_that_lacks_something_is_replayed_and_says_why(
    recording: Path, tmp_path: Path, make: Any, because: str
) -> None:
    path = make(recording, tmp_path / "lacking.h5")
    with pytest.raises(NotStored, match=because):
        read_run(path)
    run = run_for_figures(path)
    assert run.origin == "replay" and because in run.replayed_because
    assert run.result is not None


def test_an_older_recording_is_drawn_from_a_replay_with_its_curve(
    recording: Path, tmp_path: Path
) -> None:
    """The fallback gives the figures a replay gives (the run-up curve computed again)."""
    old = _without_result(recording, tmp_path / "old.h5")
    run = run_for_figures(old)
    assert not run.run_up_recorded and run.result is not None
    assert run.run_up == run.result.run_up and len(run.run_up) >= 2
    stored = read_run(recording)
    assert [h.start_s for h in run.holds] == [h.start_s for h in stored.holds]
    np.testing.assert_array_equal(run.envelope.min, stored.envelope.min)


def test_a_tdms_file_is_replayed(recording: Path, tmp_path: Path) -> None:
    tdms = make_tdms(recording, tmp_path / "lab.tdms")
    with pytest.raises(NotStored, match="not an HDF5 recording"):
        read_run(tdms)
    run = run_for_figures(tdms)
    assert run.origin == "replay" and run.replayed_because == "not an HDF5 recording"
    assert len(run.holds) >= 1


def test_the_stored_run_takes_the_calibration_asked_for(recording: Path) -> None:
    """--calibration config: the rig file's datasheet values, as a replay would use."""
    read = read_run(recording, calibration="config", start_s=4.0, end_s=4.5)
    replayed = replay_run(recording, calibration="config", start_s=4.0, end_s=4.5)
    assert any("datasheet" in n for n in read.notices)
    assert read.notices == replayed.notices
    _assert_same_run(read, replayed)


def test_plot_json_says_what_the_figures_were_drawn_from(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    assert main(["plot", str(recording), "--out", str(tmp_path), "--json"]) == 0
    stored = json.loads(capsys.readouterr().out)
    assert stored["drawn_from"] == "recording" and stored["replayed_because"] == ""
    old = _without_result(recording, tmp_path / "old.h5")
    assert main(["plot", str(old), "--out", str(tmp_path), "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)
    assert replayed["drawn_from"] == "replay" and replayed["replay_ok"] is True
    assert "run-up" in replayed["replayed_because"]
    assert len(replayed["figures"]) == len(stored["figures"]) == 5


def test_the_trace_names_are_the_sessions() -> None:
    assert (SPEED_TRACE, SETPOINT_TRACE) == (SESSION_SPEED, SESSION_SETPOINT)


def test_steady_speed_finds_the_holds_of_a_known_profile() -> None:
    """Blocks of 100 samples: a ramp in 50 rpm steps, 800 samples at 400 rpm (with 0.5 rpm of
    noise, inside the 1 % / 2 rpm tolerance), a step to 420 rpm (outside it) held for 300
    samples, then the drum at rest. At least 300 samples make a hold: the two flats are
    holds, the ramp's steps are too short and the rest is too slow."""
    blocks = [np.full(100, 50.0 * k) for k in range(1, 8)]  # 50 … 350 rpm, each a new stretch
    blocks += [np.full(100, 400.0) + (k % 2) * 0.5 for k in range(8)]  # noise under 2 rpm
    blocks += [np.full(100, 420.0) for _ in range(3)]
    blocks += [np.zeros(100) for _ in range(5)]
    steady = SteadySpeed(300)
    holds = []
    for k, speeds in enumerate(blocks):
        ended, new = steady.follow(100 * k, speeds)
        assert new == (k < 8 or k in (15, 18)), k
        if ended is not None:
            holds.append(ended)
    last = steady.end()
    assert last is None  # the drum at rest: no hold
    assert [(h.start, h.end, h.rpm) for h in holds] == [(700, 1500, 400.0), (1500, 1800, 420.0)]


def test_a_stored_recording_is_drawn_without_compiling_the_model_a_replay_compiles_first(
    recording: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[str] = []
    monkeypatch.setattr(
        "rig.cli.model_compile.compile_model_first", lambda: calls.append("compile")
    )
    assert main(["plot", str(recording), "--out", str(tmp_path)]) == 0
    assert calls == []
    old = _without_result(recording, tmp_path / "old.h5")
    assert main(["plot", str(old), "--out", str(tmp_path)]) == 0
    assert calls == ["compile"]


def test_drawing_a_stored_recording_imports_neither_the_session_nor_the_model(
    recording: Path, tmp_path: Path
) -> None:
    import subprocess
    import sys

    code = (
        "import sys; from rig.cli.main import main; "
        f"assert main(['plot', {str(recording)!r}, '--out', {str(tmp_path)!r}]) == 0; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'numba' "
        "or m.startswith('rig.session') or m == 'sim.kernel'))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert done.stdout.strip().splitlines()[-1] == "[]"


def test_an_empty_stored_run_up_curve_is_the_runs_own_not_a_reason_to_replay(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A run that never ran up (a spin-down, a run at rest) stores a curve of no rows: that
    is its result, drawn as such (no run-up figure), not a file to replay."""
    copy = tmp_path / "flat.h5"
    shutil.copyfile(recording, copy)
    with h5py.File(copy, "r+") as f:
        group = f["result/run_up"]
        for name in list(group):
            dtype, attrs = group[name].dtype, dict(group[name].attrs)
            del group[name]
            group.create_dataset(name, shape=(0,), dtype=dtype)
            group[name].attrs.update(attrs)
    run = read_run(copy)
    assert run.origin == "recording" and run.run_up == ()
    assert main(["plot", str(copy), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "note: fewer than 2 speeds in the run-up: no run-up figure" in out
