"""A closed recording whose channels differ in length is damaged: refused (exit 2, naming each
channel's length) by every reading command, read at the common length only with --salvage."""

from __future__ import annotations

import argparse
import csv
import re
from pathlib import Path

import h5py
import numpy as np
import pytest
from nptdms import ChannelObject, TdmsWriter

from recordings import DamagedRecordingError, Recording, open_recording
from rig.cli.main import build_parser, main

from .support import block, write

SHORT = 950  # lvdt_y cut to this; the others keep 1000


def _unequal(path: Path) -> Path:
    write(path, [block(0, 1000)])
    with h5py.File(path, "a") as f:
        f["channels/lvdt_y"].resize((SHORT,))
    return path


def test_a_closed_file_with_unequal_channels_is_refused_naming_each_length(
    tmp_path: Path,
) -> None:
    path = _unequal(tmp_path / "run.h5")
    with pytest.raises(DamagedRecordingError) as caught:
        Recording.open(path)
    text = str(caught.value)
    for part in (
        "closed as complete but its channels differ in length",
        "lvdt_x 1000 samples",
        f"lvdt_y {SHORT} samples",
        "cell_spring_l 1000 samples",
        "(--salvage)",
    ):
        assert part in text, text


def test_salvage_reads_the_common_length_with_a_notice(tmp_path: Path) -> None:
    path = _unequal(tmp_path / "run.h5")
    with open_recording(path, salvage=True) as rec:
        assert rec.n_samples == SHORT
        data = rec.read_indices(0, rec.n_samples)
        np.testing.assert_array_equal(data, block(0, SHORT).volts.astype(np.float32))
        (notice,) = rec.notices  # type: ignore[attr-defined]
        assert f"read at the {SHORT} samples" in notice and "lvdt_y 950 samples" in notice


def test_a_file_not_closed_reads_the_common_length_and_says_so(tmp_path: Path) -> None:
    path = _unequal(tmp_path / "run.h5")
    with h5py.File(path, "a") as f:
        f["complete"][()] = 0  # as a killed writer leaves it
    with open_recording(path) as rec:
        assert rec.n_samples == SHORT
        assert "as in a file not closed" in rec.notices[0]  # type: ignore[attr-defined]


@pytest.mark.parametrize("command", ["info", "export"])
def test_info_and_export_refuse_it_and_salvage_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    path = _unequal(tmp_path / "run.h5")
    out = tmp_path / "run.csv"
    extra = ["-o", str(out)] if command == "export" else []
    assert main([command, str(path), *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "lvdt_y 950 samples" in err and "--salvage" in err
    assert not out.exists()
    assert main([command, str(path), *extra, "--salvage"]) == 0
    captured = capsys.readouterr()
    if command == "export":
        assert "note: its channels differ in length" in captured.err
        rows = list(csv.reader(out.read_text().splitlines()))
        assert len(rows) == 1 + SHORT
    else:
        assert f"({SHORT} samples)" in captured.out and "NOTE" in captured.out


def test_replay_refuses_it_and_salvages_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "a.h5"
    argv = ["acquire", "--device", "sim", "--fast", "--seconds", "1", "--rate", "2000"]
    assert main([*argv, "--rpm", "300", "--out", str(path), "--json"]) == 0
    capsys.readouterr()
    with h5py.File(path, "a") as f:
        f["channels/lvdt_x"].resize((1500,))
    assert main(["replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "lvdt_x 1500 samples" in err and "--salvage" in err
    assert main(["replay", str(path), "--salvage", "--json"]) in (0, 1)
    out = capsys.readouterr().out
    assert '"samples_per_channel": 1500' in out and "its channels differ in length" in out


def _options(command: str) -> set[str]:
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    sub = commands.choices[command]
    return {o for a in sub._actions for o in a.option_strings}


def _refusals(tmp_path: Path) -> list[Path]:
    unequal = _unequal(tmp_path / "unequal.h5")
    cut = tmp_path / "cut.h5"
    data = (tmp_path / "unequal.h5").read_bytes()
    write(tmp_path / "whole.h5", [block(0, 20_000)])
    whole = (tmp_path / "whole.h5").read_bytes()
    cut.write_bytes(whole[: len(whole) * 2 // 3])
    no_rate = tmp_path / "norate.tdms"
    with TdmsWriter(no_rate) as w:
        w.write_segment([ChannelObject("G", "lvdt_x", np.zeros(8))])
    twice = tmp_path / "twice.tdms"
    with TdmsWriter(twice) as w:
        props = {"wf_increment": 0.001}
        w.write_segment(
            [
                ChannelObject("A", "lvdt_x", np.zeros(8), properties=props),
                ChannelObject("B", "lvdt_x", np.zeros(8), properties=props),
            ]
        )
    cut_tdms = tmp_path / "cut.tdms"
    with TdmsWriter(cut_tdms) as w:
        for _ in range(3):
            w.write_segment(
                [ChannelObject("G", "lvdt_x", np.zeros(100), properties={"wf_increment": 0.001})]
            )
    raw = cut_tdms.read_bytes()
    cut_tdms.write_bytes(raw[: len(raw) - 50])
    assert data
    return [unequal, cut, no_rate, twice, cut_tdms]


@pytest.mark.parametrize("command", ["info", "export", "replay"])
def test_every_option_a_refusal_suggests_is_one_the_command_has(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    options = _options(command)
    suggested: set[str] = set()
    for path in _refusals(tmp_path):
        extra = ["-o", str(tmp_path / "x.csv")] if command == "export" else []
        assert main([command, str(path), *extra]) == 2, path
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err
        found = set(re.findall(r"(?<![\w-])--[a-z][a-z-]*", err))
        assert found, err  # every one of these refusals says what to do
        suggested |= found
    assert suggested <= options, suggested - options
    assert {"--salvage", "--rate", "--map"} <= suggested
