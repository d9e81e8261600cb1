"""Every field of a recording's layout is checked once, on open: a value the format does not
allow is refused naming the field, or read with salvage where the rest still makes sense."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest

from recordings import DamagedRecordingError, Recording
from tests.cli_support import run_cli
from tests.recordings.support import blocks, write

Change = Callable[[h5py.File], None]


def _attr(name: str, value: object) -> Change:
    return lambda f: f.attrs.__setitem__(name, value)


def _events_at(index: int) -> Change:
    def change(f: h5py.File) -> None:
        for column in ("sample_index", "kind", "message"):
            f["events"][column].resize((1,))
        f["events/sample_index"][0] = index
        f["events/kind"][0] = b"mark"
        f["events/message"][0] = b"an operator's mark"

    return change


def _gaps(rows: list[tuple[int, int]]) -> Change:
    def change(f: h5py.File) -> None:
        for column, values in (
            ("first_index", [a for a, _ in rows]),
            ("count", [c for _, c in rows]),
        ):
            f["gaps"][column].resize((len(rows),))
            f["gaps"][column][:] = values

    return change


def _longer_trace(f: h5py.File) -> None:
    ds = f["sim/model_lvdt_x"]
    ds.resize((int(f["channels/lvdt_x"].shape[0]) + 50,))


def _with_sim(f: h5py.File) -> None:
    f.attrs["sim_trace_names"] = '["model_lvdt_x"]'
    n = int(f["channels/lvdt_x"].shape[0])
    f["sim"].create_dataset(
        "model_lvdt_x", data=np.zeros(n, np.float32), maxshape=(None,), chunks=(256,)
    )


def _make(tmp_path: Path, change: Change) -> Path:
    path = tmp_path / "run.h5"
    write(path, blocks([500, 500]))
    with h5py.File(path, "a") as f:
        _with_sim(f)
        change(f)
    return path


# (change, the field and problem the message names, readable with salvage)
REFUSED: list[tuple[Change, str, bool]] = [
    (
        _attr("sample_rate_hz", 1e-300),
        "root attribute sample_rate_hz is 1e-300, not a rate from 0.001 to 1e+07 S/s",
        False,
    ),
    (_attr("sample_rate_hz", 1e308), "root attribute sample_rate_hz is 1e+308", False),
    (_attr("sample_rate_hz", 0.0), "root attribute sample_rate_hz is 0,", False),
    (_attr("sample_rate_hz", np.nan), "root attribute sample_rate_hz is nan", False),
    (
        _attr("sample_rate_hz", "fast"),
        "root attribute sample_rate_hz is 'fast', not a number",
        False,
    ),
    (_attr("channel_names", "[]"), "root attribute channel_names is an empty list", False),
    (
        _attr("channel_names", "{oops"),
        "root attribute channel_names is '{oops', not a JSON list of names",
        False,
    ),
    (
        _attr("channel_names", '["lvdt_x", "lvdt_x"]'),
        "root attribute channel_names names 'lvdt_x' twice",
        False,
    ),
    (
        _attr("channel_names", '["a/b"]'),
        "root attribute channel_names names 'a/b', which is no dataset name",
        False,
    ),
    (
        _attr("first_sample_index", -5),
        "root attribute first_sample_index is -5, not a whole number",
        True,
    ),
    (_attr("first_sample_index", 1.5), "root attribute first_sample_index is 1.5", True),
    (
        _attr("start_time_utc", "yesterday"),
        "root attribute start_time_utc is 'yesterday', not an ISO 8601 time",
        True,
    ),
    (_attr("simulated", 7), "root attribute simulated is 7, not 0 or 1", True),
    (
        _attr("sim_trace_names", "[1, 2]"),
        "root attribute sim_trace_names is '[1, 2]', not a JSON list of names",
        True,
    ),
    (
        _attr("test.unbalance_mass_kg", np.inf),
        "root attribute test.unbalance_mass_kg is inf, not a finite number",
        True,
    ),
    (
        lambda f: f["channels/lvdt_x"].attrs.__setitem__("calibration_scale", "big"),
        "/channels/lvdt_x attribute calibration_scale is 'big', not a number",
        True,
    ),
    (
        lambda f: f["channels/lvdt_x"].attrs.__setitem__("calibration_offset", np.inf),
        "/channels/lvdt_x attribute calibration_offset is inf",
        True,
    ),
    (
        _events_at(4_600_000_000_000_000_000),
        "/events/sample_index row 0 is 4600000000000000000, not a sample of the recording "
        "(0 to 2000)",
        True,
    ),
    (_events_at(-3), "/events/sample_index row 0 is -3", True),
    (
        _gaps([(10, 10), (15, 10)]),
        "/gaps has gaps that overlap (one ends at 20, one starts at 15)",
        True,
    ),
    (_gaps([(-1, 10)]), "/gaps/first_index has -1, not a sample of the recording", True),
    (_gaps([(10, 0)]), "/gaps/count has 0 for the gap at 10, not a count of 1 or more", True),
    (
        _gaps([(5000, 10)]),
        "/gaps/first_index has 5000, not a sample of the recording (0 to 1000)",
        True,
    ),
    (
        _longer_trace,
        "its model traces are longer than its 1000 samples a channel (model_lvdt_x 1050)",
        True,
    ),
]


@pytest.mark.parametrize(("change", "problem", "salvaged"), REFUSED)
def test_a_field_the_format_does_not_allow_is_refused_naming_it(
    tmp_path: Path, change: Change, problem: str, salvaged: bool
) -> None:
    path = _make(tmp_path, change)
    with pytest.raises(DamagedRecordingError) as raised:
        Recording.open(path)
    message = str(raised.value)
    assert message.startswith(f"{path} is damaged: ") and problem in message
    assert ("--salvage" in message) == salvaged
    if not salvaged:
        with pytest.raises(DamagedRecordingError):
            Recording.open(path, salvage=True)
        return
    with Recording.open(path, salvage=True) as rec:
        assert rec.n_samples == 1000 and rec.read_indices(0, 1000).shape == (3, 1000)
        assert any(
            problem.split(" is ")[0].split(" has ")[0] in notice for notice in rec.notices
        ) or any("model traces" in notice for notice in rec.notices), rec.notices


def test_a_gap_or_an_event_at_the_very_end_is_the_format_s(tmp_path: Path) -> None:
    path = _make(tmp_path, lambda f: (_gaps([(1000, 20)])(f), _events_at(1000)(f)))
    with Recording.open(path) as rec:
        assert rec.notices == [] and rec.gaps[-1].first_index == 1000


def test_an_event_stamped_within_a_second_past_the_last_sample_is_the_runs_end(
    tmp_path: Path,
) -> None:
    # A writer before format 1.3 kept the run's last event a block after its last stored
    # sample: such a closed file still opens whole; further past the end is damage.
    rate = 1000  # tests.recordings.support.RATE
    (tmp_path / "further").mkdir()
    path = _make(tmp_path, _events_at(1000 + rate))
    with Recording.open(path) as rec:
        assert rec.notices == [] and rec.events[-1].sample_index == 1000 + rate
    path = _make(tmp_path / "further", _events_at(1000 + rate + 1))
    with pytest.raises(DamagedRecordingError, match="row 0 is 2001, not a sample"):
        Recording.open(path)


@pytest.mark.parametrize("command", ["info", "export", "replay", "plot", "recover", "fit"])
def test_every_command_says_the_field_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    path = _make(tmp_path, _attr("sample_rate_hz", 1e-300))
    code, _, err = run_cli(capsys, command, str(path))
    assert code == 2 and err.count("\n") == 1, err
    assert "root attribute sample_rate_hz is 1e-300" in err


def test_text_that_is_not_utf_8_reads_as_replacement_characters(tmp_path: Path) -> None:
    # h5py hands such bytes back as a str of lone surrogates, which no file or console takes
    # (hwm recover failed writing them into its copy).
    path = _make(tmp_path, lambda f: (_attr("notes", b"ok \x80")(f), _attr("operator", b"\xff")(f)))
    with Recording.open(path) as rec:
        assert (rec.metadata.notes, rec.metadata.operator) == ("ok \ufffd", "\ufffd")
