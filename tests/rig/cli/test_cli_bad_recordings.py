"""A recording that is legal but odd, or damaged in one place: every command ends in one line
or in its figures, never in a traceback, a "session error" or a raw numpy warning."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest

from tests.cli_support import run_cli
from tests.rig.plot_support import make_recording


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("bad") / "run.h5", seconds=4.0)


def _variant(run: Path, tmp_path: Path, change: Callable[[h5py.File], None]) -> Path:
    path = tmp_path / "variant.h5"
    shutil.copy(run, path)
    with h5py.File(path, "a") as f:
        change(f)
    return path


def _all_lost(f: h5py.File) -> None:
    for ds in f["channels"].values():
        ds[:] = np.nan


def _infinite(f: h5py.File) -> None:
    f["channels/lvdt_x"][100:400] = np.inf


def _no_sim(f: h5py.File) -> None:
    del f["sim"]


def _damaged_chunk(path: Path) -> None:
    with h5py.File(path, "r") as f:
        offset = f["channels/lvdt_x"].id.get_chunk_info(1).byte_offset
    data = bytearray(path.read_bytes())
    for at in range(offset + 64, offset + 96):
        data[at] ^= 0xFF
    path.write_bytes(bytes(data))


@pytest.mark.parametrize(
    "change", [_all_lost, _infinite, _no_sim], ids=["all samples lost", "inf readings", "no /sim"]
)
@pytest.mark.parametrize("command", ["replay", "plot", "export", "info"])
def test_an_odd_but_legal_recording_is_read_without_a_traceback_or_a_warning(
    run: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    change: Callable[[h5py.File], None],
    command: str,
) -> None:
    path = _variant(run, tmp_path, change)
    extra = {
        "plot": ["--out", str(tmp_path / "figures")],
        "export": ["-o", str(tmp_path / "x.csv")],
    }
    code, _, err = run_cli(capsys, command, str(path), *extra.get(command, []))
    assert code == 0, err
    assert "Traceback" not in err and "Warning" not in err and "session error" not in err


@pytest.mark.parametrize("command", ["replay", "plot", "export", "fit"])
def test_a_damaged_chunk_is_one_line_naming_it_exit_2(
    run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    path = tmp_path / "damaged.h5"
    shutil.copy(run, path)
    _damaged_chunk(path)
    extra = {
        "plot": ["--out", str(tmp_path / "figures")],
        "export": ["-o", str(tmp_path / "x.csv")],
    }
    code, _, err = run_cli(capsys, command, str(path), *extra.get(command, []))
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"hwm {command}: error: {path} is damaged: /channels/lvdt_x samples")
