"""`hwm gui`'s start: the replay window's first frame waits for nothing of the live run, the
rig file or the model; the live window compiles the model first, as the other model commands
do."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import gui.app
import rig.cli.model_compile
from gui.replay_opening import LOADED_BEHIND_THE_OVERVIEW, LOADED_ON_PLAY
from rig.cli.main import main
from rig.user_input import CommandError
from tests.rig.plot_support import make_recording

ROOT = Path(__file__).resolve().parents[2]
# What opening a recording must not load before its first frame, and what it loads only behind
# the overview (gui/replay_opening.py says why).
HEAVY = LOADED_ON_PLAY
PLOTS = LOADED_BEHIND_THE_OVERVIEW

# `hwm gui --replay FILE` in a fresh interpreter, its event loop driven here so that what is
# loaded can be looked at when the overview and the first window are on screen.
_CHILD = """
import json, sys, time
import gui.app
import gui.replay_opening
heavy = {heavy!r}
plots = {plots!r}
seen = {{}}
loaded = lambda names: sorted(m for m in names if m in sys.modules)

class Watched(gui.replay_opening.OpeningWindow):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.picture.painted.connect(
            lambda: seen.setdefault("painted", loaded((*plots, *heavy))))

gui.replay_opening.OpeningWindow = Watched

def drive(app, make, screenshot, quit_after_s):
    window = make()
    window.show()
    loaded = lambda: sorted(m for m in heavy if m in sys.modules)
    window.overview_shown.connect(lambda: seen.setdefault("overview", loaded()))
    window.first_window_shown.connect(lambda: seen.setdefault("window", loaded()))
    deadline = time.monotonic() + 60.0
    while "window" not in seen and time.monotonic() < deadline:
        app.processEvents()
        time.sleep(0.001)
    window.shutdown()
    return 0

gui.app._show = drive
from rig.cli.main import main
code = main(["gui", "--replay", {path!r}])
print(json.dumps(dict(seen, code=code)))
"""


def test_the_replay_windows_first_frame_loads_nothing_of_the_live_run_or_the_model(
    tmp_path: Path,
) -> None:
    recording = make_recording(tmp_path / "run.h5")
    code = _CHILD.format(heavy=HEAVY, plots=PLOTS, path=str(recording))
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen["code"] == 0
    assert seen["painted"] == []  # the overview on screen before pyqtgraph is loaded
    assert seen["overview"] == []
    assert seen["window"] == []


def test_the_replay_window_opens_without_compiling_the_model(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    compiled: list[bool] = []
    monkeypatch.setattr(rig.cli.model_compile, "compile_model_first", lambda: compiled.append(True))
    opened: list[str] = []

    def run_replay(path: str, **_: object) -> int:
        opened.append(path)
        return 0

    monkeypatch.setattr(gui.app, "run_replay", run_replay)
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    recording = tmp_path / "run.h5"
    recording.write_bytes(b"")  # the window says what is wrong with a file, not the command
    assert main(["gui", "--replay", str(recording)]) == 0
    assert opened == [str(recording)]
    assert compiled == []


def test_the_live_window_compiles_the_model_before_it_opens(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def compile_first() -> bool:
        raise CommandError("compiled first")

    monkeypatch.setattr(rig.cli.model_compile, "compile_model_first", compile_first)
    monkeypatch.setattr(gui.app, "run_live", lambda *a, **k: pytest.fail("opened uncompiled"))
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    assert main(["gui"]) == 2


def test_a_bad_rig_file_for_a_replay_is_one_line_before_any_window(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(gui.app, "run_replay", lambda *a, **k: pytest.fail("window opened"))
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    recording = tmp_path / "run.h5"
    recording.write_bytes(b"")
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text("[device]\nsample_rate_hz = 'fast'\n", encoding="utf-8")
    assert main(["gui", "--replay", str(recording), "--config", str(rig_file)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith("hwm gui: error: ") and "sample_rate_hz" in err[0]


def test_the_screenshot_is_a_png_whatever_its_name_and_leaves_no_part_behind(
    qapp: object, tmp_path: Path, capsys: pytest.CaptureFixture[str], windows_rules: None
) -> None:
    """Under Windows' rules for files (tests/windows_rules.py), as on the lab's PC."""
    from PySide6.QtWidgets import QLabel, QMainWindow

    from tests.gui.conftest import deleted_at_the_end

    def make() -> QMainWindow:
        window = deleted_at_the_end(QMainWindow())
        window.setCentralWidget(QLabel("shown"))
        window.resize(200, 100)
        return window

    shot = tmp_path / "shot"  # no suffix for Qt to choose a format by: refused (exit 1) before
    assert gui.app._show(gui.app.application(), make, shot, 0.01) == 0
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capsys.readouterr().out.splitlines() == [str(shot)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shot"]


def test_a_screenshot_without_quit_after_is_taken_at_the_first_full_frame(
    qapp: object, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from PySide6.QtCore import QTimer, Signal
    from PySide6.QtWidgets import QLabel, QMainWindow

    from tests.gui.conftest import deleted_at_the_end

    class Drawing(QMainWindow):
        full_frame_drawn = Signal()

        def __init__(self) -> None:
            super().__init__()
            self.full_frame_s: float | None = None
            self.label = QLabel("drawing")
            self.setCentralWidget(self.label)
            self.resize(200, 100)
            QTimer.singleShot(50, self.draw)

        def draw(self) -> None:
            self.label.setText("full frame")
            self.full_frame_s = 0.05
            self.full_frame_drawn.emit()

    made: list[Drawing] = []

    def make() -> QMainWindow:
        made.append(deleted_at_the_end(Drawing()))
        return made[-1]

    shot = tmp_path / "shot.png"
    assert gui.app._show(gui.app.application(), make, shot, None) == 0
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capsys.readouterr().out.splitlines() == [str(shot)]
    assert made[0].label.text() == "full frame"  # the picture came after the frame, not before


def test_qts_notices_that_say_nothing_to_an_operator_are_not_printed(qapp: object) -> None:
    from PySide6.QtCore import qWarning

    messages = gui.app.QtMessages()
    messages.install()
    try:
        qWarning("This plugin does not support propagateSizeHints()")
    finally:
        messages.remove()
    assert messages.held == ["This plugin does not support propagateSizeHints()"]


def test_a_replay_of_a_file_that_cannot_be_read_exits_2_with_its_reason(
    tmp_path: Path, qapp: object, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not a recording at all")
    shot = tmp_path / "shot.png"
    argv = ["gui", "--replay", str(bad), "--screenshot", str(shot), "--quit-after", "0.2"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == f"hwm gui: error: {bad} is not an HDF5 file (it starts with b'not a re')\n"
    assert shot.exists()  # the window still showed the message, and was pictured
