"""Playback of a recording's own model traces, for a replay that only needs the figures.

A recording made by the session holds, beside the volts, the speed the model was run at and the
model's traces (``/sim``: ``speed_rpm``, ``model_<channel>``, ``model_energy_j``,
``model_angle_rad``, or the unwrapped ``model_phase_rad`` of a recording before format 1.2).
Replaying it with ``PlaybackSpeedStage`` and ``PlaybackModelStage`` in
place of the speed and model stages gives the comparison those traces back, block by block,
instead of estimating the speed and integrating the model again: the same revolutions and
summary as a live replay (float32 storage aside), at any block size, so the replay can read
the file in large blocks and the per-block cost (the model, the speed estimate, the stages'
overhead) stops dominating. ``playback_unavailable`` says when a recording cannot be played
back (then the replay runs the live stages).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from recordings import Recording, RecordingBase
from rig.analysis.speed.estimate import SpeedEstimate, SpeedSource
from rig.analysis.speed.orbit import orbit_phase_offset
from rig.config import RigConfig
from rig.session.context import (
    MODEL_ANGLE_TRACE,
    MODEL_ENERGY_TRACE,
    MODEL_PHASE_TRACE,
    SPEED_TRACE,
    BlockContext,
    FloatArray,
    Report,
    model_trace_name,
)
from rig.session.model import ModelStage
from rig.session.speed import SpeedStage
from rig.session.stored_phase import PhaseUnwrapper, wrapped_phase
from sim import rpm_to_rad_s


def needed_traces(config: RigConfig) -> tuple[str, ...]:
    """The traces a playback reads, the model's angle aside (``angle_trace``)."""
    mapped = [c for c in config.channels if c.sensor in ("lvdt", "spring_cell", "damper_cell")]
    return (SPEED_TRACE, *(model_trace_name(c.name) for c in mapped), MODEL_ENERGY_TRACE)


def angle_trace(recording: Recording) -> str | None:
    """The recording's trace of the model's angle: wrapped (format 1.2 on), else unwrapped."""
    have = set(recording.sim_trace_names)
    return next((name for name in (MODEL_ANGLE_TRACE, MODEL_PHASE_TRACE) if name in have), None)


def playback_unavailable(recording: RecordingBase, config: RigConfig) -> str:
    """Why ``recording`` cannot be played back with ``config`` ("" when it can)."""
    if not isinstance(recording, Recording):
        return "not an HDF5 recording"
    if config.uninstrumented_dampers:
        # The compared E_d is then over the instrumented dampers only: not a recorded trace.
        return "the rig file has dampers without a load cell"
    if config.lvdt("x") is None or config.lvdt("y") is None:
        return "the rig file has no LVDT pair"
    have = set(recording.sim_trace_names)
    missing = [name for name in needed_traces(config) if name not in have]
    if missing:
        return f"the recording holds no model trace {missing[0]!r}"
    if angle_trace(recording) is None:
        return f"the recording holds no model trace {MODEL_ANGLE_TRACE!r}"
    if recording.gaps:
        return "the recording has gaps"
    return ""


class RecordedTraces:
    """The recording's model traces over one block at a time (the last block's kept, as both
    playback stages ask for it)."""

    def __init__(self, recording: Recording, config: RigConfig, extra: Sequence[str] = ()) -> None:
        self._recording = recording
        angle = angle_trace(recording)
        assert angle is not None  # playback_unavailable: the recording has one
        self.angle = angle
        self._names = (*needed_traces(config), angle, *extra)
        self._at: tuple[int, int] = (-1, -1)
        self._values: dict[str, FloatArray] = {}

    def block(self, first_index: int, n: int) -> dict[str, FloatArray]:
        if self._at != (first_index, n):
            values = self._recording.read_sim_indices(first_index, first_index + n)
            self._values = {name: values[name] for name in self._names}
            self._at = (first_index, n)
        return self._values


