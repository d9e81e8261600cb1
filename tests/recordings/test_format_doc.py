"""The format document and the code describe the same version and layout."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import numpy as np
import pytest

from daq.clock import ManualClock
from recordings import RecordingWriter
from recordings import format as fmt

from .support import NAMES, RATE, block, channels, expected, metadata

DOC = Path(__file__).resolve().parents[2] / "docs" / "recording-format.md"


def test_the_document_states_the_version_the_code_writes() -> None:
    text = DOC.read_text(encoding="utf-8")
    assert text.splitlines()[0] == f"# hwm-rig recording format, version {fmt.FORMAT_VERSION}"
    assert f"`{fmt.FORMAT_NAME}`" in text


def test_the_document_names_every_group_and_limit() -> None:
    text = DOC.read_text(encoding="utf-8")
    for name in (
        fmt.CHANNELS_GROUP,
        fmt.SIM_GROUP,
        fmt.OVERVIEW_GROUP,
        fmt.EVENTS_GROUP,
        fmt.GAPS_GROUP,
        fmt.CONFIG_DATASET,
        fmt.COMPLETE_DATASET,
        fmt.RUN_UP_GROUP,
        fmt.RUN_UP_STORED_DATASET,
    ):
        assert f"/{name}" in text, name
    for name, units, _ in fmt.RUN_UP_COLUMNS:  # each column in the table with its units
        row = next(line for line in text.splitlines() if f"`{name}`" in line and "|" in line)
        assert f"| {units} " in row, name
    assert f"fixed {fmt.KIND_LENGTH}-byte" in text and f"fixed {fmt.MESSAGE_LENGTH}-byte" in text
    assert f"{fmt.OVERVIEW_BASE} × {fmt.OVERVIEW_RATIO}^k" in text
    assert f"k = 0 … {fmt.OVERVIEW_LEVELS - 1}" in text


def _python_example() -> str:
    text = DOC.read_text(encoding="utf-8")
    start = text.index("```python\n") + len("```python\n")
    return text[start : text.index("```", start)]


class _FakeDataFrame:
    """Just enough of pandas.DataFrame for the document's example (pandas is not a dependency)."""

    def __init__(self, columns: dict[str, object]) -> None:
        self.columns = columns
        self.index: object = None

    def __len__(self) -> int:
        return len(next(iter(self.columns.values())))  # type: ignore[arg-type]


def test_the_python_example_reads_a_recording_without_hwm_rig(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "run.h5"
    writer = RecordingWriter(path, channels(), RATE, metadata(), clock=ManualClock())
    with writer:
        writer.submit(block(0, 250))
        writer.add_event(10, "mark", "dwell é")
    monkeypatch.setitem(sys.modules, "pandas", types.SimpleNamespace(DataFrame=_FakeDataFrame))
    scope: dict[str, object] = {}
    exec(_python_example().replace('"run.h5"', repr(str(path))), scope)
    df, events = scope["df"], scope["events"]
    assert isinstance(df, _FakeDataFrame) and isinstance(events, _FakeDataFrame)
    assert list(df.columns) == list(NAMES)  # acquisition order
    np.testing.assert_array_equal(
        np.vstack([df.columns[n] for n in NAMES]), expected([block(0, 250)], 250)
    )
    np.testing.assert_allclose(df.index, np.arange(250) / RATE)  # type: ignore[arg-type]
    assert events.columns["message"] == ["dwell é"] and events.columns["kind"] == ["mark"]


def test_the_document_states_the_writers_flush_interval_and_required_attributes() -> None:
    import inspect

    import recordings.writer as writer_module

    text = " ".join(DOC.read_text(encoding="utf-8").split())
    default = inspect.signature(RecordingWriter).parameters["flush_interval_s"].default
    assert f"(default {default:g} s;" in text
    assert f"every {writer_module._IDLE_POLL_S * 1000:g} ms" in text
    assert "at least once a second" not in text
    required = ", ".join(f"`{name}`" for name in fmt.REQUIRED_ROOT_ATTRIBUTES[:-1])
    assert f"{required} and `{fmt.REQUIRED_ROOT_ATTRIBUTES[-1]}` are required" in text
    assert "hwm export [--csv] run.h5 [-o OUT]" in text
