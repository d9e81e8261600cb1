"""`hwm acquire`: a run records exactly S × R samples a channel and its replay repeats its
figures; the text progress, note and table; an interlock trip is visible (exit 3), Ctrl-C is
recorded as such (exit 130, the partial result still printed), bad --out and --seed are one line
(exit 2), event windows carry their first sample's time, the recording's metadata, the drive
note once."""

from __future__ import annotations

import contextlib
import json
import os
import re
import subprocess
import threading
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest

from daq import Block
from recordings import Recording
from rig.cli.main import main
from rig.config import load_config
from rig.session import Session
from tests.cli_support import cli_json, run_cli
from tests.platforms import posix_only


def _trip_rig(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    """The bundled rig with the tub-x alarm at warning 2 mm / critical 3 mm."""
    code, shown, _ = run_cli(capsys, "config", "show")
    assert code == 0
    old = re.compile(r'quantity = "lvdt_x"\nwarning = 15.0[^\n]*\ncritical = 22.0')
    assert old.search(shown)
    rig = tmp_path / "trip.toml"
    rig.write_text(old.sub('quantity = "lvdt_x"\nwarning = 2.0\ncritical = 3.0', shown, 1))
    return rig


FAST = ("acquire", "--device", "sim", "--fast")


def test_an_interlock_trip_is_a_clear_line_an_end_event_and_exit_3(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = _trip_rig(tmp_path, capsys)
    out = tmp_path / "trip.h5"
    code, text, _ = run_cli(
        capsys, *FAST, "--config", str(rig), "--rpm", "600", "--seconds", "8", "--out", str(out)
    )
    assert code == 3
    line = r"^INTERLOCK TRIPPED at (\d+\.\d\d) s: tub x: CRITICAL \(lvdt_x = "
    found = re.search(line, text, re.M)
    assert found is not None, text
    # (the truth's dampers stick: held at first in the ramp, the tub reaches 3 mm at 1.82 s)
    assert found.group(1) == "1.82"
    with Recording.open(out) as rec:
        last = rec.events[-1]
    assert last.kind == "end"
    assert last.message.startswith("run ended after an interlock trip at 1.82 s (tub x: CRITICAL")
    assert "normally" not in last.message


def test_an_interlock_trip_in_json_is_not_ok_and_tripped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = _trip_rig(tmp_path, capsys)
    code, text, _ = run_cli(
        capsys,
        *FAST,
        *("--config", str(rig), "--rpm", "600", "--seconds", "3", "--json"),
        *("--out", str(tmp_path / "t.h5")),
    )
    assert code == 3
    data: dict[str, Any] = json.loads(text)
    assert data["ok"] is False and data["state"] == "tripped" and data["error"] is None
    interlock = data["interlock"]
    assert interlock["tripped"] is True and interlock["reason"].startswith("tub x: CRITICAL")
    assert interlock["time_s"] == pytest.approx(interlock["sample_index"] / 10_000)
    assert 0 < interlock["time_s"] < 3 and len(interlock["trips"]) >= 1
    assert data["events"][-1]["message"].startswith("run ended after an interlock trip")


def test_acquire_help_documents_the_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["acquire", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "3 the run completed but the interlock tripped" in text
    assert "130 stopped by Ctrl-C" in text and "2 bad input" in text


def test_acquire_help_says_the_rate_default_of_the_bundled_rig_file(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit):
        main(["acquire", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert text.split("options: ")[0].endswith(
        "Run the rig and record it: drive the drum through a spin profile, record every sample "
        "of the card (or of the simulated card) to HDF5 with the model run beside it at the same "
        "speed, and print how the measurement compares with the model. "
    )
    rate = load_config().sample_rate_hz  # the bundled rig file, validated
    assert f"device.sample_rate_hz, {rate:g} S/s in the bundled rig file)" in text


def _explained(label: str) -> str:
    """The line of the comparison's help that explains a row of the table."""
    for cell in (" ampl. (N)", " mean (N)"):
        if label.endswith(cell):
            return "<cell>" + cell
    for name in ("amplitude", "phase lag", "mean position"):
        if label.startswith(name):  # one line for both axes
            return f"{name} x, y {label.rsplit(' ', 1)[1]}"
    return label


def test_every_row_and_column_of_the_comparison_is_explained_in_the_help(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ("acquire", "--device", "sim", "--fast", "--rpm", "300", "--seconds", "4")
    code, out, _ = run_cli(capsys, *argv, "--out", str(tmp_path / "t.h5"))
    assert code == 0
    lines = out.splitlines()  # the table after its title line (steady state, or not steady)
    title = next(i for i, line in enumerate(lines) if line.startswith(("steady", "not steady")))
    table = lines[title:]
    header = table[1].split()
    assert header == ["measured", "model", "error", "%"]
    end = next(i for i, line in enumerate(table) if line.startswith("orbit:"))  # its last line
    rows = [line[:24].strip() for line in table[2:end]]
    assert "energy per rev (J)" in rows and any(r.endswith(" ampl. (N)") for r in rows)
    for command in ("acquire", "replay"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        for row in rows:
            assert f"\n  {_explained(row)}  " in text, (command, row)
        assert "\n  error %  " in text and "(model - measured) / measured x 100" in text
        assert "\n  orbit  " in text


def test_no_trip_is_still_exit_0_ok_and_ended_normally(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, text, _ = run_cli(
        capsys, *FAST, "--rpm", "300", "--seconds", "2", "--json", "--out", str(tmp_path / "n.h5")
    )
    data = json.loads(text)
    assert code == 0 and data["ok"] is True and data["state"] == "finished"
    assert data["interlock"] is None and data["stopped"] is None
    assert data["events"][-1]["message"] == "run ended normally"


def _interrupt_at(monkeypatch: pytest.MonkeyPatch, sample: int) -> threading.Event:
    """Ctrl-C in the CLI's wait loop once the session has reached ``sample``; the session is
    held there until the CLI has asked it to stop (deterministic, no sleeping)."""
    reached, released = threading.Event(), threading.Event()
    raised: list[bool] = []
    process, wait, stop = Session._process, Session.wait, Session.stop

    def held_process(self: Session, block: Block) -> None:
        if block.first_index >= sample and not reached.is_set():
            reached.set()
            released.wait(30)
        process(self, block)

    def interrupting_wait(self: Session, timeout_s: float | None = None) -> bool:
        if reached.is_set() and not raised:
            raised.append(True)
            raise KeyboardInterrupt
        return wait(self, timeout_s)

    def releasing_stop(self: Session, reason: str = "stopped by the operator") -> None:
        stop(self, reason)
        released.set()

    monkeypatch.setattr(Session, "_process", held_process)
    monkeypatch.setattr(Session, "wait", interrupting_wait)
    monkeypatch.setattr(Session, "stop", releasing_stop)
    return released


@pytest.mark.parametrize("as_json", [True, False])
def test_ctrl_c_is_recorded_as_the_operator_s_stop_exit_130_result_printed(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    as_json: bool,
) -> None:
    released = _interrupt_at(monkeypatch, 20_000)
    out = tmp_path / "int.h5"
    try:
        code, text, _ = run_cli(
            capsys,
            *FAST,
            *("--rpm", "600", "--seconds", "8", "--out", str(out)),
            *(("--json",) if as_json else ()),
        )
    finally:
        released.set()
    assert code == 130
    if as_json:
        data = json.loads(text)
        assert data["interrupted"] is True
        assert data["stopped"] == "stopped by the operator (interrupt)"
        assert 20_000 <= data["samples_per_channel"] < 80_000
        assert data["events"][-1]["message"] == "run stopped by the operator (interrupt)"
    else:
        assert "run stopped by the operator (interrupt)" in text
    with Recording.open(out) as rec:  # readable, closed cleanly, with the operator's stop
        assert rec.complete and 20_000 <= rec.n_samples < 80_000
        last = rec.events[-1]
    assert last.kind == "end" and last.message == "run stopped by the operator (interrupt)"


@pytest.mark.parametrize("seed", ["-1", "abc", "1.5", str(2**63)])
def test_a_bad_seed_is_exit_2_with_one_line(capsys: pytest.CaptureFixture[str], seed: str) -> None:
    code, out, err = run_cli(capsys, *FAST, "--seed", seed)
    assert code == 2 and out == ""
    assert err.strip() == (
        f"hwm acquire: error: --seed {seed}: must be an integer from 0 to {2**63 - 1}"
    )


def _bad_out(capsys: pytest.CaptureFixture[str], out: Path, *extra: str) -> str:
    code, text, err = run_cli(capsys, *FAST, "--seconds", "1", "--out", str(out), *extra)
    assert code == 2 and text == "" and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    return err.strip()


@pytest.mark.skipif(not Path("/sys").is_dir(), reason="no /sys here")
def test_out_in_an_unwritable_system_folder_is_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    err = _bad_out(capsys, Path("/sys/foo.h5"))
    assert err == (
        "hwm acquire: error: --out /sys/foo.h5: cannot create the recording (permission denied)"
    )


@contextlib.contextmanager
def _unwritable_folder(folder: Path) -> Iterator[str]:
    """``folder``, made so that no file can be created in it, and the reason the system gives:
    read-only permissions for a user; for root, who writes through permissions, the immutable
    attribute (chattr +i)."""
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o500)
        try:
            yield "permission denied"
        finally:
            folder.chmod(0o700)
        return
    made = subprocess.run(["chattr", "+i", str(folder)], capture_output=True, check=False)
    if made.returncode != 0:
        pytest.skip(f"root, and chattr +i is refused here: {made.stderr.decode().strip()}")
    try:
        yield "operation not permitted"
    finally:
        subprocess.run(["chattr", "-i", str(folder)], check=True)


@posix_only("a folder made unwritable by its mode bits or chattr +i")
def test_out_in_a_folder_that_cannot_be_written_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "ro"
    with _unwritable_folder(folder):
        err = _bad_out(capsys, folder / "r.h5")
        assert list(folder.iterdir()) == []
    # Said before the run starts (the drive is never enabled for a file that cannot be made).
    assert err == (
        f"hwm acquire: error: --out {folder / 'r.h5'}: cannot create the recording (no "
        f"permission to write in the folder {folder})"
    )


def test_out_in_a_missing_folder_or_over_a_window_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    err = _bad_out(capsys, tmp_path / "nope" / "r.h5")
    assert err.endswith(f"cannot create the recording (no such folder {tmp_path / 'nope'})")
    (tmp_path / "afile").write_text("")
    err = _bad_out(capsys, tmp_path / "afile" / "deeper" / "r.h5")
    assert err.endswith(
        f"cannot create the recording ({tmp_path / 'afile'} is a file, not a folder)"
    )
    (tmp_path / "ev-001.h5").write_text("")
    err = _bad_out(capsys, tmp_path / "ev.h5", "--record", "events")
    assert "ev-001.h5 already exists" in err and "never overwritten" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "ev-001.h5"]  # no probe left


def _utc(text: str) -> datetime:
    return datetime.fromisoformat(text.replace("Z", "+00:00"))


def test_event_windows_start_at_their_first_sample_s_time(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = _trip_rig(tmp_path, capsys)
    out = tmp_path / "ev.h5"
    code, text, _ = run_cli(
        capsys,
        *FAST,
        *("--config", str(rig), "--rpm", "600", "--seconds", "8", "--record", "events"),
        *("--out", str(out), "--json"),
    )
    assert code == 3
    paths = json.loads(text)["recordings"]
    assert len(paths) >= 2
    starts = []
    for path in paths:
        with Recording.open(path) as rec:
            starts.append((rec.first_sample_index, _utc(rec.start_time_utc), rec.sample_rate_hz))
    first_index, first_time, rate = starts[0]
    assert first_index == 0
    for index, start, _ in starts[1:]:
        assert index > 0
        offset = (start - first_time).total_seconds()
        assert offset == pytest.approx(index / rate, abs=1e-5)


def test_operator_notes_and_the_documented_test_properties_are_recorded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "m.h5"
    code, _, _ = run_cli(
        capsys,
        *FAST,
        *("--rpm", "300", "--seconds", "1", "--out", str(out)),
        *("--operator", "A. Tester", "--notes", "new damper pads, 2nd run"),
    )
    assert code == 0
    with Recording.open(out) as rec:
        meta = rec.metadata
    assert meta.operator == "A. Tester" and meta.notes == "new damper pads, 2nd run"
    props = meta.test_properties
    assert props["damper_configuration"] == "1R2L"
    assert props["unbalance_mass_kg"] == pytest.approx(0.62)
    assert props["theta_d_deg"] == pytest.approx(33.0) and props["seconds"] == 1.0
    assert "ramp to 300 rpm" in str(props["profile"])


def test_the_drive_note_is_said_once_and_never_after_the_run_s_end(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run_cli(
        capsys, *FAST, "--rpm", "600", "--seconds", "3", "--out", str(tmp_path / "d.h5")
    )
    assert code == 0
    note = "the drive does not reach 600 rpm within the 3 s run (it gets to 450 rpm)"
    assert out.count(note) == 1 and note not in err
    assert "is reached at" not in out


def test_a_run_too_long_for_the_disk_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "big.h5"
    code, text, err = run_cli(capsys, *FAST, "--seconds", "1e9", "--out", str(out))
    assert code == 2 and text == "" and len(err.strip().splitlines()) == 1
    assert "--seconds 1e+09: the recording would need about" in err and "TB" in err
    assert not out.exists()


def test_acquire_records_exactly_s_times_r_and_replay_repeats_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "a.h5"
    live = cli_json(
        capsys,
        "acquire",
        "--device",
        "sim",
        "--fast",
        "--rpm",
        "500",
        "--seconds",
        "9.5",
        "--rate",
        "4000",
        "--out",
        str(out),
        "--json",
    )
    assert live["samples_per_channel"] == 38_000 == live["samples_expected"]
    assert live["samples_lost"] == 0 and live["ok"] is True
    amplitudes = live["amplitudes"]
    assert set(amplitudes) == {"x", "y"}
    assert amplitudes["x"]["measured_mm"] > 3.0 and amplitudes["x"]["model_mm"] > 3.0
    with Recording.open(out) as rec:
        assert rec.n_samples == 38_000 and rec.sample_rate_hz == 4000
    replayed = cli_json(capsys, "replay", str(out), "--json")
    assert replayed["config_from_recording"] and replayed["calibration_from_recording"]
    assert replayed["amplitudes"] == amplitudes
    assert replayed["summary"] == live["summary"]
    code, text, _ = run_cli(capsys, "replay", str(out))
    assert code == 0 and "amplitude x (mm)" in text and "error %" in text


def test_acquire_text_progress_note_and_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run_cli(
        capsys,
        *("acquire", "--device", "sim", "--fast", "--rpm", "600", "--seconds", "5"),
        *("--out", str(tmp_path / "p.h5")),
    )
    assert code == 0
    lines = err.splitlines()
    # the drive cannot follow the short run's ramp: said once, in the result's header
    assert "600 rpm is reached at 4.0 s, not 2 s" in out
    assert "is reached at" not in err
    # progress on stderr, ending on the run's last sample with the last revolution's figures
    assert lines[-1].startswith("acquire    5.0/5.0 s") and "(meas/model)" in lines[-1]
    assert "samples per channel: 50000 of 50000, lost: 0" in out
    assert "amplitude x (mm)" in out and "error %" in out
