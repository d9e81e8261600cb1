"""Every read of a recording for the replay window, on one worker thread.

The GUI thread never calls h5py (nor npTDMS): it posts a request and gets arrays back by a
queued signal. Requests are latest-wins: while the worker reads, a newer window request
replaces an older one that has not started, so scrubbing never queues up reads. A window is
read at full resolution when it is short enough, else from the recorder's min/max overview
levels (a 1-hour file draws at once), and decimated on the worker to two points per pixel
column, so what reaches the GUI thread is small.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from PySide6.QtCore import QObject, Signal

from gui.decimate import min_max
from recordings import Event, Gap, Recording, RecordingBase, open_recording

FloatArray = npt.NDArray[np.float64]

# A window of at most this many samples a channel (30 s at 10 kS/s) is read at full resolution,
# model traces too, and kept for the cursor and the CSV export; a longer one is drawn from the
# overview levels. It bounds what one window costs in memory (~50 MB) and in reading time.
FULL_RESOLUTION_SAMPLES = 300_000
# The recorded model traces the window draws: the channels' own and the speed.
_SPEEDS = ("speed_rpm", "setpoint_rpm")
_PIECE = 16_384  # samples a channel per read


@dataclass(frozen=True, slots=True, eq=False)
class FileSummary:
    """What the timeline needs, read once: the whole-file overview, events and gaps."""

    path: str
    description: str
    simulated: bool
    sample_rate_hz: float
    n_samples: int
    channel_names: tuple[str, ...]
    units: tuple[str, ...]
    sim_names: tuple[str, ...]
    overview_times: FloatArray
    overview_min: FloatArray
    overview_max: FloatArray
    events: tuple[Event, ...]
    gaps: tuple[Gap, ...]

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.sample_rate_hz


@dataclass(frozen=True, slots=True, eq=False)
class WindowData:
    """A window [start_s, end_s): per trace name its (times, values), decimated for drawing,
    and the full-resolution arrays when the window was read whole (for the cursor and CSV)."""

    request: int
    start_s: float
    end_s: float
    full: bool
    traces: dict[str, tuple[FloatArray, FloatArray]]
    raw_times: FloatArray | None = None
    raw: dict[str, FloatArray] = field(default_factory=dict)


class FileReader(QObject):
    """Owns the open recording; one thread reads it."""

    opened = Signal(object)  # FileSummary
    window_ready = Signal(object)  # WindowData
    failed = Signal(str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._lock = threading.Condition()
        self._pending: dict[str, tuple[Any, ...]] = {}
        self._closing = False
        self._thread = threading.Thread(target=self._run, name="hwm-gui-reader", daemon=True)
        self._thread.start()
        self._recording: RecordingBase | None = None
        self.requests = 0

    # -- requests (GUI thread) ------------------------------------------------------------------

    def open(self, path: str, channel_map: dict[str, str] | None = None) -> None:
        self._post("open", (path, channel_map))

    def read_window(self, start_s: float, end_s: float, columns: int) -> int:
        """Ask for a window; returns the request's number (the answer carries it)."""
        self.requests += 1
        self._post("window", (self.requests, start_s, end_s, columns))
        return self.requests

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop the worker and close the file (idempotent)."""
        with self._lock:
            self._closing = True
            self._lock.notify_all()
        self._thread.join(timeout_s)

    def _post(self, kind: str, payload: tuple[Any, ...]) -> None:
        with self._lock:
            self._pending[kind] = payload  # latest wins
            self._lock.notify_all()

    # -- the worker ----------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            while True:
                with self._lock:
                    while not self._pending and not self._closing:
                        self._lock.wait(0.5)
                    if self._closing:
                        return
                    kind = "open" if "open" in self._pending else "window"
                    payload = self._pending.pop(kind)
                try:
                    try:
                        if kind == "open":
                            self.opened.emit(self._open(*payload))
                        else:
                            self.window_ready.emit(self._window(*payload))
                    except Exception as error:  # a bad file is said in the window, no crash
                        self.failed.emit(str(error) or type(error).__name__)
                except RuntimeError:  # the window is gone: nobody to answer
                    return
        finally:
            if self._recording is not None:
                self._recording.close()

    def _open(self, path: str, channel_map: dict[str, str] | None) -> FileSummary:
        if self._recording is not None:
            self._recording.close()
            self._recording = None
        recording = open_recording(Path(path), channel_map)
        self._recording = recording
        overview = recording.overview(max_points=2000, units="engineering")
        sim = recording.sim_trace_names if isinstance(recording, Recording) else ()
        half_bin = 0.5 * overview.samples_per_bin / overview.sample_rate_hz
        return FileSummary(
            path=path,
            description=recording.description,
            simulated=bool(recording.metadata.simulated),
            sample_rate_hz=recording.sample_rate_hz,
            n_samples=recording.n_samples,
            channel_names=recording.channel_names,
            units=recording.units_of("engineering"),
            sim_names=tuple(sim),
            overview_times=overview.times_s() + half_bin,
            overview_min=overview.min,
            overview_max=overview.max,
            events=recording.events,
            gaps=recording.gaps,
        )

    def _window(self, request: int, start_s: float, end_s: float, columns: int) -> WindowData:
        recording = self._recording
        if recording is None:
            raise RuntimeError("no recording is open")
        start_s = max(0.0, start_s)
        end_s = min(recording.duration_s, end_s)
        if not end_s > start_s:
            end_s = min(recording.duration_s, start_s + 1.0 / recording.sample_rate_hz)
        first, stop = recording.index_range(start_s, end_s)
        traces: dict[str, tuple[FloatArray, FloatArray]] = {}
        if stop - first <= FULL_RESOLUTION_SAMPLES:
            rate = recording.sample_rate_hz
            names = recording.channel_names
            data = np.empty((len(names), stop - first))
            sim: dict[str, list[FloatArray]] = {}
            wanted = {f"model_{n}" for n in names} | set(_SPEEDS)
            # In pieces: h5py keeps the GIL for the whole of one read, and the GUI thread must
            # not wait that long; between pieces it gets the interpreter back.
            for a in range(first, stop, _PIECE):
                b = min(stop, a + _PIECE)
                data[:, a - first : b - first] = recording.read_indices(a, b)
                if isinstance(recording, Recording):
                    for name, values in recording.read_sim(a / rate, b / rate).items():
                        if name in wanted:
                            sim.setdefault(name, []).append(values)
                time.sleep(0)
            data = recording.to_engineering(data)
            times = (first + np.arange(stop - first, dtype=np.float64)) / rate
            raw = {name: data[i] for i, name in enumerate(names)}
            for name, parts in sim.items():
                raw[name] = np.concatenate(parts)
            for name, values in raw.items():
                traces[name] = min_max(times, values, columns)
            return WindowData(request, start_s, end_s, True, traces, times, raw)
        overview = recording.overview(
            max_points=columns, units="engineering", start_s=start_s, end_s=end_s
        )
        centre = overview.times_s() + 0.5 * overview.samples_per_bin / overview.sample_rate_hz
        for i, name in enumerate(overview.channel_names):
            # min and max of each bin, drawn as one line through both
            t = np.repeat(centre, 2)
            v = np.empty(2 * overview.n_bins)
            v[0::2] = overview.min[i]
            v[1::2] = overview.max[i]
            traces[name] = (t, v)
        return WindowData(request, start_s, end_s, False, traces)


def nearest(times: FloatArray, values: FloatArray, at: float) -> float:
    """The value at the sample nearest ``at`` (NaN outside or when there is none)."""
    if times.size == 0 or not (times[0] <= at <= times[-1]) or not math.isfinite(at):
        return math.nan
    i = int(np.clip(np.searchsorted(times, at), 0, times.size - 1))
    if i and abs(times[i - 1] - at) < abs(times[i] - at):
        i -= 1
    return float(values[i])
