"""Every read of a recording for the replay window, on one worker thread.

The GUI thread never calls h5py (nor npTDMS): it posts a request and takes the answer when the
worker signals it. Both ways are latest-wins: a newer window request replaces one that has not
started, and an answer the GUI has not taken yet is replaced by a newer one, so however fast
the window is dragged the worker reads one window at a time, the latest asked for when it
starts, and the GUI draws only the newest it has. A window is read at full resolution when it
is short enough, else from the recorder's min/max overview levels (a 1-hour file draws at
once), and decimated on the worker to two points per pixel column, so what reaches the GUI
thread is small. A window asked for faster than windows can be read (a drag), and the first
of a file, is looked at first from the finest overview level (kilobytes: its bins are about a
pixel column of a 10 s window) and then read; a newer window gives up a read under way, so a
drag is drawn from the levels as fast as it moves and read whole where it rests.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from PySide6.QtCore import QObject, Signal

from gui.decimate import min_max
from recordings import Event, Gap, Recording, RecordingBase, open_recording

FloatArray = npt.NDArray[np.float64]
Float32Array = npt.NDArray[np.float32]

# A window of at most this many samples a channel (30 s at 10 kS/s) is read at full resolution,
# model traces too, and kept for the cursor and the CSV export; a longer one is drawn from the
# overview levels. It bounds what one window costs in memory (as float32, the file's own type:
# ~20 MB with the model traces) and in reading time.
FULL_RESOLUTION_SAMPLES = 300_000
# The recorded model traces the window draws: the channels' own and the speed.
_SPEEDS = ("speed_rpm", "setpoint_rpm")
_PIECE = 16_384  # samples a channel per read
# Windows asked for closer together than this (or than a read takes) are a drag: each is looked
# at from the overview levels before its samples are read. A mouse moves every ~16 ms.
MOVING_S = 0.05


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
    and, when the window was read whole, every sample from ``first_index`` on (engineering
    units, float32 as stored) for the cursor and the CSV export. ``preview``: a quick look at
    the window from the overview levels, drawn while its samples are read (opening a file)."""

    request: int
    start_s: float
    end_s: float
    full: bool
    traces: dict[str, tuple[FloatArray, FloatArray]]
    first_index: int = 0
    sample_rate_hz: float = 1.0
    raw: dict[str, Float32Array] = field(default_factory=dict)
    preview: bool = False
    # per trace its (min, max) over the window, worked out on the reader: not on the GUI thread
    extremes: dict[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def key(self) -> tuple[int, bool]:
        """What a plot showing this window shows: the request, and whether as its preview."""
        return self.request, self.preview

    @property
    def raw_times(self) -> FloatArray | None:
        """The full-resolution samples' times (None when the window was not read whole)."""
        if not self.full or not self.raw:
            return None
        n = len(next(iter(self.raw.values())))
        return (self.first_index + np.arange(n, dtype=np.float64)) / self.sample_rate_hz

    def span_of(self, names: Sequence[str]) -> tuple[float, float] | None:
        """(min, max) over the named traces, padded by 10 % (a growing amplitude stays in
        view); None when none of them has a finite value."""
        found = [self.extremes[n] for n in names if n in self.extremes]
        if not found:
            return None
        low, high = min(f[0] for f in found), max(f[1] for f in found)
        pad = max(0.1 * (high - low), 1e-3 * max(abs(low), abs(high)), 1e-6)
        return low - pad, high + pad

    def value_at(self, name: str, at: float) -> float:
        """The trace's value at the sample nearest ``at`` (NaN outside the window or with no
        such trace): the full-resolution sample when there is one, else the drawn point's."""
        values = self.raw.get(name)
        if values is not None:
            if not math.isfinite(at):
                return math.nan
            i = round(at * self.sample_rate_hz) - self.first_index
            return float(values[i]) if 0 <= i < values.size else math.nan
        if name in self.traces:
            return nearest(*self.traces[name], at)
        return math.nan


class FileReader(QObject):
    """Owns the open recording; one thread reads it. ``start`` False: the thread is started
    later by ``start()`` (requests posted before then wait, latest-wins, for it)."""

    opened = Signal(object)  # FileSummary
    window_ready = Signal()  # take_window() has the newest answer
    failed = Signal(str)

    def __init__(
        self,
        parent: QObject | None = None,
        *,
        start: bool = True,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__(parent)
        self._clock = clock
        self._asked_at = -math.inf  # when the last window was asked for
        self._read_s = 0.0  # how long the last window read whole took
        self._look_next = False  # the first window of a file is looked at first
        self._lock = threading.Condition()
        self._pending: dict[str, tuple[Any, ...]] = {}
        self._answer: WindowData | None = None
        self._closing = False
        self._thread = threading.Thread(target=self._run, name="hwm-gui-reader", daemon=True)
        self._recording: RecordingBase | None = None
        self.requests = 0
        self.windows_read = 0  # answers read from the file as asked
        self.previews_sent = 0  # quick looks from the overview levels, before the samples
        if start:
            self.start()

    # -- requests (GUI thread) ------------------------------------------------------------------

    def start(self) -> None:
        if self._thread.ident is None:
            self._thread.start()

    def open(
        self, path: str, channel_map: dict[str, str] | None = None, salvage: bool = False
    ) -> None:
        """Open the file (whatever window was asked for the previous one is forgotten);
        ``salvage``: a cut or damaged file at its intact samples."""
        with self._lock:
            self._pending.pop("window", None)
            self._answer = None
            self._look_next = True
        self._post("open", (path, channel_map, salvage))

    def read_window(self, start_s: float, end_s: float, columns: int) -> int:
        """Ask for a window; returns the request's number (the answer carries it)."""
        self.requests += 1
        now = self._clock()
        with self._lock:
            # Faster than a window can be read (a drag): looked at from the overview first,
            # since the read under way will be given up for the next window anyway.
            moving = now - self._asked_at < max(MOVING_S, 1.5 * self._read_s)
            look = moving or self._look_next
            self._look_next = False
            self._asked_at = now
        self._post("window", (self.requests, start_s, end_s, columns, look))
        return self.requests

    def take_window(self) -> WindowData | None:
        """The newest answer not taken yet (None: it was taken already)."""
        with self._lock:
            answer, self._answer = self._answer, None
        return answer

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop the worker and close the file (idempotent)."""
        with self._lock:
            self._closing = True
            self._lock.notify_all()
        if self._thread.ident is not None:
            self._thread.join(timeout_s)
        elif self._recording is not None:  # never started: nothing was opened
            self._recording.close()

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
                            self._answer_window(payload)
                    except Exception as error:  # a bad file is said in the window, no crash
                        if kind == "open":
                            # The window asked with it was the new file's: read from the file
                            # still open, or failing for want of one, its answer would replace
                            # what the window is told (why the file could not be opened).
                            with self._lock:
                                self._pending.pop("window", None)
                        self.failed.emit(str(error) or type(error).__name__)
                except RuntimeError:  # the window is gone: nobody to answer
                    return
        finally:
            if self._recording is not None:
                self._recording.close()

    def _answer_window(self, payload: tuple[Any, ...]) -> None:
        request, start_s, end_s, columns, look = payload
        if look and self._previewed(start_s, end_s):
            # A look at once from the finest overview level (a few kilobytes: level 0's bins
            # are about a pixel column of a 10 s window), then the samples: a drag is drawn
            # from the levels as fast as it moves, and read whole where it rests.
            look = self._from_overview(request, start_s, end_s, columns, level=0, preview=True)
            if not self._hand_over(look):
                return
        began = self._clock()
        data = self._window(request, start_s, end_s, columns)
        if data is not None:
            if data.full:
                with self._lock:
                    self._read_s = self._clock() - began
            self._hand_over(data)

    def _hand_over(self, data: WindowData) -> bool:
        """Make ``data`` the answer and say so; False when it is not wanted any more."""
        with self._lock:
            if "open" in self._pending or self._closing:  # the window of a file being replaced
                return False
            if data.preview and "window" in self._pending:
                return False  # a newer window is asked for already
            self._answer = data
            if data.preview:
                self.previews_sent += 1
            else:
                self.windows_read += 1
        self.window_ready.emit()
        return True

    def _previewed(self, start_s: float, end_s: float) -> bool:
        """The window is to be read whole, and the file keeps overview levels to look at it
        first (TDMS does not: a look would read its samples twice)."""
        recording = self._recording
        if not isinstance(recording, Recording):
            return False
        first, stop = recording.index_range(max(0.0, start_s), min(recording.duration_s, end_s))
        return stop - first <= FULL_RESOLUTION_SAMPLES

    def _abandoned(self) -> bool:
        """Another file is to be opened, the window closes, or a newer window is asked for:
        the read under way is not wanted (what was looked at meanwhile stays drawn)."""
        with self._lock:
            return self._closing or "open" in self._pending or "window" in self._pending

    def _open(self, path: str, channel_map: dict[str, str] | None, salvage: bool) -> FileSummary:
        """The new file's summary; the file open before is closed only once the new one is
        read, so that a file that cannot be opened leaves the one on screen readable."""
        recording = open_recording(Path(path), channel_map, salvage=salvage)
        try:
            overview = recording.overview(max_points=2000, units="engineering")
        except BaseException:
            recording.close()
            raise
        if self._recording is not None:
            self._recording.close()
        self._recording = recording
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

    def _window(
        self, request: int, start_s: float, end_s: float, columns: int
    ) -> WindowData | None:
        """The window, or None when it was abandoned while being read."""
        recording = self._recording
        if recording is None:
            raise RuntimeError("no recording is open")
        start_s = max(0.0, start_s)
        end_s = min(recording.duration_s, end_s)
        if not end_s > start_s:
            end_s = min(recording.duration_s, start_s + 1.0 / recording.sample_rate_hz)
        first, stop = recording.index_range(start_s, end_s)
        if stop - first <= FULL_RESOLUTION_SAMPLES:
            raw = self._read_whole(recording, first, stop)
            if raw is None:
                return None
            rate = recording.sample_rate_hz
            times = (first + np.arange(stop - first, dtype=np.float64)) / rate
            traces = {name: min_max(times, values, columns) for name, values in raw.items()}
            return WindowData(
                request, start_s, end_s, True, traces, first, rate, raw, extremes=_extremes(traces)
            )
        return self._from_overview(request, start_s, end_s, columns)

    def _from_overview(
        self,
        request: int,
        start_s: float,
        end_s: float,
        columns: int,
        *,
        level: int | None = None,
        preview: bool = False,
    ) -> WindowData:
        """The window's channels from the overview levels (the finest that draws it in
        ``columns`` bins, or ``level``), decimated to ``columns`` (measured only: the model
        traces have no overview)."""
        recording = self._recording
        if recording is None:
            raise RuntimeError("no recording is open")
        start_s = max(0.0, start_s)
        end_s = min(recording.duration_s, max(end_s, start_s))
        overview = recording.overview(
            level, max_points=columns, units="engineering", start_s=start_s, end_s=end_s
        )
        centre = overview.times_s() + 0.5 * overview.samples_per_bin / overview.sample_rate_hz
        t = np.repeat(centre, 2)
        traces = {}
        for i, name in enumerate(overview.channel_names):
            # min and max of each bin, drawn as one line through both
            v = np.empty(2 * overview.n_bins)
            v[0::2] = overview.min[i]
            v[1::2] = overview.max[i]
            traces[name] = min_max(t, v, columns) if preview else (t, v)
        return WindowData(
            request, start_s, end_s, False, traces, preview=preview, extremes=_extremes(traces)
        )

    def _read_whole(
        self, recording: RecordingBase, first: int, stop: int
    ) -> dict[str, Float32Array] | None:
        """Every channel and its recorded model traces over [first, stop), in engineering
        units; None when abandoned (checked between pieces)."""
        names = recording.channel_names
        n = stop - first
        raw = {name: np.empty(n, dtype=np.float32) for name in names}
        sim: tuple[str, ...] = ()
        if isinstance(recording, Recording):
            wanted = {f"model_{c}" for c in names} | set(_SPEEDS)
            sim = tuple(s for s in recording.stored_sim_traces if s in wanted)
            raw.update((name, np.empty(n, dtype=np.float32)) for name in sim)
        for a in range(first, stop, _PIECE):
            if self._abandoned():
                return None
            b = min(stop, a + _PIECE)
            piece = recording.to_engineering(recording.read_indices(a, b))
            for row, name in enumerate(names):
                raw[name][a - first : b - first] = piece[row]
            if sim:
                assert isinstance(recording, Recording)
                traces = recording.read_sim_indices(a, b)
                for name in sim:
                    raw[name][a - first : b - first] = traces[name]
            # h5py keeps the GIL for the whole of one read: between pieces the GUI thread gets
            # the interpreter back.
            time.sleep(0)
        return raw


def _extremes(traces: dict[str, tuple[FloatArray, FloatArray]]) -> dict[str, tuple[float, float]]:
    """Per trace its finite (min, max); a trace with no finite value is left out. The drawn
    points are enough: min/max decimation keeps every column's extremes."""
    out = {}
    for name, (_, values) in traces.items():
        finite = values[np.isfinite(values)]
        if finite.size:
            out[name] = (float(finite.min()), float(finite.max()))
    return out


def nearest(times: FloatArray, values: FloatArray, at: float) -> float:
    """The value at the sample nearest ``at`` (NaN outside or when there is none)."""
    if times.size == 0 or not (times[0] <= at <= times[-1]) or not math.isfinite(at):
        return math.nan
    i = int(np.clip(np.searchsorted(times, at), 0, times.size - 1))
    if i and abs(times[i - 1] - at) < abs(times[i] - at):
        i -= 1
    return float(values[i])
