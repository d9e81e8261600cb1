"""`hwm plot`: the figures of a recording, their titles and axes, and bad input."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import numpy as np
import pytest

from rig.cli.main import main
from rig.figures.run_figures import (
    loadcell_figure,
    orbit_figure,
    runup_figure,
    spectrum_figure,
    time_figure,
)
from rig.replay.capture import ReplayedRun, replay_run
from tests.rig.plot_support import make_recording, make_tdms

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("plot") / "run.h5")


@pytest.fixture(scope="module")
def whole(recording: Path) -> ReplayedRun:
    return replay_run(recording)


def test_plot_writes_every_figure_and_prints_the_paths(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(recording), "--out", str(tmp_path / "figs")]) == 0
    printed = capsys.readouterr().out.split()
    names = ["time", "orbits", "loadcells", "runup", "spectrum"]
    expected = [str(tmp_path / "figs" / f"run-{n}.png") for n in names]
    assert printed == expected
    for path in expected:
        assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _texts(fig: object) -> str:
    from matplotlib.figure import Figure

    assert isinstance(fig, Figure)
    parts = [t.get_text() for t in fig.texts]
    if fig._suptitle is not None:
        parts.append(fig._suptitle.get_text())
    for ax in fig.axes:
        parts += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
    return "\n".join(parts)


def test_titles_name_the_file_the_window_and_simulated(recording: Path) -> None:
    run = replay_run(recording, start_s=4.0, end_s=5.5)
    for make in (time_figure, orbit_figure, loadcell_figure, runup_figure, spectrum_figure):
        text = _texts(make(run))
        assert "run.h5, 4.0–5.5 s" in text, make.__name__
        assert "SIMULATED" in text, make.__name__


def test_axes_are_in_engineering_units(whole: ReplayedRun) -> None:
    run = whole
    time_text = _texts(time_figure(run))
    assert "x (mm)" in time_text and "y (mm)" in time_text
    assert "speed (rpm)" in time_text and "time (s)" in time_text
    assert "(N)" in _texts(loadcell_figure(run))
    runup = _texts(runup_figure(run))
    assert "amplitude x (mm)" in runup and "(J)" in runup and "drum speed (rpm)" in runup
    assert "frequency (Hz)" in _texts(spectrum_figure(run))


def test_the_spectrum_marks_the_spin_order_at_the_hold_speed(whole: ReplayedRun) -> None:
    run = whole
    fig = spectrum_figure(run)
    assert fig is not None
    lines = [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() == ":"]
    assert lines, "no order lines"
    first_order = min(float(ln.get_xdata()[0]) for ln in lines)
    assert first_order == pytest.approx(400.0 / 60.0, rel=0.01)
    # the measured spectrum's peak sits at that order
    measured = fig.axes[0].get_lines()[0]
    f, a = measured.get_xdata(), measured.get_ydata()
    assert f[a.argmax()] == pytest.approx(400.0 / 60.0, abs=0.5)


def test_a_window_with_no_hold_says_which_figures_it_skipped(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(["plot", str(recording), "--out", str(tmp_path), "--start", "0", "--end", "0.5"]) == 0
    )
    out = capsys.readouterr().out
    assert "note: no steady hold in the window: no orbit figure" in out
    assert str(tmp_path / "run-time.png") in out


def test_a_tdms_file_is_plotted_with_the_bundled_rig_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A TDMS file has no tach: the speed comes from the orbit, which is there only once the
    # tub moves. The simulated rig's dampers hold the tub still early in the ramp, so the
    # estimate locks on later than the hold's start, and a 2 s steady hold needs a recording
    # a second longer than the module's.
    recording = make_recording(tmp_path / "run.h5", seconds=7.0)
    tdms = make_tdms(recording, tmp_path / "lab.tdms")
    assert main(["plot", str(tdms), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path / "lab-time.png") in out
    assert str(tmp_path / "lab-orbits.png") in out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--start", "3", "--end", "2"], "--end 2: must be after --start 3"),
        (["--start", "100"], "outside the recording"),
        # after the last sample (5.4999 s) but before the end, and between two samples
        (["--start", "5.49995"], "holds 0 sample(s) of the recording, at least 2 needed"),
        (["--start", "2", "--end", "2.00001"], "holds 1 sample(s)"),
    ],
)
def test_bad_windows_are_one_line_and_exit_2(
    recording: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    message: str,
) -> None:
    assert main(["plot", str(recording), "--out", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1


def test_a_missing_file_and_an_out_that_is_a_file_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(tmp_path / "nothing.h5")]) == 2
    assert "no such file" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["plot", str(tmp_path / "nothing.h5"), "--out", str(blocker)]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_an_out_folder_that_cannot_be_made_is_refused_before_the_work(
    recording: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import rig.replay.stored_run

    monkeypatch.setattr(
        rig.replay.stored_run, "run_for_figures", lambda *a, **k: pytest.fail("the run was drawn")
    )
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["plot", str(recording), "--out", str(blocker / "figures" / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{blocker} is a file, not a folder" in err
    # A read-only folder: entered, not written in (root writes everywhere: os.access says no).
    monkeypatch.setattr(os, "access", lambda path, mode: not mode & os.W_OK)
    assert main(["plot", str(recording), "--out", str(tmp_path / "new")]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"hwm plot: error: --out {tmp_path / 'new'}: no permission to write in the folder "
        f"{tmp_path}\n"
    )
    assert not (tmp_path / "new").exists()


def test_a_figure_never_overwrites_a_recording(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A recording that happens to bear a figure's name is left as it is: one line, exit 2.
    victim = tmp_path / f"{recording.stem}-time.png"
    victim.write_bytes(recording.read_bytes())
    assert main(["plot", str(recording), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a recording is never overwritten" in err
    assert victim.read_bytes() == recording.read_bytes()


def _lines(fig: object, panel: int) -> list[tuple[list[float], list[float]]]:
    from matplotlib.figure import Figure

    assert isinstance(fig, Figure)
    return [
        (list(map(float, line.get_xdata())), list(map(float, line.get_ydata())))  # type: ignore[arg-type]
        for line in fig.axes[panel].get_lines()
    ]


def test_the_run_up_figure_draws_the_curve_the_recording_keeps(
    recording: Path, tmp_path: Path
) -> None:
    import shutil

    import h5py

    copy = tmp_path / "kept.h5"
    shutil.copyfile(recording, copy)
    with h5py.File(copy, "r+") as f:
        column = f["result/run_up/amplitude_x_measured_mm"]
        marked = 1.0 + np.arange(column.shape[0])  # not what a replay would compute
        column[:] = marked
    run = replay_run(copy)
    assert run.run_up_recorded and len(run.run_up) >= 2
    assert [p.amplitude_x_measured_mm for p in run.run_up] == marked.tolist()
    assert run.result is not None
    assert run.run_up != run.result.run_up  # read from the file, not the replay's
    fig = runup_figure(run)
    (speeds, measured), (_, model) = _lines(fig, 0)
    assert speeds == [p.speed_rpm for p in run.run_up] and measured == marked.tolist()
    assert model == [p.amplitude_x_model_mm for p in run.run_up]
    assert "kept in the recording" in _texts(fig)


def test_a_recording_without_a_run_up_curve_draws_the_replays(
    recording: Path, tmp_path: Path
) -> None:
    import shutil

    import h5py

    old = tmp_path / "old.h5"
    shutil.copyfile(recording, old)
    with h5py.File(old, "r+") as f:  # as a recording of format 1.0 is
        del f["result"]
        f.attrs["format_version"] = "1.0"
    run = replay_run(old)
    assert not run.run_up_recorded and run.result is not None
    assert run.run_up == run.result.run_up and len(run.run_up) >= 2
    (speeds, _), _ = _lines(runup_figure(run), 0)
    assert speeds == [p.speed_rpm for p in run.result.run_up]
    assert "from the replay" in _texts(runup_figure(run))


def test_the_spectrum_labels_its_decades_in_plain_text() -> None:
    from rig.figures.spectrum_figure import _decade_label

    assert _decade_label(1e-3, 0) == "10\u207b\u00b3"
    assert _decade_label(1.0, 0) == "10\u2070"
    assert _decade_label(100.0, 0) == "10\u00b2"
    assert _decade_label(2e-3, 0) == ""  # not a decade: no label
    assert _decade_label(0.0, 0) == ""


def test_a_steady_speed_is_drawn_on_a_readable_span_without_an_offset(recording: Path) -> None:
    run = replay_run(recording, start_s=4.0, end_s=4.5)  # inside the 400 rpm hold
    speed_axes = time_figure(run).axes[2]
    low, high = speed_axes.get_ylim()
    assert high - low >= 20.0 and low < 400.0 < high
    assert not speed_axes.yaxis.get_major_formatter().get_useOffset()  # type: ignore[attr-defined]


def test_the_run_up_of_a_window_says_it_is_the_whole_runs(
    whole: ReplayedRun, recording: Path
) -> None:
    assert "whole run" not in _texts(runup_figure(whole))
    windowed = _texts(runup_figure(replay_run(recording, start_s=4.0, end_s=5.0)))
    assert "Run-up of the whole run, not the window's" in windowed
    assert "run.h5, 4.0–5.0 s" in windowed


def test_a_run_up_in_equal_steps_shows_its_top_speed(whole: ReplayedRun) -> None:
    import dataclasses

    from rig.figures.run_parts import main_hold
    from rig.replay.capture import SteadyHold

    tail = whole.holds[-1].tail
    steps = tuple(SteadyHold(10.0 * k, 10.0 * k + 8.0, 200.0 * (k + 1), tail) for k in range(4))
    longer_slow = (*steps, SteadyHold(40.0, 60.0, 90.0, tail))
    run = dataclasses.replace(whole, holds=steps, window_s=(0.0, 100.0))
    chosen = main_hold(run)
    assert chosen is not None and chosen.rpm == 800.0  # equal steps: the fastest
    run = dataclasses.replace(whole, holds=longer_slow, window_s=(0.0, 100.0))
    chosen = main_hold(run)
    assert chosen is not None and chosen.rpm == 90.0  # clearly the longest: that one


def test_a_file_without_the_drives_input_draws_no_setpoint_line(
    recording: Path, tmp_path: Path, whole: ReplayedRun
) -> None:
    tdms = make_tdms(recording, tmp_path / "lab.tdms")
    run = replay_run(tdms)
    assert not run.setpoint_recorded and whole.setpoint_recorded
    speed_axes = time_figure(run).axes[2]
    assert len(speed_axes.get_lines()) == 1  # the speed in use alone, no line at 0 rpm
    legend = speed_axes.get_legend()
    assert legend is not None
    assert "no drive input\nin the file" in [t.get_text() for t in legend.get_texts()]
    assert len(time_figure(whole).axes[2].get_lines()) == 2


def test_a_speed_drawn_from_columns_reaches_both_ends_of_a_ramp() -> None:
    from rig.figures.run_parts import speed_line

    t = np.arange(6) + 0.5  # columns of 1 s: at rest, a ramp 0 -> 800 over two columns, held
    lo = np.array([0.0, 0.0, 400.0, 800.0, 800.0, 800.0])
    hi = np.array([0.0, 400.0, 800.0, 800.0, 800.0, 800.0])
    xs, ys = speed_line(t, lo, hi)
    assert np.all(np.diff(xs) > 0)  # one line forward in time
    assert ys.min() == 0.0 and ys.max() == 800.0
    assert np.all(np.diff(ys) >= 0)  # a rising speed never drawn falling
    _, falling_ys = speed_line(t, lo[::-1], hi[::-1])
    assert np.all(np.diff(falling_ys) <= 0) and falling_ys[-1] == 0.0


def test_a_window_too_short_to_resolve_the_spin_draws_no_spectrum(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """50 ms on the run-up: one 20 Hz bin under the band's 30 Hz, drawn as a lone line."""
    argv = ["plot", str(recording), "--out", str(tmp_path), "--start", "2.0", "--end", "2.05"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "too short a stretch to resolve the spin" in out and "no spectrum" in out
    assert not (tmp_path / "run-spectrum.png").exists()
    assert (tmp_path / "run-time.png").exists()


def test_the_spin_marked_outside_a_hold_is_the_windows_median(recording: Path) -> None:
    fig = spectrum_figure(replay_run(recording, start_s=0.5, end_s=2.5))  # on the ramp
    assert fig is not None
    assert "1× median spin" in "\n".join(t.get_text() for t in fig.axes[0].texts)


def test_a_cut_recording_is_plotted_with_salvage_as_its_error_says(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The error named --salvage, which `hwm plot` did not have; given, the run-up curve the
    cut file keeps could not be read and the command ended in a traceback."""
    cut = tmp_path / "cut.h5"
    data = recording.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    assert main(["plot", str(cut), "--out", str(tmp_path)]) == 2
    assert "can be read with salvage (--salvage)" in capsys.readouterr().err
    assert main(["plot", str(cut), "--out", str(tmp_path), "--salvage"]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path / "cut-time.png") in out
    assert (tmp_path / "cut-time.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_spectrum_at_rest_marks_no_spin_order_and_says_so(tmp_path: Path) -> None:
    """Its title named 1×, 2×, 3× the spin as dotted lines, and none was drawn."""
    rest = tmp_path / "rest.h5"
    argv = ["acquire", "--device", "sim", "--fast", "--rpm", "0", "--seconds", "1.5"]
    assert main([*argv, "--seed", "3", "--out", str(rest), "--json"]) == 0
    fig = spectrum_figure(replay_run(rest))
    assert fig is not None
    assert not [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() == ":"]
    text = _texts(fig)
    assert "the drum at rest: no spin order" in text and "dotted" not in text
