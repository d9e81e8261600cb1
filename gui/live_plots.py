"""The live window's plots, built once a run (or a card) is chosen: the five time plots (x, y,
the spring and damper cells, the speed) drawn as scrolling pictures, the orbit, the energy per
revolution and the run-up; the model's curves pointed at the display ring's model rows."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pyqtgraph as pg
from PySide6.QtGui import QPaintEvent
from PySide6.QtWidgets import QGraphicsView

from gui.live_base import LiveBase
from gui.pens import cell_colour, cell_pen, pen
from gui.plots import (
    LINE_KEY,
    Ranges,
    add_curve,
    new_plot,
    title_html,
)
from gui.scrolling_traces import ScrollingTraces, StripTrace
from rig.figures.style import (
    Role,
    hue,
)
from rig.kinds import Kind, kind_of_channel


@dataclass(slots=True)
class RingCurve:
    """A trace of the display ring (``row`` None: not in the ring) on a time plot."""

    item: StripTrace
    row: int | None
    label: str
    plot: pg.PlotItem


class TimedGraphics(pg.GraphicsLayoutWidget):
    """The plots' view, telling how long each of its paints took: the paint is a frame's
    dearest part, and the frame's time on the status line includes it."""

    def __init__(self, painted: Callable[[float], None], clock: Callable[[], float]) -> None:
        super().__init__()
        self._painted, self._clock = painted, clock
        # No cached background (pyqtgraph caches it): a frame repaints the time plots' boxes
        # only, a region of several rectangles, and the cached background (the whole view's
        # image) was blended through that region by Qt's thread pool, the frame waiting for
        # its threads (on 2 busy cores, most of the paint's time). The plain background is a
        # fill of the same region.
        self.setCacheMode(QGraphicsView.CacheModeFlag.CacheNone)

    def paintEvent(self, ev: QPaintEvent) -> None:
        began = self._clock()
        super().paintEvent(ev)
        self._painted(self._clock() - began)


