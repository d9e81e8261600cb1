"""`hwm info` and `hwm export`: output, options, and one clear line + exit 2 for bad files."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import h5py
import numpy as np
import pytest
from nptdms import ChannelObject, TdmsWriter

from daq.clock import ManualClock
from recordings import Recording, RecordingWriter
from recordings import format as fmt
from rig.cli.main import main

from .support import NAMES, RATE, block, blocks, channels, expected, metadata


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    path = tmp_path / "run.h5"
    writer = RecordingWriter(
        path, channels(), RATE, metadata(), clock=ManualClock(), sim_trace_names=("model_x",)
    )
    with writer:
        writer.submit(block(0, 500))
        writer.submit(block(520, 480))
        writer.add_event(250, "speed", "setpoint 800 rpm")
        writer.add_event(900, "interlock", "LVDT x beyond ±20 mm")
    return path


def test_info_prints_what_the_file_holds(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["info", str(recording)]) == 0
    out = capsys.readouterr().out
    for text in (
        f"{fmt.FORMAT_VERSION}, complete",
        "1.000 s (1000 samples)",
        "1000 S/s",
        "source      simulated USB-6251\n",  # simulated once, not "… (simulated)" again
        "A. Tester",
        "unbalance_mass_kg = 0.5",
        "lvdt_x",
        "Dev1/ai0",
        "DCT 1000A SN0000",
        "2026-11-02",
        "1 (20 samples lost)",
        "sim traces  1: model_x",
        "20 samples from index 500",
        "setpoint 800 rpm",
        "LVDT x beyond ±20 mm",
    ):
        assert text in out, text


def test_info_json_is_strict_and_complete(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["info", str(recording), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["duration_s"] == 1.0 and info["sample_rate_hz"] == RATE
    assert [c["name"] for c in info["channels"]] == list(NAMES)
    assert info["channels"][2]["calibration"]["scale"] == -15.0
    assert info["gaps"] == [{"first_index": 500, "count": 20, "start_s": 0.5}]
    assert [e["kind"] for e in info["events"]] == ["speed", "interlock"]
    assert info["events"][0]["time_s"] == 0.25
    assert info["complete"] is True and info["format_version"] == fmt.FORMAT_VERSION
    assert info["test_properties"]["damper_configuration"] == "4 friction dampers"


def test_export_writes_time_and_channels(recording: Path, tmp_path: Path) -> None:
    out = tmp_path / "part.csv"
    window = ["--start", "0.49", "--end", "0.53"]
    assert main(["export", str(recording), "-o", str(out), *window, "--units", "volts"]) == 0
    rows = list(csv.reader(out.read_text().splitlines()))
    # The model trace follows the channels (never recorded here: empty cells).
    assert rows[0] == ["time_s", "lvdt_x [V]", "lvdt_y [V]", "cell_spring_l [V]", "model_x"]
    assert len(rows) == 41
    assert float(rows[1][0]) == pytest.approx(0.49)
    want = expected([block(0, 500), block(520, 480)], 1000)
    np.testing.assert_allclose([float(v) for v in rows[1][1:4]], want[:, 490], rtol=1e-8)
    assert rows[15][1:] == ["", "", "", ""]  # a lost sample is an empty cell


def test_export_in_engineering_units_to_the_default_path(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["export", str(recording), "--csv", "--end", "0.01", "--no-model"]) == 0
    out = recording.with_suffix(".csv")
    assert "wrote 10 rows × 3 channels to" in capsys.readouterr().err
    rows = list(csv.reader(out.read_text().splitlines()))
    assert rows[0][1:] == ["lvdt_x [mm]", "lvdt_y [mm]", "cell_spring_l [N]"]  # the default
    cal = channels()[1].calibration
    v = float(expected(blocks([10]), 10)[1, 3])
    assert float(rows[4][2]) == pytest.approx((v - cal.offset) * cal.scale, rel=1e-7)
    assert main(["export", str(recording), "--csv"]) == 2
    assert "exists; give --force" in capsys.readouterr().err
    assert main(["export", str(recording), "--csv", "--force"]) == 0


def test_export_to_stdout_and_bad_windows(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["export", str(recording), "--out", "-", "--end", "0.002"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 3
    assert main(["export", str(recording), "-o", "-", "--start", "0.5", "--end", "0.2"]) == 2
    assert "before --start" in capsys.readouterr().err
    # A window with no samples is refused rather than exported as a bare header.
    for window in (["--start", "5"], ["--start", "0.3", "--end", "0.3"]):
        assert main(["export", str(recording), "-o", "-", *window]) == 2
        out, err = capsys.readouterr()
        assert out == "" and "no samples from" in err and "is 1.000 s long" in err, err
        assert err.count("\n") == 1


def test_export_never_writes_onto_the_recording_by_any_path_even_with_force(
    recording: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    before = recording.read_bytes()
    monkeypatch.chdir(tmp_path)
    os.symlink(recording, tmp_path / "link.h5")
    os.link(recording, tmp_path / "hard.h5")
    (tmp_path / "sub").mkdir()
    os.symlink(tmp_path, tmp_path / "here")
    spellings = {
        "same path": str(recording),
        "relative": "run.h5",
        "dot": "./run.h5",
        "up and back": "sub/../run.h5",
        "through a linked folder": "here/run.h5",
        "symlink": "link.h5",
        "hard link": "hard.h5",
    }
    for kind, out in spellings.items():
        for read_as in (str(recording), "link.h5", "hard.h5"):
            assert main(["export", read_as, "-o", out, "--force"]) == 2, (kind, read_as)
            err = capsys.readouterr().err
            assert "the file this command reads" in err and "not even with --force" in err, err
            assert err.count("\n") == 1
            assert recording.read_bytes() == before, (kind, read_as)
    with h5py.File(recording, "r") as f:  # and it is still the whole recording
        assert f["channels/lvdt_x"].shape == (1000,)


def test_export_never_overwrites_another_recording(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "other.csv"  # a recording by content, whatever its name
    other.write_bytes(recording.read_bytes())
    assert main(["export", str(recording), "-o", str(other), "--force"]) == 2
    assert "a recording is never overwritten" in capsys.readouterr().err
    assert other.read_bytes() == recording.read_bytes()


def _bad_files(tmp_path: Path, recording: Path) -> dict[str, tuple[Path, str]]:
    empty = tmp_path / "empty.h5"
    empty.write_bytes(b"")
    text = tmp_path / "text.h5"
    text.write_text("not hdf5")
    cut = tmp_path / "cut.h5"
    data = recording.read_bytes()
    cut.write_bytes(data[: len(data) // 3])
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    newer = tmp_path / "newer.h5"
    newer.write_bytes(data)
    with h5py.File(newer, "a") as f:
        f.attrs["format_version"] = "3.0"
    tdms = tmp_path / "run.tdms"
    with TdmsWriter(tdms) as w:
        w.write_segment([ChannelObject("G", "ai0", np.zeros(8), properties={"wf_increment": 0.1})])
    return {
        "missing": (tmp_path / "nope.h5", "no such file"),
        "empty": (empty, "empty"),
        "not hdf5": (text, "not an HDF5 file"),
        "truncated": (cut, "truncated"),
        "not a recording": (other, "not an hwm-rig recording"),
        "newer": (newer, "newer than this hwm-rig"),
        "tdms unmapped": (tdms, "no channel for ['lvdt_x=ai7']"),
    }


@pytest.mark.parametrize("command", ["info", "export"])
def test_bad_files_give_one_line_and_exit_2(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    for kind, (path, message) in _bad_files(tmp_path, recording).items():
        argv = [command, str(path)]
        if command == "export":
            argv += ["--csv", "-o", str(tmp_path / f"{kind}.csv")]
        if kind == "tdms unmapped":
            argv += ["--map", "lvdt_x=ai7"]
        assert main(argv) == 2, kind
        err = capsys.readouterr().err
        assert message in err, (kind, err)
        assert err.count("\n") == 1 and "Traceback" not in err, (kind, err)


def test_info_on_a_tdms_file_and_a_bad_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tdms = tmp_path / "run.tdms"
    with TdmsWriter(tdms) as w:
        w.write_segment([ChannelObject("G", "ai0", np.ones(8), properties={"wf_increment": 0.01})])
    assert main(["info", str(tdms), "--map", "lvdt_x=G/ai0", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["channels"][0]["name"] == "lvdt_x" and info["sample_rate_hz"] == pytest.approx(100)
    with pytest.raises(SystemExit) as exit_:  # argparse's own type error: one line
        main(["info", str(tdms), "--map", "lvdt_x"])
    assert exit_.value.code == 2 and "NAME=TDMS_CHANNEL" in capsys.readouterr().err
    h5 = tmp_path / "x.h5"
    h5.write_bytes(b"")
    assert main(["info", str(h5), "--map", "a=b"]) == 2
    assert "TDMS files only" in capsys.readouterr().err


def test_info_salvages_a_cut_file_on_request(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cut = tmp_path / "cut.h5"
    big = tmp_path / "big.h5"
    writer = RecordingWriter(big, channels(), RATE, metadata(), clock=ManualClock())
    with writer:
        writer.submit(block(0, 30_000))
    data = big.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    assert main(["info", str(cut)]) == 2
    capsys.readouterr()
    assert main(["info", str(cut), "--salvage", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["truncated"] is True and 0 < info["n_samples"] < 30_000


def test_export_csv_is_a_flag_before_the_file(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # `--csv` used to take an optional OUT and swallowed the file name that followed it.
    assert main(["export", "--csv", str(recording), "--end", "0.01"]) == 0
    assert "wrote 10 rows" in capsys.readouterr().err
    assert len(recording.with_suffix(".csv").read_text().splitlines()) == 11
    out = tmp_path / "o.csv"
    assert main(["export", "--csv", "--out", str(out), str(recording), "--end", "0.002"]) == 0
    assert len(out.read_text().splitlines()) == 3
    # `--csv OUT` is no longer accepted: OUT would be a second file, refused, nothing written.
    with pytest.raises(SystemExit) as exit_info:
        main(["export", str(recording), "--csv", str(tmp_path / "old.csv")])
    assert exit_info.value.code == 2 and not (tmp_path / "old.csv").exists()
    assert "unrecognized arguments" in capsys.readouterr().err


def test_a_real_source_not_called_simulated_is_marked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from recordings import RecordingMetadata

    path = tmp_path / "model.h5"
    meta = RecordingMetadata(source="NI USB-6251 Dev1", simulated=True)
    with RecordingWriter(path, channels(), RATE, meta, clock=ManualClock()) as writer:
        writer.submit(block(0, 10))
    assert main(["info", str(path)]) == 0
    assert "source      NI USB-6251 Dev1 (simulated)\n" in capsys.readouterr().out


def test_a_text_file_named_tdms_is_not_a_tdms_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = tmp_path / "notes.TDMS"
    text.write_text("channel list, see logbook\n")
    assert main(["info", str(text)]) == 2
    err = capsys.readouterr().err
    assert "notes.TDMS is not a TDMS file" in err and "HDF5" not in err, err
    empty = tmp_path / "empty.tdms"
    empty.write_bytes(b"")
    assert main(["info", str(empty)]) == 2
    assert "empty (0 bytes), not a TDMS file" in capsys.readouterr().err


def test_export_writes_the_model_traces_and_the_speed_with_their_units(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run.h5"
    argv = ["acquire", "--device", "sim", "--fast", "--seconds", "2", "--rate", "1000"]
    assert main([*argv, "--rpm", "400", "--out", str(run), "--json"]) == 0
    capsys.readouterr()
    out = tmp_path / "run.csv"
    assert main(["export", str(run), "-o", str(out)]) == 0
    assert "model traces to" in capsys.readouterr().err
    rows = list(csv.reader(out.read_text().splitlines()))
    header = rows[0]
    with Recording.open(run) as rec:
        names, sim = rec.channel_names, rec.stored_sim_traces
        volts = rec.read_indices(0, rec.n_samples)
        eng = rec.to_engineering(volts)
        traces = rec.read_sim_indices(0, rec.n_samples)
        cal = {c.name: c.calibration.units for c in rec.channels}
    assert len(rows) == 1 + 2000
    assert header[1 : 1 + len(names)] == [f"{n} [{cal[n]}]" for n in names]
    for name, unit in (("model_lvdt_x", "mm"), ("speed_rpm", "rpm"), ("setpoint_rpm", "rpm")):
        assert f"{name} [{unit}]" in header, header
    assert "model_energy_j [J]" in header and "model_angle_rad [rad]" in header
    assert len(header) == 1 + len(names) + len(sim)
    table = np.array([[float(v) if v else np.nan for v in row] for row in rows[1:]])
    np.testing.assert_allclose(table[:, 1 : 1 + len(names)], eng.T, rtol=1e-7, atol=1e-9)
    for k, name in enumerate(sim):
        np.testing.assert_allclose(
            table[:, 1 + len(names) + k], traces[name], rtol=1e-7, atol=1e-9, equal_nan=True
        )
    assert np.nanmax(table[:, header.index("setpoint_rpm [rpm]")]) == pytest.approx(400)
    raw = tmp_path / "raw.csv"
    assert main(["export", str(run), "-o", str(raw), "--units", "volts"]) == 0
    raw_header = next(csv.reader(raw.read_text().splitlines()))
    assert raw_header[1] == f"{names[0]} [V]" and "model_lvdt_x [mm]" in raw_header
