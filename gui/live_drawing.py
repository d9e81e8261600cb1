"""The live window's frames: the display ring's newest samples into the scrolling traces, the
setpoint and the energy moved under the time axis, the orbit, and the slow refresh (ranges, the
revolution plots, the table, the alarms, the banner and the status line)."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg
from PySide6.QtCore import Qt, Slot
from PySide6.QtWidgets import (
    QListWidgetItem,
)

from gui.decimate import ColumnStrip, min_max
from gui.live_base import LiveBase
from gui.plots import (
    LINE_KEY,
    Line,
    data_range,
    pixel_columns,
    title_html,
)
from gui.scrolling_traces import envelope_columns
from rig.analysis.run_up import binned_run_up
from rig.figures.style import (
    NORMAL_COLOUR,
    TRIPPED_COLOUR,
    WARNING_COLOUR,
)
from rig.live_process import LiveProcess
from rig.session import SessionEvent, Snapshot

ALARM_KINDS = ("alarm", "interlock", "fault", "drift")
# The slow refresh's parts, done in turn, one a frame: the traces' ranges (and envelope or
# waveform), E_d and the run-up, the table, the alarms, the banner and the status line.
SLOW_PARTS = ("ranges", "revolutions", "state")
# A drift decision: a dashed line across the time plots at its time, until it scrolls out.
DRIFT_MARK_STYLE = Qt.PenStyle.DashLine
# the key over the traces drawn as envelopes (gui.scrolling_traces): min/max over a revolution
ENVELOPE_KEY = "▮ measured&nbsp;&nbsp;╍ model: min/max over each revolution"


class LiveDrawing(LiveBase):
    """The drawing part of ``gui.live_window.LiveWindow`` (a mixin of it)."""

    @property
    def frame_seconds(self) -> deque[float]:
        """The latest frames' times, each its update and the paint that showed it."""
        return self.pacer.frame_seconds

    @Slot()
    def redraw(self) -> None:
        """One frame, when one is due (``gui.frame_pacing``): the ring's newest samples into
        the curves, the traces moved to the display clock's time (a frame at every tick while
        the run goes, not one a block), and a part of the slow refresh when one is due."""
        self._frame(every_part=False)

    def _frame(self, *, every_part: bool) -> None:
        session = self.session
        if session is None or not self.pacer.frame_due():
            return
        began = self.pacer.update_began()
        snap = session.snapshot()
        parts = self._slow_parts(every_part)
        drew = False
        # Plots nobody can see (a minimised window, the other tab) are left as they are: the
        # next frame shown reads the ring from where this one left off.
        if self._plots_visible():
            drew = self._draw_traces(session, snap, "ranges" in parts, began)
        if self.revolution_view.visible():
            drew |= self.revolution_view.draw(session)
        if "revolutions" in parts:
            # E_d on the traces' time base: the time they show
            shown = self._shown_s if self._shown_s is not None else snap.time_s
            drew |= self._draw_revolutions(session, shown)
        if "state" in parts:
            self._draw_state(session, snap)
            if snap.state in ("finished", "failed") or self._view_whole(snap):
                self._full_frame()
        self.frames_drawn += 1
        self.pacer.update_ended(began, changed=drew)

    def _slow_parts(self, every_part: bool) -> tuple[str, ...]:
        """The parts of the slow refresh this frame does: one at a time, in turn (each every
        ``SLOW_S``), so that no frame does them all (together 8-10 ms, a frame's slot and more:
        the next frame came late, 3 a second); all of them for a frame drawn at once."""
        if not self.pacer.slow_due():
            return ()
        if every_part:
            return SLOW_PARTS
        turn = self._slow_turn
        self._slow_turn = (turn + 1) % len(SLOW_PARTS)
        return (SLOW_PARTS[turn],)

    def _view_whole(self, snap: Snapshot) -> bool:
        """Whether the view shown is drawn whole: the traces over the whole time window and a
        revolution compared; the last revolutions, as many as it shows."""
        if self.revolution_view.visible():
            return self.revolution_view.whole()
        return (
            snap.time_s >= self._window_s
            and self._revolutions_drawn > 0
            and self._orbit is not None
        )

    def draw_now(self) -> None:
        """Everything drawn now, whatever the pacing: the traces, the revolutions, the state."""
        self.pacer.reset()
        self._frame(every_part=True)

    def _plots_visible(self) -> bool:
        return self.graphics.isVisible() and not self.isMinimized()

    def _ring_strip(self, session: LiveProcess) -> ColumnStrip | None:
        """The display ring's min/max columns (two points per pixel column of the time window
        shown), fed with the samples that came since the last frame only (the ring's tail)."""
        ring = session.display
        columns = pixel_columns(self.time_plots[0])
        x0, x1 = self.time_plots[0].vb.viewRange()[0]
        span = min(max(x1 - x0, 1e-3), ring.capacity / ring.rate)
        per = max(1, -(-round(span * ring.rate) // columns))
        strip = self._strip
        if strip is None or strip.columns != columns or strip.per != per:
            strip = self._strip = ColumnStrip(len(ring.names), per, columns, ring.rate)
        tail = self._tail if self._tail is not None else ring
        first, data = tail.read_since(strip.end_index or 0)
        strip.push(first, data)
        if strip.end_index is None:
            return None
        return strip

    def _draw_traces(self, session: LiveProcess, snap: Snapshot, slow: bool, wall: float) -> bool:
        """The traces at the display clock's time; True when anything moved (a paint follows)."""
        strip = self._strip
        before = strip.end_index if strip is not None else None
        strip = self._ring_strip(session)
        if strip is None or strip.end_index is None:
            return False
        newest = strip.end_index / strip.rate
        shown = self.display_clock.shown(wall, newest)
        if snap.state in ("finished", "failed"):
            shown = newest  # the run's end: its last sample shown, not a lag behind it
        if slow:
            self._choose_envelope(snap, strip)
        moved = False
        if strip.end_index != before or self._shown_s is None:
            for traces in self._scrolling.values():
                traces.show_strip(strip, shown)
            moved = True
        else:
            for traces in self._scrolling.values():
                moved |= traces.move_to(shown)
        # The setpoint and the drift marks move with the traces, when those moved by a pixel:
        # moved at every frame by less, they would repaint the plots for nothing.
        placed = shown if moved or self._placed_s is None else self._placed_s
        moved |= self._draw_setpoint(snap, placed)
        if placed != self._placed_s and self._drift_marks:
            self._move_drift_marks(placed)
        self._shown_s, self._placed_s = shown, placed
        # The orbit is the last revolution's: drawn again only when a revolution came in.
        if snap.revolutions != self._orbit_revolutions:
            orbit = session.orbit()
            if orbit is not None:
                self._orbit_revolutions = snap.revolutions
                self._orbit = orbit
                measured, model = orbit
                self.orbit_measured.item.setData(measured[0] * 1e3, measured[1] * 1e3)
                self.orbit_model.item.setData(model[0] * 1e3, model[1] * 1e3)
                moved = True
        if slow:
            moved |= self._ranges(strip.lines()[1])
        return moved

    def _choose_envelope(self, snap: Snapshot, strip: ColumnStrip) -> None:
        """Envelopes for a time window of many revolutions, waveforms for a few."""
        x0, x1 = self.time_plots[0].vb.viewRange()[0]
        was = self._scrolling["x"].envelope > 0
        for key, traces in self._scrolling.items():
            if key == "speed":
                continue  # the speed is drawn as it is: a line, not a vibration
            traces.set_envelope(
                envelope_columns(x1 - x0, snap.speed_rpm, strip.per / strip.rate, traces.envelope)
            )
        now = self._scrolling["x"].envelope > 0
        if now != was:  # the key says how the traces are drawn
            key = ENVELOPE_KEY if now else LINE_KEY
            self.plots["x"].setTitle(title_html(f"x (mm) {key}", self.simulated))

    def _draw_setpoint(self, snap: Snapshot, shown: float) -> bool:
        """The setpoints the snapshots gave, as a line in seconds since the start moved under
        the time axis: its path is made again only when the setpoint changed (or once a
        window's length into a hold), not at every frame. True when the line changed."""
        setpoints, now, value = self._setpoints, snap.time_s, snap.setpoint_rpm
        seconds = self.config.session.display_seconds
        changed = False
        if not setpoints:
            setpoints.append((now, value))
            changed = True
        elif now > self._setpoint_seen and value != setpoints[-1][1]:
            if setpoints[-1][0] < self._setpoint_seen:  # held until the frame before this one
                setpoints.append((self._setpoint_seen, setpoints[-1][1]))
            setpoints.append((now, value))
            changed = True
        self._setpoint_seen = max(self._setpoint_seen, now)
        # the window's seconds and the one point before them, so that the line reaches the edge
        while len(setpoints) > 1 and setpoints[1][0] <= now - seconds:
            setpoints.popleft()
            changed = True
        line = self.setpoint_curve.item
        assert isinstance(line, Line)
        if changed or now >= self._setpoint_until:
            # the newest setpoint held on for a window's length: past now, out of view
            self._setpoint_until = now + seconds
            points = np.array([*setpoints, (self._setpoint_until, setpoints[-1][1])])
            line.setData(points[:, 0], points[:, 1])
            changed = True
        if line.pos().x() != -shown:
            line.setPos(-shown, 0.0)
            changed = True
        return changed

    def _place_energy(self, now: float) -> bool:
        """The energy per revolution drawn in seconds since the start and moved under the
        traces' time axis (seconds before ``now``), as the setpoint is: its path is made again
        only when revolutions come. The axis reaches back to the run's start and grows by a
        quarter when the run outgrows it, not at every frame: a new range rebuilds the axis
        and repaints the plot."""
        moved = False
        for curve in (self.energy_measured, self.energy_model):
            if curve.item.pos().x() != -now:
                curve.item.setPos(-now, 0.0)
                moved = True
        reach = max(now, 1.0)
        view_start = self.energy_plot.vb.viewRange()[0][0]
        if -reach < view_start or view_start < -2.0 * reach:
            moved |= self._range_keeper.set(self.energy_plot, 0, -1.25 * reach, 0.0, padding=0.02)
        return moved

    def _ranges(self, rows: Any) -> bool:
        """The plots' ranges to their data; True when one was set (a paint follows)."""
        ranges = self._range_keeper
        changed = False
        for key, plot in self.plots.items():
            indices = list(self._axis_rows.get(key, []))
            for curve in self.curves:
                if curve.row is not None and curve.plot is plot:
                    indices.append(curve.row)
            if key == "speed":
                indices = [self._speed_row] if self._speed_row is not None else []
                span = data_range(rows, indices)
                profile = self.session.profile if self.session is not None else None
                peak = profile.max_rpm if profile is not None else 0.0
                top = max(peak, max((s for _, s in self._setpoints), default=0.0), 10.0)
                if span is not None:
                    top = max(top, span[1])
                changed |= ranges.set(plot, 1, min(span[0], 0.0) if span else 0.0, top * 1.1)
                continue
            span = data_range(rows, sorted(set(indices)))
            if span is not None:
                changed |= ranges.set(plot, 1, *span)
        if self._orbit is not None:
            measured, model = self._orbit
            both = np.concatenate([measured, model], axis=1) * 1e3
            reach = float(np.nanmax(np.abs(both))) * 1.1 if np.isfinite(both).any() else 1.0
            changed |= ranges.set(self.orbit_plot, 0, -reach, reach)
            changed |= ranges.set(self.orbit_plot, 1, -reach, reach)
        return changed

    def _draw_revolutions(self, session: LiveProcess, now: float) -> bool:
        """E_d per revolution and the run-up, from the run's revolution log's columns (one
        array a field, as the run's process keeps them), drawn again when revolutions came;
        True when anything moved (a paint follows)."""
        moved = self._place_energy(now)
        log = session.revolution_log
        count = len(log)
        if count == self._revolutions_drawn:
            return moved
        self._revolutions_drawn = count

        def column(name: str) -> npt.NDArray[np.float64]:
            return log.column(name)[:count]

        ranges = self._range_keeper
        t = column("end_time_s")
        columns = pixel_columns(self.energy_plot)
        measured = column("energy_per_rev_measured_j")
        model = column("energy_per_rev_model_j")
        self.energy_measured.item.setData(*min_max(t, measured, columns))
        self.energy_model.item.setData(*min_max(t, model, columns))
        energy = np.concatenate((measured, model))
        finite = energy[np.isfinite(energy)]
        if finite.size:
            ranges.set(
                self.energy_plot, 1, min(0.0, float(finite.min())), float(finite.max()) * 1.1 + 1e-6
            )
        speeds = column("speed_rpm")
        top = float(np.max(speeds))
        amplitude = 0.0
        fields = (
            "amplitude_x_measured_mm",
            "amplitude_x_model_mm",
            "amplitude_y_measured_mm",
            "amplitude_y_model_mm",
        )
        # The run-up the session's results and the recording keep (rig.analysis.run_up): the
        # rising revolutions in the same speed bins, the same means.
        centres, _, curves = binned_run_up(speeds, column)
        for curve, field in zip(self.runup, fields, strict=True):
            values = curves[field]
            drawn = np.isfinite(values)
            curve.item.setData(centres[drawn], values[drawn])
            if drawn.any():
                amplitude = max(amplitude, float(np.max(values[drawn])))
        ranges.set(self.runup_plot, 0, 0.0, max(top * 1.05, 10.0))
        ranges.set(self.runup_plot, 1, 0.0, max(amplitude * 1.1, 0.1))
        return True

    def _draw_state(self, session: LiveProcess, snap: Snapshot) -> None:
        self.table.show_summary(snap.running_summary)
        for event in session.events[self._events_seen :]:
            self._events_seen += 1
            if event.kind in ALARM_KINDS:
                self._add_alarm(event, session.rate)
            if event.kind == "drift":
                shown = self._shown_s if self._shown_s is not None else snap.time_s
                self._mark_drift(event.sample_index / session.rate, shown)
        if snap.state in ("finished", "failed"):
            state = "run failed" if snap.state == "failed" else "run ended"
        else:
            state = "running"
        self._title(state)
        if snap.interlock_tripped:
            self._banner(f"INTERLOCK TRIPPED: {snap.interlock_reason}", TRIPPED_COLOUR)
        elif snap.error:
            self._banner(f"RUN FAILED: {snap.error}", TRIPPED_COLOUR)
        elif snap.worst_alarm != "normal":
            self._banner(f"interlock ok — alarm: {snap.worst_alarm}", WARNING_COLOUR)
        else:
            self._banner("interlock ok", NORMAL_COLOUR)
        running = not session.wait(0)
        self._buttons(running=running)
        if running:
            self.reset_button.setEnabled(snap.interlock_tripped)
            self.drive_enable.setChecked(snap.drive_enabled)
        self.status.setText(self.status_line(session, snap))

    def _mark_drift(self, time_s: float, shown_s: float) -> None:
        """A dashed line at a drift decision's time on every time plot (seconds before the
        time the traces show at their right edge)."""
        lines = []
        for plot in self.time_plots:
            mark = pg.mkPen(color=WARNING_COLOUR, width=1, style=DRIFT_MARK_STYLE)
            mark.setCosmetic(True)
            line = pg.InfiniteLine(pos=time_s - shown_s, angle=90, pen=mark)
            plot.addItem(line)
            lines.append(line)
        self._drift_marks.append((time_s, lines))

    def _move_drift_marks(self, shown_s: float) -> None:
        seconds = self.config.session.display_seconds
        kept: list[tuple[float, list[pg.InfiniteLine]]] = []
        for time_s, lines in self._drift_marks:
            if shown_s - time_s > seconds:  # scrolled out of view
                for plot, line in zip(self.time_plots, lines, strict=True):
                    plot.removeItem(line)
                continue
            for line in lines:
                line.setValue(time_s - shown_s)
            kept.append((time_s, lines))
        self._drift_marks = kept

    def _add_alarm(self, event: SessionEvent, rate: float) -> None:
        item = QListWidgetItem(f"{event.sample_index / rate:8.2f} s  {event.kind}: {event.message}")
        item.setData(Qt.ItemDataRole.UserRole, "new")
        font = item.font()
        font.setBold(True)
        item.setFont(font)
        colour = TRIPPED_COLOUR if event.kind in ("interlock", "fault") else WARNING_COLOUR
        item.setForeground(pg.mkColor(colour))
        self.alarm_list.addItem(item)
        self.alarm_list.scrollToBottom()
        self._unacknowledged += 1

    def status_line(self, session: LiveProcess, snap: Snapshot) -> str:
        parts = [f"samples {snap.samples_acquired:,} per channel, lost {snap.samples_lost:,}"]
        plan = session.recording
        if plan is not None:
            try:
                size = plan.path.stat().st_size / 1e6
                parts.append(f"file {plan.path.name} {size:.1f} MB")
            except OSError:
                parts.append(f"file {plan.path.name}")
            behind = max(0, snap.samples_acquired - snap.recorder_flushed_samples) / session.rate
            parts.append(f"recorder {behind:.2f} s behind")
        else:
            parts.append("not recording")
        ring = session.display
        held = min(1.0, snap.time_s / max(session.config.session.display_seconds, 1e-9))
        parts.append(f"display buffer {held * 100:.0f} % of {ring.capacity / ring.rate:.0f} s")
        if session.figure_latencies_s:
            parts.append(f"figure latency {session.figure_latencies_s[-1] * 1e3:.0f} ms")
        parts.append(f"speed from {snap.speed_source or '-'}")
        frame_ms = self.pacer.median_ms()
        if frame_ms is not None:
            parts.append(f"frame {frame_ms:.0f} ms")
        return "  ·  ".join(parts)
