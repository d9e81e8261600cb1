"""What the parts of the live window share: the attributes and methods one part sets or
defines and another uses (``gui.live_window.LiveWindow`` is made of ``gui.live_controls``,
``gui.live_plots`` and ``gui.live_drawing`` over this base)."""

from __future__ import annotations

from abc import abstractmethod
from collections import deque
from typing import TYPE_CHECKING, Any

from PySide6.QtWidgets import QCheckBox, QLabel, QListWidget, QMainWindow, QPushButton

from gui.background import BackgroundCall
from gui.comparison_table import ComparisonTable
from gui.decimate import ColumnStrip
from gui.frame_pacing import DisplayClock, FramePacer
from gui.plots import Curve, Ranges
from rig.config import RigConfig
from rig.figures.style import TRIPPED_COLOUR
from rig.live_process import LiveProcess, SharedRing
from rig.session.live_run import LiveRequest

if TYPE_CHECKING:
    import pyqtgraph as pg

    from gui.live_plots import RingCurve, TimedGraphics
    from gui.revolution_view import RevolutionView
    from gui.scrolling_traces import ScrollingTraces


class LiveBase(QMainWindow):
    """The live window's shared state (declared here, set by ``LiveWindow.__init__`` and the
    parts' builders)."""

    request: LiveRequest
    config: RigConfig
    session: LiveProcess | None
    _starting: LiveProcess | None
    _tare: BackgroundCall | None
    pacer: FramePacer
    display_clock: DisplayClock
    frames_drawn: int
    _events_seen: int
    _revolutions_drawn: int
    _setpoints: deque[tuple[float, float]]
    _setpoint_seen: float
    _setpoint_until: float
    _unacknowledged: int
    _tail: SharedRing | None
    _strip: ColumnStrip | None
    _orbit: tuple[Any, Any] | None
    _orbit_revolutions: int
    _range_keeper: Ranges
    _speed_row: int | None
    _shown_s: float | None
    _slow_turn: int
    _placed_s: float | None
    _drift_marks: list[tuple[float, list[pg.InfiniteLine]]]
    _window_s: float
    # the plots (gui.live_plots)
    graphics: TimedGraphics
    time_plots: list[pg.PlotItem]
    plots: dict[str, pg.PlotItem]
    curves: list[RingCurve]
    _axis_rows: dict[str, list[int]]
    _scrolling: dict[str, ScrollingTraces]
    _names: list[str]
    speed_curve: RingCurve
    setpoint_curve: Curve
    orbit_plot: pg.PlotItem
    orbit_measured: Curve
    orbit_model: Curve
    energy_plot: pg.PlotItem
    energy_measured: Curve
    energy_model: Curve
    runup_plot: pg.PlotItem
    runup: list[Curve]
    revolution_view: RevolutionView
    # the controls (gui.live_controls)
    table: ComparisonTable
    status: QLabel
    message: QLabel
    alarm_list: QListWidget
    reset_button: QPushButton
    drive_enable: QCheckBox

    # What one part defines and another calls: abstract, so that mypy refuses a window that
    # lacks one or defines it with another signature (a QMainWindow cannot take ABCMeta, whose
    # metaclass conflicts with Qt's; mypy checks abstract methods without it).
    @property
    @abstractmethod
    def simulated(self) -> bool: ...

    @abstractmethod
    def start_run(self) -> None: ...

    @abstractmethod
    def _build_plots(self) -> None: ...

    @abstractmethod
    def _title(self, state: str) -> None: ...

    @abstractmethod
    def _banner(self, text: str, colour: str) -> None: ...

    @abstractmethod
    def _buttons(self, running: bool) -> None: ...

    @abstractmethod
    def _full_frame(self) -> None: ...

    @abstractmethod
    def _say(self, text: str, colour: str = TRIPPED_COLOUR) -> None: ...
