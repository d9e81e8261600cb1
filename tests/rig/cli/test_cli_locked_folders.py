"""An output inside a folder the user cannot enter: one line and exit 2, never a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.cli_support import run_cli
from tests.locked_folder import unenterable
from tests.recordings.support import blocks, write


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (("acquire", "--device", "sim", "--fast", "--seconds", "1", "--out"), "--out"),
        (("export", "{rec}", "-o"), "-o"),
        (("fit", "{rec}", "--save"), "--save"),
        (("plot", "{rec}", "--out"), "--out"),
    ],
)
def test_an_output_in_a_folder_that_cannot_be_entered_is_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    argv: tuple[str, ...],
    option: str,
) -> None:
    recording = tmp_path / "run.h5"
    write(recording, blocks([500, 500]))
    locked = tmp_path / "locked"
    locked.mkdir()
    target = locked / "sub" / "out.file"
    words = [word.format(rec=recording) for word in argv]
    with unenterable(monkeypatch, locked):
        code, out, err = run_cli(capsys, *words, str(target))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"hwm {words[0]}: error: {option} {target}")
    assert f"cannot enter the folder {locked} (permission denied)" in err
