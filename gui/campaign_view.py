"""The campaign view: a plan's runs with their state, the next run's instructions, start, skip,
repeat and stop.

A view over ``rig.campaign.runner.Campaign``: the runs' states are the folder's (read again after
every run, never kept here but for the runs skipped in this window), a run is the campaign's
session, and its end is indexed by the campaign. Opening a run's card and writing the report run
on a plain thread (``gui.background``); the GUI thread only polls the running session on a timer
(``Session.wait(0)`` and its snapshot), so it never waits.
"""

from __future__ import annotations

from typing import Any

from PySide6.QtCore import Qt, QTimer, Slot
from PySide6.QtGui import QCloseEvent
from PySide6.QtWidgets import (
    QAbstractItemView,
    QHBoxLayout,
    QLabel,
    QMainWindow,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from gui.background import BackgroundCall
from rig.campaign.configure import RunRig
from rig.campaign.report import write_report
from rig.campaign.runner import Campaign, RunStatus
from rig.figures.style import NORMAL_COLOUR, SIMULATED_COLOUR, SIMULATED_LABEL, WARNING_COLOUR
from rig.session import Session

POLL_MS = 250  # the running session's progress, four times a second
STOP_TIMEOUT_S = 30.0  # a stopped run ends within a block and its recording's close
COLUMNS = ("#", "run", "dampers", "θD (°)", "speeds", "s", "state")
STATE_COLOURS = {"done": NORMAL_COLOUR, "cut": WARNING_COLOUR, "running": "#0072B2"}


class CampaignWindow(QMainWindow):
    """The campaign's window; ``campaign`` is open (its folder locked) and is closed with it."""

    def __init__(self, campaign: Campaign) -> None:
        super().__init__()
        self.campaign = campaign
        self.setWindowTitle(f"hwm campaign — {campaign.plan.name}")
        self._skipped: set[str] = set()
        self._session: Session | None = None
        self._running: RunRig | None = None
        self._opening: BackgroundCall | None = None
        self._reporting: BackgroundCall | None = None
        self._statuses: list[RunStatus] = []
        # The session a background opening started, also when its signal never arrives (the
        # window closed meanwhile): shutdown stops it.
        self._started: list[Session] = []

        heading = QLabel(self._heading_text())
        heading.setTextFormat(Qt.TextFormat.RichText)
        self.table = QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.table.itemSelectionChanged.connect(self._selection_changed)
        self.instructions = QLabel()
        self.instructions.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.instructions.setStyleSheet("font-family: monospace; padding: 6px;")
        self.progress = QLabel("")
        self.start_button = QPushButton("Start")
        self.skip_button = QPushButton("Skip")
        self.repeat_button = QPushButton("Repeat")
        self.stop_button = QPushButton("Stop")
        self.report_button = QPushButton("Write report")
        self.start_button.setToolTip("run the selected run (the next one to do), as instructed")
        self.skip_button.setToolTip("leave the selected run for later (it stays to do)")
        self.repeat_button.setToolTip(
            "run the selected done run again; its recording is kept as <run>.earlier-N.h5"
        )
        self.stop_button.setToolTip("stop the running run cleanly (its recording is cut)")
        self.start_button.clicked.connect(self._start)
        self.skip_button.clicked.connect(self._skip)
        self.repeat_button.clicked.connect(self._repeat)
        self.stop_button.clicked.connect(self._stop)
        self.report_button.clicked.connect(self._write_report)
        buttons = QHBoxLayout()
        for button in (
            self.start_button,
            self.skip_button,
            self.repeat_button,
            self.stop_button,
            self.report_button,
        ):
            buttons.addWidget(button)
        buttons.addStretch(1)
        layout = QVBoxLayout()
        layout.addWidget(heading)
        layout.addWidget(self.table, 1)
        layout.addWidget(QLabel("Next:"))
        layout.addWidget(self.instructions)
        layout.addLayout(buttons)
        layout.addWidget(self.progress)
        body = QWidget()
        body.setLayout(layout)
        self.setCentralWidget(body)
        self.resize(820, 520)

        self._timer = QTimer(self)
        self._timer.setInterval(POLL_MS)
        self._timer.timeout.connect(self._poll)
        self.refresh()

    # -- what is shown ------------------------------------------------------------------------

    def _heading_text(self) -> str:
        c = self.campaign
        text = (
            f"<b>{c.plan.name}</b> — {len(c.rigs)} runs into {c.folder.path} on "
            f"{'the simulated card' if c.device == 'sim' else c.device}"
        )
        if c.device == "sim":
            text += (
                f"&nbsp;&nbsp;<span style='background:{SIMULATED_COLOUR}; color:white'>"
                f"&nbsp;{SIMULATED_LABEL}&nbsp;</span>"
            )
        return text

    def state_of(self, status: RunStatus) -> str:
        if self._running is not None and status.run.name == self._running.run.name:
            return "running"
        if status.state == "pending" and status.run.name in self._skipped:
            return "skipped"
        return status.state

    def refresh(self) -> None:
        """The runs' states read again from the folder, and the next run's instructions."""
        self._statuses = self.campaign.states()
        self.table.setRowCount(len(self._statuses))
        for row, status in enumerate(self._statuses):
            rig, state = status.rig, self.state_of(status)
            values = (
                str(rig.run.index + 1),
                rig.run.name,
                rig.configuration,
                f"{rig.theta_d_deg:g}",
                rig.run.speeds_text(),
                f"{rig.run.seconds:g}",
                state,
            )
            for column, value in enumerate(values):
                item = QTableWidgetItem(value)
                if column == len(values) - 1 and state in STATE_COLOURS:
                    item.setForeground(_brush(STATE_COLOURS[state]))
                self.table.setItem(row, column, item)
        self.table.resizeColumnsToContents()
        if self._running is None:
            following = self.next_run()
            if following is not None:
                self.table.selectRow(following)
        self._selection_changed()

    def next_run(self) -> int | None:
        """The row of the first run still to do and not skipped here (else the first to do)."""
        todo = [i for i, s in enumerate(self._statuses) if s.state != "done"]
        fresh = [i for i in todo if self._statuses[i].run.name not in self._skipped]
        chosen = fresh or todo
        return chosen[0] if chosen else None

    def selected(self) -> RunStatus | None:
        rows = self.table.selectionModel().selectedRows() if self.table.selectionModel() else []
        if not rows:
            return None
        return self._statuses[rows[0].row()]

    def _previous_rig(self, status: RunStatus) -> RunRig | None:
        """The rig as the operator left it: the last done run before this one."""
        done = [s.rig for s in self._statuses[: status.run.index] if s.state == "done"]
        return done[-1] if done else None

    @Slot()
    def _selection_changed(self) -> None:
        status = self.selected()
        running = self._running is not None or self._opening is not None
        if status is None:
            self.instructions.setText("every run is done" if not running else "")
        elif status.state == "done":
            self.instructions.setText(
                f"{status.run.name!r} is done ({status.run.file_name}); Repeat runs it again"
            )
        else:
            self.instructions.setText(
                self.campaign.instructions(status.rig, self._previous_rig(status))
                + "\nthen press Start"
            )
        can_run = status is not None and not running
        self.start_button.setEnabled(can_run and status is not None and status.state != "done")
        self.skip_button.setEnabled(can_run and status is not None and status.state != "done")
        self.repeat_button.setEnabled(can_run and status is not None and status.state == "done")
        self.stop_button.setEnabled(self._session is not None)
        self.report_button.setEnabled(not running and self._reporting is None)

    # -- operator actions ---------------------------------------------------------------------

    @Slot()
    def _start(self) -> None:
        status = self.selected()
        if status is not None and status.state != "done":
            self.start_run(status.rig)

    @Slot()
    def _repeat(self) -> None:
        status = self.selected()
        if status is not None and status.state == "done":
            self.start_run(status.rig, repeat=True)

    @Slot()
    def _skip(self) -> None:
        status = self.selected()
        if status is None:
            return
        self._skipped.add(status.run.name)
        self.progress.setText(f"skipped {status.run.name!r}: it stays to do")
        self.refresh()

    @Slot()
    def _stop(self) -> None:
        if self._session is not None:
            self._session.stop("stopped by the operator (campaign window)")
            self.progress.setText("stopping…")

    def start_run(self, rig: RunRig, *, repeat: bool = False) -> None:
        """Set a cut (or, to repeat, a done) recording aside, open the card and start, off the
        GUI thread; the timer follows the run."""
        self._skipped.discard(rig.run.name)
        campaign = self.campaign

        def open_run() -> Session:
            campaign.prepare(rig.run, repeat=repeat)
            session = campaign.session_for(rig)
            session.start()
            self._started.append(session)
            return session

        self._opening = BackgroundCall(f"campaign-{rig.run.index}", open_run, self)
        self._opening.done.connect(self._opened)
        self._opening.failed.connect(self._failed)
        self._running = rig
        self.progress.setText(f"opening the card for {rig.run.name!r}…")
        self._opening.start()
        self.refresh()

    @Slot(object)
    def _opened(self, session: Session) -> None:
        self._opening = None
        self._session = session
        self._timer.start()
        self._selection_changed()

    @Slot(str)
    def _failed(self, message: str) -> None:
        self._opening = None
        self._running = None
        self.progress.setText(f"not started: {message}")
        self.refresh()

    @Slot()
    def _poll(self) -> None:
        session, rig = self._session, self._running
        if session is None or rig is None:
            self._timer.stop()
            return
        if not session.wait(0):
            snap = session.snapshot()
            self.progress.setText(
                f"{rig.run.name}: {snap.time_s:.1f} of {rig.run.seconds:g} s, "
                f"{snap.speed_rpm:.0f} rpm"
            )
            return
        self._timer.stop()
        result = session.result
        self._session, self._running = None, None
        self._started.clear()
        if result is not None:
            self.campaign.finished(rig, result)
            self.progress.setText(_ended_text(rig, result))
        self.refresh()

    @Slot()
    def _write_report(self) -> None:
        folder, catalog = self.campaign.folder.path, self.campaign.catalog
        self._reporting = BackgroundCall("report", lambda: write_report(folder, catalog), self)
        self._reporting.done.connect(self._reported)
        self._reporting.failed.connect(self._report_failed)
        self._reporting.start()
        self.progress.setText("writing the report…")
        self._selection_changed()

    @Slot(object)
    def _reported(self, path: Any) -> None:
        self._reporting = None
        self.progress.setText(f"report: {path}")
        self._selection_changed()

    @Slot(str)
    def _report_failed(self, message: str) -> None:
        self._reporting = None
        self.progress.setText(f"the report was not written: {message}")
        self._selection_changed()

    # -- closing ------------------------------------------------------------------------------

    def shutdown(self) -> None:
        """A running run stopped and ended, the background work joined, the folder let go."""
        self._timer.stop()
        if self._opening is not None:
            self._opening.join(STOP_TIMEOUT_S)
        session = self._session or (self._started[-1] if self._started else None)
        if session is not None and self._running is not None:
            session.stop("stopped by the operator (the campaign window closed)")
            if not session.wait(STOP_TIMEOUT_S):
                session.abandon(f"the run did not end within {STOP_TIMEOUT_S:g} s of its stop")
            result = session.result
            if result is not None:
                self.campaign.finished(self._running, result)
        self._session, self._running = None, None
        self._started.clear()
        if self._reporting is not None:
            self._reporting.join(STOP_TIMEOUT_S)
        self.campaign.close()

    def closeEvent(self, event: QCloseEvent) -> None:
        self.shutdown()
        super().closeEvent(event)


def _ended_text(rig: RunRig, result: Any) -> str:
    if result.error:
        return f"{rig.run.name!r} FAILED: {result.error} (the rig was put in its safe state)"
    if result.stopped:
        return f"{rig.run.name!r} {result.stopped}: its recording is cut, Start runs it again"
    holds = "; ".join(
        f"{h.speed_rpm:.0f} rpm x {h.figures.amplitude_x_measured_mm:.2f}/"
        f"{h.figures.amplitude_x_model_mm:.2f} mm"
        for h in result.holds
    )
    return f"{rig.run.name!r} done" + (f": {holds} (measured/model)" if holds else "")


def _brush(colour: str) -> Any:
    from PySide6.QtGui import QBrush, QColor

    return QBrush(QColor(colour))
