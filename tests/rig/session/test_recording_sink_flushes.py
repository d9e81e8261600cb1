"""Whatever moment a run is killed at, the recording's model traces are as long as its channels:
every flush the writer makes during a run leaves them of one length."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from recordings import RecordingMetadata, RecordingWriter
from recordings.store import RecordingStore
from rig.session import Session
from tests.rig.session_helpers import config_with, sim_session


class TickingClock:
    """Moves 0.2 s at every reading: the writer flushes every few items, at every phase of the
    block-then-traces order, without sleeping."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        self.t += 0.2
        return self.t

    def sleep_until(self, deadline: float) -> None:
        self.t = max(self.t, deadline)


@pytest.mark.parametrize("record_model", [True, False])
def test_every_flush_leaves_the_model_traces_as_long_as_the_channels(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, record_model: bool
) -> None:
    flushes: list[tuple[int, int]] = []
    original = RecordingStore.flush

    def flush(self: RecordingStore) -> None:
        flushes.append((self.n_samples, self.sim_samples()))
        original(self)

    monkeypatch.setattr(RecordingStore, "flush", flush)
    ref: list[Session] = []

    def factory(path: Path, first_index: int) -> RecordingWriter:
        record = ref[0].record
        assert record is not None
        return RecordingWriter(
            path,
            record.infos,
            ref[0].rate,
            RecordingMetadata(),
            sim_trace_names=record.sim_names,
            first_index=first_index,
            clock=TickingClock(),
            queue_blocks=1000,
        )

    def change(d: dict[str, Any]) -> None:
        d["session"]["record_model"] = record_model

    session, _, _ = sim_session(config_with(change), 4.0, tmp_path / "f.h5", writer_factory=factory)
    ref.append(session)
    assert session.run().ok
    assert len(flushes) >= 8
    assert all(channels == traces for channels, traces in flushes), flushes
