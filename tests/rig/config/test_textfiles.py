"""The one reader of a user's text files refuses what is no file of data, without blocking."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

from rig.config.textfiles import TextFileError, read_text
from rig.output_files import special_file
from tests.cli_support import run_cli


@pytest.fixture
def specials(tmp_path: Path) -> dict[str, Path]:
    pipe = tmp_path / "rig.toml"
    os.mkfifo(pipe)  # reading it would wait for a writer forever
    sock_path = tmp_path / "s.toml"
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(sock_path))
    server.close()  # the socket file stays
    return {
        "a named pipe (FIFO)": pipe,
        "a socket": sock_path,
        "a character device": Path(os.devnull),
    }


def test_a_pipe_a_device_or_a_socket_is_refused_at_once(specials: dict[str, Path]) -> None:
    for kind, path in specials.items():
        assert special_file(path) == kind
        with pytest.raises(TextFileError) as raised:
            read_text(path, "rig file")
        assert str(raised.value) == f"{path} is {kind}, not a rig file"
    assert special_file(Path(__file__)) is None and special_file("/no/such/file") is None


@pytest.mark.parametrize(
    "argv",
    [
        ("config", "check", "{f}"),
        ("acquire", "--fast", "--config", "{f}"),
        ("acquire", "--fast", "--profile", "{f}"),
        ("sim", "--params", "{f}"),
        ("info", "{f}"),
        ("export", "{f}"),
        ("recover", "{f}"),
        ("replay", "{f}"),
        ("plot", "{f}"),
        ("fit", "{f}"),
    ],
)
def test_every_command_refuses_a_named_pipe_in_one_line(
    specials: dict[str, Path], capsys: pytest.CaptureFixture[str], argv: tuple[str, ...]
) -> None:
    pipe = specials["a named pipe (FIFO)"]
    code, _, err = run_cli(capsys, *(word.format(f=pipe) for word in argv))
    assert code == 2 and err.count("\n") == 1 and str(pipe) in err, err