class LivePlots(LiveBase):
    """The plots' part of ``gui.live_window.LiveWindow`` (a mixin of it)."""

    def _build_plots(self) -> None:
        g = self.graphics
        g.clear()
        # new plots: nothing of the last run's is drawn on them yet
        self._orbit, self._orbit_revolutions = None, -1
        self._revolutions_drawn = 0
        self._shown_s = self._placed_s = None
        self.display_clock.reset()
        self._range_keeper = Ranges()
        sim = self.simulated
        cfg = self.config
        seconds = min(self._window_s, cfg.session.display_seconds)
        bottom = "time before now (s)"
        self.time_plots: list[pg.PlotItem] = []
        self.curves: list[RingCurve] = []
        self._axis_rows: dict[str, list[int]] = {}
        lx, ly = cfg.lvdt("x"), cfg.lvdt("y")
        names = [c.name for c in cfg.channels]
        self._names = names
        plots: dict[str, pg.PlotItem] = {}
        springs = [c for c in cfg.channels if c.sensor == "spring_cell"]
        dampers = [c for c in cfg.channels if c.sensor == "damper_cell"]
        cell_names = {
            "springs": [
                (c.name, cell_colour("spring_force", i, len(springs)))
                for i, c in enumerate(springs)
            ],
            "dampers": [
                (c.name, cell_colour("damper_force", i, len(dampers)))
                for i, c in enumerate(dampers)
            ],
            "speed": [("speed in use", hue("speed")), ("╍ setpoint", hue("setpoint"))],
        }
        layout_rows = [
            ("x", "x (mm)", f"x (mm) {LINE_KEY}"),
            ("y", "y (mm)", "y (mm)"),
            ("springs", "spring cells (N)", "spring cells (N):"),
            ("dampers", "damper cells (N)", "damper cells (N):"),
            ("speed", "speed (rpm)", "drum speed (rpm):"),
        ]
        self._scrolling: dict[str, ScrollingTraces] = {}
        for r, (key, label, title) in enumerate(layout_rows):
            plot = new_plot(g, r, 0, title, label, bottom, sim, names=cell_names.get(key, ()))
            plot.setXRange(-seconds, 0.0, padding=0.0)
            # the time window is the window's choice (its box), not the wheel's: "before now"
            # ends at now
            plot.setMouseEnabled(x=False, y=True)
            plots[key] = plot
            self.time_plots.append(plot)
            if r:
                plot.setXLink(self.time_plots[0])
            self._scrolling[key] = ScrollingTraces(plot)
        self.plots = plots

        def trace(
            key: str,
            kind: Kind,
            role: Role,
            label: str,
            row: int | None,
            shade: int = 0,
            count: int = 1,
        ) -> RingCurve:
            # a trace of the display ring: drawn column by column into its plot's picture; as
            # an envelope, a lone measurement a band (several cells: solid outlines, or their
            # bands would hide one another) and the model its dashed outline
            qpen = cell_pen(kind, shade, count, role) if count > 1 else pen(kind, role, shade)
            item = self._scrolling[key].add(qpen, row, band=role == "measured" and count == 1)
            return RingCurve(item, row, label, plots[key])

        for channel, key in ((lx, "x"), (ly, "y")):
            if channel is None:
                continue
            kind: Kind = kind_of_channel("lvdt", channel.axis)
            self.curves.append(trace(key, kind, "measured", "measured", names.index(channel.name)))
            self.curves.append(trace(key, kind, "model", "model", None))
            self._axis_rows[key] = [names.index(channel.name)]
        for key, cells in (("springs", springs), ("dampers", dampers)):
            self._axis_rows[key] = []
            for shade, c in enumerate(cells):
                kind = kind_of_channel(c.sensor)
                row = names.index(c.name)
                n = len(cells)
                self.curves.append(trace(key, kind, "measured", c.name, row, shade, n))
                self.curves.append(trace(key, kind, "model", f"{c.name} model", None, shade, n))
                self._axis_rows[key].append(row)
        self.speed_curve = trace("speed", "speed", "measured", "speed in use", None)
        self.setpoint_curve = add_curve(
            plots["speed"], "setpoint", "model", "setpoint", None, dense=True
        )
        self.orbit_plot = new_plot(
            g, 0, 1, "orbit, last revolution", "y (mm)", "x (mm)", sim, rowspan=2
        )
        self.orbit_plot.setAspectLocked(True)
        self.orbit_measured = add_curve(
            self.orbit_plot, "displacement_x", "measured", "measured", None, dense=True
        )
        self.orbit_model = add_curve(
            self.orbit_plot, "displacement_x", "model", "model", None, dense=True
        )
        # On the traces' time base (seconds before now), the whole run to its left: a change of
        # the energy per revolution lines up with the traces' at the same time.
        self.energy_plot = new_plot(
            g, 2, 1, "energy per revolution", "energy per rev (J)", bottom, sim
        )
        self.energy_measured = add_curve(self.energy_plot, "energy", "measured", "measured", None)
        self.energy_model = add_curve(self.energy_plot, "energy", "model", "model", None)
        self.runup_plot = new_plot(
            g,
            3,
            1,
            "run-up",
            "amplitude (mm)",
            "speed (rpm)",
            sim,
            rowspan=2,
            names=[
                ("x", hue("displacement_x")),
                ("y", hue("displacement_y")),
            ],
        )
        self.runup = [
            add_curve(self.runup_plot, "displacement_x", "measured", "x measured", None),
            add_curve(self.runup_plot, "displacement_x", "model", "x model", None),
            add_curve(self.runup_plot, "displacement_y", "measured", "y measured", None),
            add_curve(self.runup_plot, "displacement_y", "model", "y model", None),
        ]
        self.revolution_view.build(cfg, sim)
        g.ci.layout.setColumnStretchFactor(0, 3)
        g.ci.layout.setColumnStretchFactor(1, 2)

    def _model_rows(self, ring_names: tuple[str, ...]) -> None:
        """Point the model curves at the ring's model rows (``model_x_mm``, ``model_<cell>``)."""
        lx, ly = self.config.lvdt("x"), self.config.lvdt("y")
        for curve in self.curves:
            if curve.label == "model" or curve.label.endswith(" model"):
                curve.row = None
        index = {name: i for i, name in enumerate(ring_names)}
        model_curves = [c for c in self.curves if c.label == "model" or c.label.endswith(" model")]
        for curve in model_curves:
            plot_of = next(k for k, p in self.plots.items() if curve.plot is p)
            if plot_of == "x" and lx is not None:
                curve.row = index.get("model_x_mm", index.get(f"model_{lx.name}"))
            elif plot_of == "y" and ly is not None:
                curve.row = index.get("model_y_mm", index.get(f"model_{ly.name}"))
            else:
                cell = curve.label.removesuffix(" model")
                curve.row = index.get(f"model_{cell}")
        self._speed_row = index.get("speed_rpm")
        self.speed_curve.row = self._speed_row
        for curve in (*self.curves, self.speed_curve):
            curve.item.owner.set_row(curve.item, curve.row)
        # The load cells' model forces are drawn once the display ring carries them
        # (model_<cell>); until then their plots say that they show the measurement only.
        for key in ("springs", "dampers"):
            plot = self.plots[key]
            cells = [c for c in self.curves if c.plot is plot]
            if cells and all(c.row is None for c in cells if c.label.endswith(" model")):
                kind: Kind = "spring_force" if key == "springs" else "damper_force"
                names = [
                    (c.label, cell_colour(kind, i, len(cells) // 2))
                    for i, c in enumerate(c for c in cells if not c.label.endswith(" model"))
                ]
                label = (
                    "spring cells (N), measured:"
                    if key == "springs"
                    else ("damper cells (N), measured:")
                )
                plot.setTitle(title_html(label, self.simulated, names))
        self.revolution_view.set_rows(ring_names)
