"""`hwm` writes what it prints whatever the console's code page: a cp1252 console redirected to a
file (Windows' default in western Europe) gets UTF-8, never a UnicodeEncodeError on "θ"."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rig.cli.console_text import make_safe
from rig.cli.main import main
from rig.config import default_config_path

ROOT = Path(__file__).resolve().parents[3]


class _Terminal(io.TextIOWrapper):
    def isatty(self) -> bool:
        return True


def test_config_check_redirected_from_a_cp1252_console_writes_utf8() -> None:
    env = {**os.environ, "PYTHONIOENCODING": "cp1252", "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "rig.cli", "config", "check", str(default_config_path())],
        capture_output=True,
        env=env,
        cwd=ROOT,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr.decode("utf-8", "replace")
    assert "θ".encode() in done.stdout  # the bundled rig file's angles, in UTF-8
    done.stdout.decode("utf-8")  # and all of it UTF-8


def test_config_check_into_a_cp1252_stream_in_process(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    raw = io.BytesIO()
    stream = io.TextIOWrapper(raw, encoding="cp1252", errors="strict")
    monkeypatch.setattr(sys, "stdout", stream)
    assert main(["config", "check", str(default_config_path())]) == 0
    stream.flush()
    assert "θ" in raw.getvalue().decode("utf-8")


def test_a_terminal_keeps_its_code_page_and_replaces_what_it_cannot_show() -> None:
    raw = io.BytesIO()
    terminal = _Terminal(raw, encoding="cp1252", errors="strict")
    make_safe(terminal)
    terminal.write("θD = 33°\n")
    terminal.flush()
    assert raw.getvalue() == "?D = 33°\n".encode("cp1252")


def test_a_utf8_stream_is_left_utf8_and_a_name_that_is_not_utf8_cannot_end_the_command() -> None:
    raw = io.BytesIO()
    stream = io.TextIOWrapper(raw, encoding="utf-8", errors="strict")
    make_safe(stream)
    stream.write("run-\udcff.h5 θ\n")  # a file name with a byte that is not UTF-8 (Linux)
    stream.flush()
    assert raw.getvalue() == "run-?.h5 θ\n".encode()
    stderr_like = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", errors="backslashreplace")
    make_safe(stderr_like)
    assert stderr_like.errors == "backslashreplace"  # it cannot raise already: kept
