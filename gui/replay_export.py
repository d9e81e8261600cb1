"""The replay window's exports: the plots as PNG or SVG, the window's samples as CSV (on a
thread of its own), each written whole or not at all and never onto a recording (the shared
output opener). ``ExportingWindow`` is the part of ``gui.replay_window.ReplayWindow`` that
does it."""

from __future__ import annotations

import csv
from collections.abc import Callable
from contextlib import AbstractContextManager
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Slot
from PySide6.QtWidgets import QFileDialog, QLabel, QMainWindow

from gui.background import BackgroundCall
from gui.file_reader import FileSummary, WindowData
from rig.output_files import OutputFileError, output_path


class ExportingWindow(QMainWindow):
    """The exports of a replay window; what of the window they use is declared here and set
    by ``ReplayWindow``."""

    detail: pg.GraphicsLayoutWidget
    message: QLabel
    summary: FileSummary | None
    window_data: WindowData | None
    _exports: list[BackgroundCall]

    def export_png(self, path: str) -> None:
        """The plots as a PNG at ``path`` whatever its name ends in, written whole or not at
        all and never onto a recording (the shared output opener). Raises OutputFileError."""
        import pyqtgraph.exporters  # loaded when first asked for, not to open a file

        exporter = pyqtgraph.exporters.ImageExporter(self.detail.scene())
        image = exporter.export(toBytes=True)
        with _export_path(path) as part:
            # The format named: neither the temporary ".part" nor a name without a suffix
            # tells Qt which to write (it wrote nothing, and said nothing).
            if not image.save(str(part), "PNG"):
                raise OutputFileError(f"{path}: cannot write the PNG")

    def export_svg(self, path: str) -> None:
        """The plots as SVG at ``path``, as ``export_png`` writes. Raises OutputFileError."""
        # Qt's own SVG painter: pyqtgraph's SVG exporter cannot parse the paths Qt 6 writes.
        from PySide6.QtGui import QPainter
        from PySide6.QtSvg import QSvgGenerator

        with _export_path(path) as part:
            generator = QSvgGenerator()
            generator.setFileName(str(part))
            generator.setSize(self.detail.size())
            generator.setViewBox(self.detail.rect())
            generator.setTitle(self.windowTitle())
            painter = QPainter(generator)
            try:
                self.detail.render(painter)
            finally:
                painter.end()

    def export_csv(self, path: str) -> int:
        """The window's full-resolution measured and model traces in engineering units; the
        number of rows written (0: the window is too long to have been read whole)."""
        data, units = self._exportable()
        return 0 if data is None else write_window_csv(path, data, units)

    def _exportable(self) -> tuple[WindowData | None, dict[str, str]]:
        data, summary = self.window_data, self.summary
        if data is None or summary is None or data.raw_times is None:
            return None, {}
        return data, dict(zip(summary.channel_names, summary.units, strict=True))

    def _save_dialog(self, title: str, pattern: str) -> str:
        name, _ = QFileDialog.getSaveFileName(self, title, "", pattern)
        return name

    @Slot()
    def export_png_dialog(self) -> None:
        name = self._save_dialog("Export the view", "PNG (*.png)")
        if name:
            self._export_view(self.export_png, name)

    @Slot()
    def export_svg_dialog(self) -> None:
        name = self._save_dialog("Export the view", "SVG (*.svg)")
        if name:
            self._export_view(self.export_svg, name)

    def _export_view(self, export: Callable[[str], None], name: str) -> None:
        try:
            export(name)
        except OutputFileError as error:
            self.message.setText(f"cannot export: {error}")
            return
        self.message.setText(f"wrote the view to {name}")

    @Slot()
    def export_csv_dialog(self) -> None:
        name = self._save_dialog("Export the window", "CSV (*.csv)")
        if not name:
            return
        data, units = self._exportable()
        if data is None:
            shown = self.window_data
            if shown is not None and shown.preview:
                self.message.setText("the window's samples are being read: export in a moment")
            else:
                self.message.setText("the window is too long to export whole: zoom in first")
            return
        # On a thread of its own: 30 s of every trace is 5 million numbers to format, seconds of
        # work the window must not freeze for. The window's samples never change once read.
        export = BackgroundCall("export", lambda: (write_window_csv(name, data, units), name), self)
        export.done.connect(self._exported)
        export.failed.connect(self._export_failed)
        self._exports = [e for e in self._exports if e.running] + [export]
        self.message.setText(f"exporting {data.end_s - data.start_s:.2f} s to {name} …")
        export.start()

    @Slot(object)
    def _exported(self, result: object) -> None:
        assert isinstance(result, tuple)
        rows, name = result
        self.message.setText(f"wrote {rows} rows to {name}")

    @Slot(str)
    def _export_failed(self, message: str) -> None:
        self.message.setText(f"cannot export: {message}")


def _export_path(path: str) -> AbstractContextManager[Path]:
    # The dialog asked before replacing a file: replaced, but never a recording.
    return output_path(path, force=True, force_option=None)


def write_window_csv(path: str, data: WindowData, units: dict[str, str]) -> int:
    """A window read whole as CSV: time, then every channel and recorded model trace, in
    engineering units named in the header; the number of rows written. Written as the view's
    exports are (whole or not at all, never onto a recording). Raises OutputFileError."""
    times = data.raw_times
    if times is None:
        return 0
    names = list(data.raw)
    header = ["time_s"] + [
        f"{n} ({units.get(n, units.get(n.removeprefix('model_'), ''))})"
        if n in units or n.removeprefix("model_") in units
        else n
        for n in names
    ]
    row = ",".join(["%.9g"] * (1 + len(names))) + "\n"
    with (
        _export_path(path) as temporary,
        open(temporary, "w", newline="", encoding="utf-8") as stream,
    ):
        csv.writer(stream).writerow(header)
        for start in range(0, times.size, 10_000):
            part = slice(start, start + 10_000)
            columns = np.column_stack([times[part], *(data.raw[n][part] for n in names)])
            stream.write("".join(row % tuple(values) for values in columns.tolist()))
    return int(times.size)
