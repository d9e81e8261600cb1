"""`hwm paper`: the headline it prints and its handling of bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.cli.main import main


def test_cli_writes_the_report_and_prints_the_headline(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "report"
    assert main(["paper", "--out", str(out), "--duration", "2", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert f"report: {out / 'report.md'}" in printed
    assert "paper's linear model 8.1 %, nonlinear 9.2 %" in printed
    # Two runs of 2 s from rest at the as-built rig: the energy is a whole run's, in J.
    assert "dissipated energy over the 2 s run, 1R2L θD=33°, 600 rpm: " in printed
    assert (out / "report.md").is_file()


@pytest.mark.parametrize("duration", ["0", "-1", "nan", "inf", "ten"])
def test_cli_rejects_a_bad_duration_with_exit_code_2(
    duration: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(["paper", "--out", str(tmp_path), "--duration", duration, "--no-progress"])
    assert stopped.value.code == 2
    assert "--duration" in capsys.readouterr().err


def test_cli_rejects_an_output_path_that_is_a_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a_file = tmp_path / "taken"
    a_file.write_text("not a folder")
    assert main(["paper", "--out", str(a_file), "--no-progress"]) == 2
    assert main(["paper", "--out", str(a_file / "below"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("hwm paper: error: --out") == 2
    assert "Traceback" not in err


def test_cli_refuses_to_write_over_a_recording_in_the_report_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "report"
    out.mkdir()
    recording = b"\x89HDF\r\n\x1a\n" + bytes(64)
    (out / "report.md").write_bytes(recording)
    assert main(["paper", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hwm paper: error: --out") and "report.md there is a recording" in err
    assert "--force" not in err  # hwm paper has no such option
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert (out / "report.md").read_bytes() == recording
