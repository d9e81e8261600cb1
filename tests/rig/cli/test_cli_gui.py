"""`hwm gui` before Qt starts: a machine with no screen is one clear line, never Qt's abort."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.cli.commands.gui import choose_display
from rig.cli.main import main
from rig.user_input import CommandError


def test_no_screen_on_linux_is_a_clear_error_naming_the_screenshot_way_out() -> None:
    with pytest.raises(CommandError) as raised:
        choose_display({}, "linux", screenshot=False)
    assert raised.value.message == (
        "no screen to open the window on (neither DISPLAY nor WAYLAND_DISPLAY is set): run it "
        "on the desktop, or save a picture with --screenshot FILE --quit-after S"
    )


def test_a_screenshot_without_a_screen_is_drawn_offscreen() -> None:
    environ: dict[str, str] = {}
    choose_display(environ, "linux", screenshot=True)
    assert environ == {"QT_QPA_PLATFORM": "offscreen"}


@pytest.mark.parametrize(
    ("environ", "platform"),
    [
        ({"DISPLAY": ":0"}, "linux"),
        ({"WAYLAND_DISPLAY": "wayland-0"}, "linux"),
        ({"QT_QPA_PLATFORM": "xcb"}, "linux"),
        ({}, "win32"),
        ({}, "darwin"),
    ],
)
def test_a_screen_or_a_chosen_platform_is_left_as_it_is(
    environ: dict[str, str], platform: str
) -> None:
    before = dict(environ)
    choose_display(environ, platform, screenshot=False)
    assert environ == before


def test_hwm_gui_without_a_screen_exits_2_with_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["gui"]) == 2
    # A fresh checkout's first model compile may say so first; the error itself is one line.
    lines = capsys.readouterr().err.splitlines()
    assert [line for line in lines if "error" in line] == lines[-1:]
    assert lines[-1].startswith("hwm gui: error: no screen to open the window on")


@pytest.mark.parametrize(
    "live_options",
    [
        ["--rpm", "600"],
        ["--profile", "spin.toml"],
        ["--out", "new.h5"],
        ["--device", "sim"],
        ["--seconds", "10", "--operator", "A. Tester"],
        ["--seed", "3", "--notes", "n", "--calibration-dir", "cal"],
    ],
)
def test_live_run_options_with_a_replay_are_refused_by_name(
    live_options: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A replay plays the recording as it was made: a speed, a card or a file to record to
    given beside it would be silently ignored, so it is refused before any window opens."""
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    monkeypatch.chdir(tmp_path)
    recording = "run.h5"
    with open(recording, "wb") as handle:
        handle.write(b"\x89HDF\r\n\x1a\n")
    assert main(["gui", "--replay", recording, *live_options]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    named, _, reason = err.removeprefix("hwm gui: error: ").partition(": ")
    assert set(named.split(", ")) == {o for o in live_options if o.startswith("--")}
    assert reason.startswith("for a live run, not with --replay")


def test_a_tdms_channel_map_without_a_replay_is_refused(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    assert main(["gui", "--map", "lvdt_x=Dev1_ai0"]) == 2
    assert "--map names the channels of a TDMS file: give it with --replay FILE" in (
        capsys.readouterr().err
    )


def _no_window(monkeypatch: pytest.MonkeyPatch) -> None:
    import gui.app

    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    for name in ("run_live", "run_replay"):
        monkeypatch.setattr(gui.app, name, lambda *a, **k: pytest.fail("a window opened"))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--profile", "missing.toml"], "missing.toml: no such profile file"),
        (["--profile", "."], ".: is a folder, not a profile file"),
        (["--profile", "notes.txt"], "notes.txt:1: expected 'time_s,rpm'"),
        (["--rpm", "99999"], "must be a finite number from 0 to 5000"),
    ],
)
def test_a_live_runs_bad_choice_is_one_line_before_any_window(
    options: list[str],
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Given on the command line the run starts at once: a choice it cannot start with was said
    only inside the window (and a screenshot of it exited 0)."""
    _no_window(monkeypatch)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("hello\n", encoding="utf-8")
    assert main(["gui", *options]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hwm gui: error: ")
    assert message in err[0]


@pytest.mark.parametrize("option", ["--seconds", "--quit-after"])
def test_a_length_of_zero_is_refused(
    option: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """--quit-after 0 took the screenshot before anything was drawn; --seconds 0 was said at
    Start, in the window."""
    _no_window(monkeypatch)
    with pytest.raises(SystemExit) as exited:
        main(["gui", "--rpm", "600", option, "0"])
    assert exited.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-1].startswith(f"hwm gui: error: argument {option}: 0: must be > 0 s")


def test_a_folder_to_replay_is_one_line_before_any_window(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _no_window(monkeypatch)
    assert main(["gui", "--replay", str(tmp_path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [
        f"hwm gui: error: --replay {tmp_path} is a folder; give a recording (HDF5 or TDMS)"
    ]


@pytest.mark.parametrize(
    ("screenshot", "message"),
    [
        ("shots", "--screenshot shots is a folder; give a file name"),
        ("missing/shot.png", "--screenshot missing/shot.png: no such folder "),
        ("run.h5", "--screenshot run.h5 is run.h5, the file this command reads"),
        ("other.h5", "--screenshot other.h5 is a recording; a recording is never overwritten"),
    ],
)
def test_a_screenshot_that_cannot_be_written_is_refused_before_the_window_runs(
    screenshot: str,
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Said after the window had run for S seconds (exit 1), or a recording written over."""
    _no_window(monkeypatch)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "shots").mkdir()
    for name in ("run.h5", "other.h5"):
        (tmp_path / name).write_bytes(b"\x89HDF\r\n\x1a\n")
    argv = ["gui", "--replay", "run.h5", "--screenshot", screenshot, "--quit-after", "1"]
    assert main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hwm gui: error: ")
    assert message in err[0]
    assert (tmp_path / "other.h5").read_bytes() == b"\x89HDF\r\n\x1a\n"


