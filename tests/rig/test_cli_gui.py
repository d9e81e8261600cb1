"""`hwm gui` before Qt starts: a machine with no screen is one clear line, never Qt's abort."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.cli import main
from rig.cli_support import CommandError
from rig.commands.gui import choose_display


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