class PlaybackSpeedStage(SpeedStage):
    """The speed the model was run at, from the recording; its source is the one the rig file
    gives the live stage (tach, monitor or LVDT orbit)."""

    def __init__(
        self,
        config: RigConfig,
        sample_rate_hz: float,
        source_channels: Sequence[str],
        recorded: RecordedTraces,
    ) -> None:
        super().__init__(config, sample_rate_hz, source_channels, drives=False)
        self._recorded = recorded
        self._source: SpeedSource = (
            "tach" if self.tach is not None else "monitor" if self._monitor is not None else "orbit"
        )

    def process(self, block: BlockContext) -> Sequence[Report]:
        rpm = np.nan_to_num(self._recorded.block(block.first_index, block.n)[SPEED_TRACE])
        speed = SpeedEstimate(rpm_to_rad_s(rpm), self._source, True)
        block.speed = speed
        self.last = speed
        self.sources.add(speed.source)
        block.quantities["speed_rpm"] = rpm
        if self.trace_names:
            block.traces[SPEED_TRACE] = rpm
        return ()


class PlaybackModelStage(ModelStage):
    """The model's traces as recorded, in place of integrating the model again; the model
    residual quantities are computed from them as the live stage does."""

    def __init__(self, config: RigConfig, sample_rate_hz: float, recorded: RecordedTraces) -> None:
        super().__init__(config, sample_rate_hz)
        self._recorded = recorded
        self._empty = self.model.advance(np.zeros(0), np.zeros(0))  # the rig's axes, no state
        # Blocks come in order; a replay started mid-run loses only whole turns, which no figure
        # reads (revolutions are counted from where the replay starts).
        self._phase = PhaseUnwrapper()

    def warm_up(self) -> None:
        return None  # nothing is integrated

    def process(self, block: BlockContext) -> Sequence[Report]:
        values = self._recorded.block(block.first_index, block.n)
        x_mm = values[model_trace_name(self._mapped_lvdt("x"))]
        y_mm = values[model_trace_name(self._mapped_lvdt("y"))]
        x, y = x_mm * self._si_x, y_mm * self._si_y
        times = block.times_s()
        states = np.empty((block.n, 6), order="F")  # filled and read by columns
        states[:, 0], states[:, 1] = x, y
        # Velocities are not recorded: the figures do not use them (the load cells' model
        # forces are recorded); differences of the positions stand in.
        states[:, 2] = np.gradient(x, times) if block.n > 1 else 0.0
        states[:, 3] = np.gradient(y, times) if block.n > 1 else 0.0
        states[:, 4] = self._phase.unwrap(values[self._recorded.angle])
        states[:, 5] = values[MODEL_ENERGY_TRACE]
        trace = dataclasses.replace(
            self._empty, times_s=times, omega_rad_s=block.omega, states=states
        )
        block.trace = trace
        ix, iy = self._ix, self._iy
        if ix is not None and iy is not None and self._armed(block):
            self._residuals(block, block.si[ix], block.si[iy], x, y)
        rows = {c.name: values[model_trace_name(c.name)] for c in self._mapped}
        block.model_rows = rows
        block.model_energy_j = trace.dissipated_energy_j
        if self._record:
            for name, row in rows.items():
                block.traces[model_trace_name(name)] = row
            block.traces[MODEL_ENERGY_TRACE] = trace.dissipated_energy_j
            block.traces[MODEL_ANGLE_TRACE] = wrapped_phase(trace.phase_rad)
        return ()

    def _mapped_lvdt(self, axis: str) -> str:
        channel = self.config.lvdt(axis)
        assert channel is not None  # playback_unavailable: the rig file has both LVDTs
        return channel.name

    @property
    def _si_x(self) -> float:
        channel = self.config.lvdt("x")
        assert channel is not None
        return float(channel.si_per_unit)

    @property
    def _si_y(self) -> float:
        channel = self.config.lvdt("y")
        assert channel is not None
        return float(channel.si_per_unit)

    def _armed(self, block: BlockContext) -> bool:
        return self._residual_armed(block)

    def _residuals(
        self, block: BlockContext, x: FloatArray, y: FloatArray, mx: FloatArray, my: FloatArray
    ) -> None:
        residual_mm = float(np.sqrt(np.mean((x - mx) ** 2 + (y - my) ** 2)) * 1e3)
        if np.isfinite(residual_mm):
            block.quantities["model_residual_mm"] = residual_mm
        _, model_radius = orbit_phase_offset(x, y, mx, my)
        if model_radius >= self._min_orbit_m:
            dx = (x - x.mean()) - (mx - mx.mean())
            dy = (y - y.mean()) - (my - my.mean())
            residual_pct = float(np.sqrt(np.mean(dx * dx + dy * dy))) / model_radius * 100
            if np.isfinite(residual_pct):
                block.quantities["model_residual_pct"] = residual_pct