def test_salvage_without_a_replay_is_refused(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _no_window(monkeypatch)
    assert main(["gui", "--salvage"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "hwm gui: error: --salvage opens a damaged recording: give it with --replay FILE"
    ]


def test_the_views_the_command_offers_are_the_windows() -> None:
    from gui.live_window import VIEWS
    from rig.cli.commands.gui import LIVE_VIEWS

    assert LIVE_VIEWS == VIEWS


def test_a_view_the_window_does_not_have_is_one_line_naming_those_it_has(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import gui.app

    monkeypatch.setattr(gui.app, "run_live", lambda *a, **k: pytest.fail("window opened"))
    with pytest.raises(SystemExit) as raised:
        main(["gui", "--view", "orbit", "--screenshot", "shot.png"])
    assert raised.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "Traceback" not in "\n".join(err)
    assert "--view: invalid choice: 'orbit' (choose from 'traces', 'revolutions')" in err[-1]


def test_the_window_opens_on_the_view_asked_for(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import gui.app
    import rig.cli.model_compile

    opened: list[str] = []
    monkeypatch.setattr(rig.cli.model_compile, "compile_model_first", lambda: True)
    monkeypatch.setattr(gui.app, "run_live", lambda *a, **k: opened.append(k["view"]) or 0)
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    assert main(["gui", "--view", "revolutions", "--calibration-dir", str(tmp_path)]) == 0
    assert main(["gui", "--calibration-dir", str(tmp_path)]) == 0
    assert opened == ["revolutions", "traces"]


def test_a_view_with_a_replay_is_refused_by_name(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    recording = tmp_path / "run.h5"
    recording.write_bytes(b"")
    assert main(["gui", "--replay", str(recording), "--view", "revolutions"]) == 2
    assert "--view: for a live run, not with --replay" in capsys.readouterr().err
