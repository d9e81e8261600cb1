"""`hwm`: command-line mistakes are one line with a hint, and names the filesystem refuses."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.cli.main import main
from tests.cli_support import run_cli


def _error(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    with pytest.raises(SystemExit) as exit_:
        main(list(argv))
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err  # one line, no usage block
    return err.rstrip("\n")


def _bad_map(*argv: str) -> tuple[list[str], str]:
    """``argv`` (a command and a TDMS file) with a --map that is not NAME=TDMS_CHANNEL, and the
    line the command says of it."""
    command = argv[0]
    return (
        [*argv, "--map", "lvdt_x"],
        f"hwm {command}: error: argument --map: 'lvdt_x': expected NAME=TDMS_CHANNEL, e.g. "
        f"lvdt_x=Dev1_ai0 or lvdt_x=Group/Dev1_ai0 (see 'hwm {command} --help')",
    )


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (
            ["export"],
            "hwm export: error: the following arguments are required: FILE "
            "(see 'hwm export --help')",
        ),
        (
            ["acquire", "--bogus"],
            "hwm acquire: error: unrecognized arguments: --bogus (see 'hwm acquire --help')",
        ),
        (
            ["calibrate", "tare", "--seconds", "61"],
            "hwm calibrate tare: error: argument --seconds: 61: must be <= 60 s (a tare or "
            "measurement averages the rig at rest; a few seconds are enough) "
            "(see 'hwm calibrate tare --help')",
        ),
        (
            ["acquire", "--rate", "nan"],
            "hwm acquire: error: argument --rate: nan: must be a finite number "
            "(see 'hwm acquire --help')",
        ),
        (
            ["sweep", "--rpm", "0:1e6:1e-300"],
            "hwm sweep: error: argument --rpm: '0:1e6:1e-300': more than 100,000 values (check "
            "the step) (see 'hwm sweep --help')",
        ),
        (
            ["calibrate", "tare", "--rest-load", "spring_right=nan"],
            "hwm calibrate tare: error: argument --rest-load: nan: must be a finite number "
            "(see 'hwm calibrate tare --help')",
        ),
        _bad_map("replay", "x.tdms"),
        _bad_map("info", "x.tdms"),
        (
            ["export", "f.h5", "--csv", "out.csv"],
            "hwm export: error: unrecognized arguments: out.csv; an output file is given with "
            "-o/--out OUT (see 'hwm export --help')",
        ),
        _bad_map("fit", "x.tdms"),
        _bad_map("gui", "--replay", "x.tdms"),
        _bad_map("plot", "x.tdms"),
        (
            ["plot", "x.h5", "--start", "-1"],
            "hwm plot: error: argument --start: -1: must be >= 0 s (see 'hwm plot --help')",
        ),
        (["nosuch"], None),
    ],
)
def test_command_line_mistakes_are_one_line_with_a_hint(
    capsys: pytest.CaptureFixture[str], argv: list[str], expected: str | None
) -> None:
    message = _error(capsys, *argv)
    if expected is None:
        assert message.startswith("hwm: error: argument COMMAND: invalid choice: 'nosuch'")
        assert message.endswith("(see 'hwm --help')")
    else:
        assert message == expected


def test_a_name_too_long_for_the_filesystem_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / ("r" * 300 + ".h5")
    code = main(["acquire", "--device", "sim", "--fast", "--seconds", "1", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert code == 2
    assert err.startswith(f"hwm acquire: error: {str(out)[:40]}…")
    assert err.endswith(": the file name is too long for the filesystem")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["acquire", "--device", "sim", "--rate", "200000"], "aggregate limit"),
        (["acquire", "--device", "sim", "--config", "/nonexistent/rig.toml"], "no such rig file"),
        (["acquire", "--device", "_NoSuchDev", "--fast"], "NI-DAQmx"),
        (["acquire", "--device", "sim", "--profile", "/nonexistent.csv"], "no such profile file"),
        (["acquire", "--device", "sim", "--rpm", "5000"], "over the setpoint"),
        (["replay", "/nonexistent/run.h5"], "no such file"),
        (["config", "check", "/nonexistent/rig.toml"], "no such rig file"),
    ],
)
def test_bad_input_is_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == ""
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_broken_config_and_not_a_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = tmp_path / "rig.toml"
    code, shown, _ = run_cli(capsys, "config", "show")
    assert code == 0
    rig.write_text(shown.replace("range_v = 5.0", "range_v = 7.0", 1))
    code, _, err = run_cli(capsys, "acquire", "--device", "sim", "--config", str(rig))
    assert code == 2 and "channels.lvdt_x.range_v = 7" in err
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    code, _, err = run_cli(capsys, "replay", str(junk))
    assert code == 2 and "junk.h5" in err
    existing = tmp_path / "exists.h5"
    existing.write_text("")
    code, _, err = run_cli(capsys, "acquire", "--device", "sim", "--out", str(existing))
    assert code == 2 and "never overwritten" in err
