"""Playing a recording in the replay window through the session's pipeline (``open_replay``,
the same as `hwm replay`), from the window's start at ×1 or ×N: the pipeline is built on a
thread of its own, and the plots then follow the session's display ring. ``PlayingWindow``
is the part of ``gui.replay_window.ReplayWindow`` that does it."""

from __future__ import annotations

from typing import TYPE_CHECKING

import pyqtgraph as pg
from PySide6.QtCore import Signal, Slot
from PySide6.QtWidgets import QComboBox

from gui.background import BackgroundCall
from gui.decimate import min_max
from gui.file_reader import FileSummary
from gui.plots import Line, pixel_columns
from gui.replay_export import ExportingWindow
from gui.replay_opening import DEFAULT_WINDOW_S

if TYPE_CHECKING:  # the replay pipeline is loaded when Play is first pressed, not to open a file
    from rig.replay.opening import ReplayPlan
    from rig.session import Session


class PlayingWindow(ExportingWindow):
    """Playback in a replay window; what of the window it uses is declared here and set by
    ``ReplayWindow``."""

    # A note from a thread of the window's (the replay being built): said in the message line.
    _note = Signal(str)

    summary: FileSummary | None
    plan: ReplayPlan | None
    config_path: str | None
    channel_map: dict[str, str] | None
    salvage: bool
    region: pg.LinearRegionItem
    position: pg.InfiniteLine
    speed: QComboBox
    detail_plots: list[pg.PlotItem]
    detail_curves: dict[str, Line]
    _player: BackgroundCall | None
    _stoppers: list[BackgroundCall]
    _asked: tuple[float, float, int] | None
    _play_note: str | None

    def _request_window(self) -> None:
        raise NotImplementedError  # the window's: read the window shown again

    def _failed(self, message: str) -> None:
        raise NotImplementedError  # the window's: say what failed

    @property
    def playing(self) -> bool:
        return self.plan is not None

    @property
    def session(self) -> Session | None:
        return self.plan.session if self.plan is not None else None

    @Slot()
    def play(self) -> None:
        summary = self.summary
        if summary is None or self.playing or (self._player and self._player.running):
            return
        start = float(self.region.getRegion()[0])
        speed = float(self.speed.currentData())
        path, config, channel_map = summary.path, self.config_path, self.channel_map
        salvage = self.salvage

        def build() -> ReplayPlan:
            # The pipeline loads now, on this thread: opening the file needed none of it.
            from sim import kernel_is_compiled

            if not kernel_is_compiled():
                self._note.emit(
                    f"replaying from {start:.1f} s at ×{speed:g}: the model is compiled for its "
                    "first run (20-60 s, once) …"
                )
            from rig.replay.opening import open_replay

            plan = open_replay(
                path, config_path=config, channel_map=channel_map, speed=speed, salvage=salvage
            )
            plan.session.source.seek(start)  # type: ignore[attr-defined]
            return plan

        self.message.setText(f"replaying from {start:.1f} s at ×{speed:g} …")
        self._player = BackgroundCall("replay", build, self)
        self._player.done.connect(self._play_started)
        self._player.failed.connect(self._failed)
        self._player.start()

    @Slot(object)
    def _play_started(self, plan: object) -> None:
        from rig.replay.opening import ReplayPlan

        assert isinstance(plan, ReplayPlan)
        self.plan = plan
        self._asked = None  # the plots follow the replay now: the window is read again after
        self.position.setVisible(True)
        for note in plan.notices:
            self.message.setText(f"note: {note}")
        plan.session.start()

    @Slot()
    def stop_playing(self) -> None:
        plan = self.plan
        if plan is None:
            return
        plan.session.stop("replay stopped in the window")
        self.plan = None
        self.position.setVisible(False)

        def finish() -> None:
            # Off this thread: the session's last block may take a moment, and closing the
            # file is h5py's.
            plan.session.wait(10.0)
            plan.recording.close()

        stopper = BackgroundCall("replay-stop", finish, self)
        self._stoppers = [s for s in self._stoppers if s.running] + [stopper]
        stopper.start()
        self._request_window()

    @Slot()
    def _play_frame(self) -> None:
        session = self.session
        if session is None:
            return
        times, rows = session.display.read()
        if times.size:
            columns = pixel_columns(self.detail_plots[0]) if self.detail_plots else 1000
            index = {n: i for i, n in enumerate(session.display.names)}
            # The ring carries the model's orbit as model_x_mm / model_y_mm.
            ring_name = {"model_lvdt_x": "model_x_mm", "model_lvdt_y": "model_y_mm"}
            for name, item in self.detail_curves.items():
                row = index.get(ring_name.get(name, name))
                if row is None:
                    item.setData([], [])
                    continue
                item.setData(*min_max(times, rows[row], columns))
            end = float(times[-1])
            for plot in self.detail_plots:
                plot.blockSignals(True)
                plot.setXRange(end - DEFAULT_WINDOW_S, end, padding=0.0)
                plot.blockSignals(False)
            self.position.setValue(end)
        if session.wait(0):
            done = session.result
            self._play_note = (
                f"replay ended: {done.revolutions} revolutions" if done else "replay ended"
            )
            self.message.setText(self._play_note)
            self.stop_playing()
