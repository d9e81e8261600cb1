"""What every readable recording offers (an HDF5 recording, a TDMS file): windows and overviews.

Subclasses supply the raw access (``n_samples``, ``read_indices``); windows in time, engineering
units and a computed overview are built here once.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from types import TracebackType
from typing import Literal

import numpy as np
import numpy.typing as npt

from recordings import format as fmt
from recordings.metadata import ChannelInfo, Event, Gap, RecordingMetadata
from recordings.overview import Overview, reduce_bins

Units = Literal["volts", "engineering"]
UNITS: tuple[Units, ...] = ("volts", "engineering")

# A computed overview reads the raw data in pieces of this many samples a channel.
_PIECE = 1 << 20


@dataclass(frozen=True, slots=True, eq=False)
class Window:
    """A stretch of a recording: (channels × samples) values from index ``first_index`` on."""

    first_index: int
    sample_rate_hz: float
    channel_names: tuple[str, ...]
    units: tuple[str, ...]
    data: npt.NDArray[np.float64]

    @property
    def n_samples(self) -> int:
        return int(self.data.shape[1])

    def times_s(self) -> npt.NDArray[np.float64]:
        return (
            self.first_index + np.arange(self.n_samples, dtype=np.float64)
        ) / self.sample_rate_hz

    def channel(self, name: str) -> npt.NDArray[np.float64]:
        try:
            return self.data[self.channel_names.index(name)]
        except ValueError:
            raise KeyError(f"no channel {name!r}; channels are {self.channel_names}") from None


class RecordingBase(ABC):
    """A recording opened for reading; nothing is loaded until a window or overview is asked."""

    channels: tuple[ChannelInfo, ...]
    sample_rate_hz: float
    metadata: RecordingMetadata

    @property
    @abstractmethod
    def n_samples(self) -> int:
        """Samples per channel readable now (grows for a file still being written)."""

    @abstractmethod
    def _read_into(self, start: int, stop: int, out: npt.NDArray[np.float64]) -> None:
        """Fill ``out`` (channels × (stop − start)) with samples [start, stop), inside the file."""

    @property
    @abstractmethod
    def description(self) -> str:
        """Which file this is, for provenance of a replay."""

    @property
    def events(self) -> tuple[Event, ...]:
        return ()

    @property
    def gaps(self) -> tuple[Gap, ...]:
        return ()

    @property
    def run_up(self) -> dict[str, npt.NDArray[np.generic]] | None:
        """The run-up curve the recording keeps (``format.RUN_UP_COLUMNS``, one row a speed
        bin), or None when it keeps none (a TDMS file, an older recording, a run killed
        before its end): the caller then computes it from the revolutions."""
        return None

    @property
    def drift(self) -> dict[str, npt.NDArray[np.generic]] | None:
        """The drift table the recording keeps (``format.drift_columns``, one row per steady
        hold the drift test watched), or None when it keeps none (an older recording, a TDMS
        file, a run killed before its end, an event window)."""
        return None

    @property
    def holds(self) -> dict[str, npt.NDArray[np.generic]] | None:
        """The run's steady holds the recording keeps (``format.HOLD_COLUMNS``, one row a
        hold, the holds its table quotes), or None when it keeps none (a TDMS file, a file
        before format 1.3, a run killed before its end): the caller then finds them in the
        revolutions of a replay."""
        return None

    def close(self) -> None:
        return None

    def refresh(self) -> None:
        """See what a writer has flushed since opening (a no-op for finished files)."""
        return None

    def __enter__(self) -> RecordingBase:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # ---- derived ------------------------------------------------------------------------------

    @property
    def channel_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.sample_rate_hz

    @property
    def lost_samples(self) -> int:
        return sum(g.count for g in self.gaps)

    def read_indices(self, start: int, stop: int) -> npt.NDArray[np.float64]:
        """Stored readings (channels × (stop − start)), lost samples as NaN; clipped to the file."""
        n = self.n_samples
        start = max(0, min(start, n))
        stop = max(start, min(stop, n))
        out = np.empty((len(self.channels), stop - start), dtype=np.float64)
        if stop > start:
            self._read_into(start, stop, out)
        return out

    def units_of(self, units: Units) -> tuple[str, ...]:
        _check_units(units)
        if units == "volts":
            return tuple(c.units for c in self.channels)
        return tuple(c.calibration.units for c in self.channels)

    def to_engineering(self, data: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """(reading − offset) × scale, row by row; NaN stays NaN."""
        offsets = np.array([c.calibration.offset for c in self.channels])[:, None]
        scales = np.array([c.calibration.scale for c in self.channels])[:, None]
        return (data - offsets) * scales

    def index_range(self, start_s: float = 0.0, end_s: float | None = None) -> tuple[int, int]:
        """Recording indices [start, stop) of the samples with start_s <= t < end_s."""
        if not math.isfinite(start_s) or (end_s is not None and not math.isfinite(end_s)):
            raise ValueError(f"window bounds must be finite, got {start_s}..{end_s}")
        if end_s is not None and end_s < start_s:
            raise ValueError(f"window end {end_s} s is before its start {start_s} s")
        n = self.n_samples
        # A hair of tolerance so that t = k / rate computed in floating point lands on sample k.
        start = min(n, max(0, math.ceil(start_s * self.sample_rate_hz - 1e-6)))
        stop = n if end_s is None else min(n, max(0, math.ceil(end_s * self.sample_rate_hz - 1e-6)))
        return start, max(start, stop)

    def read(
        self, start_s: float = 0.0, end_s: float | None = None, units: Units = "volts"
    ) -> Window:
        """Every channel for start_s <= t < end_s (to the end when end_s is None)."""
        _check_units(units)
        start, stop = self.index_range(start_s, end_s)
        data = self.read_indices(start, stop)
        if units == "engineering":
            data = self.to_engineering(data)
        return Window(start, self.sample_rate_hz, self.channel_names, self.units_of(units), data)

    def choose_level(self, max_points: int, n_samples: int | None = None) -> int:
        """The finest overview level that draws ``n_samples`` (default: the whole file) in at most
        ``max_points`` bins."""
        if max_points < 1:
            raise ValueError(f"max_points must be >= 1, got {max_points}")
        n = self.n_samples if n_samples is None else n_samples
        for level in range(fmt.OVERVIEW_LEVELS):
            if math.ceil(n / fmt.samples_per_bin(level)) <= max_points:
                return level
        return fmt.OVERVIEW_LEVELS - 1

    def overview(
        self,
        level: int | None = None,
        max_points: int = 2000,
        units: Units = "volts",
        start_s: float = 0.0,
        end_s: float | None = None,
    ) -> Overview:
        """Min/max of every channel at one level, over the whole file or a zoomed window.

        The level is ``level``, or the finest one that draws the window in at most
        ``max_points`` bins. Bins stay on the level's grid, so the first and last may reach a
        little outside [start_s, end_s).
        """
        level, first_bin, stop = self._overview_span(level, max_points, start_s, end_s)
        spb = fmt.samples_per_bin(level)
        mins, maxs = self._computed_bins(first_bin * spb, stop, spb)
        return self._make_overview(level, mins, maxs, units, first_bin)

    # ---- helpers for subclasses ----------------------------------------------------------------

    def _overview_span(
        self, level: int | None, max_points: int, start_s: float, end_s: float | None
    ) -> tuple[int, int, int]:
        """(level, first bin, stop sample) of the bins covering the window."""
        start, stop = self.index_range(start_s, end_s)
        if level is None:
            level = self.choose_level(max_points, stop - start)
        elif not 0 <= level < fmt.OVERVIEW_LEVELS:
            raise ValueError(f"overview level must be 0..{fmt.OVERVIEW_LEVELS - 1}, got {level}")
        spb = fmt.samples_per_bin(level)
        first_bin = start // spb
        stop = min(self.n_samples, -(-stop // spb) * spb) if stop > start else first_bin * spb
        return level, first_bin, stop

    def _computed_bins(
        self, start: int, stop: int, spb: int
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Min/max bins of raw samples [start, stop), bins aligned on ``start``."""
        piece = max(spb, (_PIECE // spb) * spb)
        mins_parts, maxs_parts = [], []
        for at in range(start, stop, piece):
            raw = self.read_indices(at, min(stop, at + piece))
            lo, hi = reduce_bins(raw, raw, spb)
            mins_parts.append(lo)
            maxs_parts.append(hi)
        empty = np.empty((len(self.channels), 0))
        mins = np.concatenate(mins_parts, axis=1) if mins_parts else empty
        maxs = np.concatenate(maxs_parts, axis=1) if maxs_parts else empty
        return mins.astype(np.float64), maxs.astype(np.float64)

    def _make_overview(
        self,
        level: int,
        mins: npt.NDArray[np.float64],
        maxs: npt.NDArray[np.float64],
        units: Units,
        first_bin: int = 0,
    ) -> Overview:
        _check_units(units)
        if units == "engineering":
            lo, hi = self.to_engineering(mins), self.to_engineering(maxs)
            # A negative scale turns a bin's minimum reading into its maximum value.
            mins, maxs = np.fmin(lo, hi), np.fmax(lo, hi)
        spb = fmt.samples_per_bin(level)
        first = (first_bin + np.arange(mins.shape[1], dtype=np.int64)) * spb
        return Overview(
            level,
            spb,
            self.sample_rate_hz,
            self.channel_names,
            self.units_of(units),
            first,
            mins,
            maxs,
        )


def _check_units(units: str) -> None:
    if units not in UNITS:
        raise ValueError(f"units must be one of {UNITS}, got {units!r}")
