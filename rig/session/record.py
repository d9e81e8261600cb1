"""Stage 5, record: the block and the traces the stages before added go to the recording
(rig/session/recording_sink.py: everything, or windows around events); the run's events and
gaps too.

The recorder's queue refuses a block when full: that is a fault (the block's samples are
recorded as a gap, the run ends), except for a source no clock paces, which acquires nothing
while the session waits and so waits for the recorder instead.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from pathlib import Path
from typing import Literal

import numpy as np

from daq import BlockSource
from recordings import (
    ChannelInfo,
    RecorderError,
    RecordingBase,
    RecordingMetadata,
    RecordingWriter,
)
from recordings import format as fmt
from rig.analysis.run_up import RunUpPoint
from rig.calibration.history import Calibration
from rig.config import RigConfig
from rig.session.context import BlockContext, Report, SessionEvent
from rig.session.recording_sink import ContinuousSink, EventWindowSink, Sink

WriterFactory = Callable[[Path, int], RecordingWriter]
# How long a submit may wait for room in the writer's queue when no clock paces the source.
UNPACED_WAIT_S = 10.0


@dataclass(frozen=True, slots=True)
class RecordingPlan:
    """Where and how to record: ``mode`` "all" or "events" (windows around events)."""

    path: Path
    metadata: RecordingMetadata = field(default_factory=RecordingMetadata)
    mode: Literal["all", "events"] = "all"


def channel_infos(
    config: RigConfig, calibration: Calibration, source: BlockSource, *, tach: bool
) -> list[ChannelInfo]:
    """The recording's channel table: every source channel, its volts' calibration."""
    infos = []
    by_name = {c.name: c for c in config.channels}
    for name in source.channel_names:
        c = by_name.get(name)
        if c is None:  # the speed row
            infos.append(ChannelInfo(name, units="Hz" if tach else "V", range_v=math.nan))
            continue
        cal = calibration.get(name)
        infos.append(
            ChannelInfo(
                name=name,
                physical_channel=c.physical_channel,
                units="V",
                range_v=c.range_v,
                calibration=cal.info(),
            )
        )
    return infos


class RecordStage:
    name = "record"
    trace_names: tuple[str, ...] = ()

    def __init__(
        self,
        plan: RecordingPlan,
        config: RigConfig,
        infos: Sequence[ChannelInfo],
        trace_names: Sequence[str],
        sample_rate_hz: float,
        *,
        paced: bool,
        writer_factory: WriterFactory | None = None,
    ) -> None:
        self.plan = plan
        self.config = config
        self.infos = tuple(infos)
        self.sim_names = tuple(trace_names)
        self.rate = float(sample_rate_hz)
        self._paced = paced
        self._factory = writer_factory
        self.sink: Sink | None = None
        self.refused: list[tuple[int, int]] = []  # (first, count) of blocks the recorder refused

    def open(self, start_time_utc: datetime) -> None:
        """Create the recording (or arm the event windows); raises RecorderError."""
        plan = self.plan
        metadata = plan.metadata
        if not metadata.config_text:
            metadata = dataclasses.replace(metadata, config_text=self.config.text)
        queue_blocks = 2 * self.config.session.recorder_queue_blocks

        def default_factory(path: Path, first_index: int) -> RecordingWriter:
            # Sample i of the file is at start_time_utc + i / rate (docs/recording-format.md):
            # an event window's file starts at its first sample's time, not when it was opened.
            start = start_time_utc + timedelta(seconds=first_index / self.rate)
            return RecordingWriter(
                path,
                self.infos,
                self.rate,
                metadata,
                queue_blocks=queue_blocks,
                sim_trace_names=self.sim_names,
                first_index=first_index,
                start_time_utc=start,
                # The run's result is kept in a recording of the whole run, not in a window.
                run_up=plan.mode == "all",
            )

        factory = self._factory or default_factory
        wait_s = 0.0 if self._paced else UNPACED_WAIT_S
        if plan.mode == "events":
            s = self.config.session
            self.sink = EventWindowSink(
                plan.path, factory, self.rate, s.pre_trigger_s, s.post_trigger_s, wait_s
            )
        else:
            self.sink = ContinuousSink(plan.path, factory, wait_s)

    def process(self, block: BlockContext) -> Sequence[Report]:
        sink = self.sink
        if sink is None:
            return ()
        traces = {name: block.traces[name] for name in self.sim_names if name in block.traces}
        try:
            sink.submit(block.block, traces)
        except RecorderError:
            first, count = sink.refused or (block.first_index, block.n)
            self.refused.append((first, count))
            with contextlib.suppress(Exception):
                sink.gap(first, count)
            raise
        return ()

    def event(self, event: SessionEvent) -> None:
        """Raises RecorderError when the recording cannot take it; an event before an event
        window's first sample is not recorded in that window."""
        if self.sink is None:
            return
        with contextlib.suppress(ValueError):
            self.sink.event(event.sample_index, event.kind, event.message)

    def gap(self, first_index: int, count: int) -> None:
        if self.sink is not None:
            self.sink.gap(first_index, count)

    def store_run_up(self, points: Sequence[RunUpPoint]) -> None:
        """The run-up curve, kept in the recording as it is closed (``/result/run_up``)."""
        if self.sink is not None:
            # A writer that has failed says so when it is closed; the curve is only lost then.
            with contextlib.suppress(RecorderError):
                self.sink.store_run_up(run_up_columns(points))

    @property
    def paths(self) -> tuple[Path, ...]:
        return self.sink.paths if self.sink is not None else ()

    @property
    def flushed_samples(self) -> int:
        return self.sink.flushed_samples if self.sink is not None else 0

    @property
    def queue_high_water(self) -> int:
        """The most items the recorder's queue held at once (each window's, in event mode)."""
        return self.sink.queue_high_water if self.sink is not None else 0

    @property
    def held_bytes(self) -> int:
        """The memory the open recorder keeps for data: it grows only with the queue's high
        water (``RecordingWriter.held_bytes``)."""
        return self.sink.held_bytes if self.sink is not None else 0

    def close(self) -> RecorderError | None:
        return self.sink.close() if self.sink is not None else None


def run_up_columns(points: Sequence[RunUpPoint]) -> dict[str, np.ndarray]:
    """The curve as the recording's columns (``recordings.format.RUN_UP_COLUMNS``)."""
    return {
        name: np.array([getattr(p, name) for p in points], dtype=dtype)
        for name, _, dtype in fmt.RUN_UP_COLUMNS
    }


def recorded_run_up(recording: RecordingBase) -> tuple[RunUpPoint, ...] | None:
    """The run-up curve the recording keeps, or None when it keeps none (an older recording,
    a TDMS file, a run killed before its end, an event window): then compute it from the
    revolutions (``rig.analysis.run_up.run_up``)."""
    columns = recording.run_up
    return None if columns is None else RunUpPoint.from_columns(columns)
