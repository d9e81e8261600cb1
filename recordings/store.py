"""The HDF5 side of the writer: lay out a new recording, then append to it in SWMR mode.

Only the writer thread uses a RecordingStore (h5py serialises every call under one lock, so a
second thread would only wait). Everything a file will ever hold is created before
``swmr_mode = True``: SWMR allows appending to existing datasets, never creating new objects.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import numpy.typing as npt

from recordings import format as fmt
from recordings.metadata import ChannelInfo, Event, Gap, RecordingMetadata
from recordings.overview import OverviewAccumulator

_NAN_PIECE = 1 << 20  # lost samples are fed to the overview in pieces of this many


def _append_cache(chunk_bytes: int) -> dict[str, float]:
    """A dataset's chunk cache for appending: the chunk being filled and the one before it, full
    chunks evicted first. HDF5's default (1 MB a dataset, kept until full) grows for hours on a
    long recording's 64 datasets (a coarse overview level fills its megabyte only after days),
    +60 MB in 10 minutes at full rate; no read of the writer's own file needs the cache."""
    return {"rdcc_nbytes": 2 * chunk_bytes, "rdcc_nslots": 7, "rdcc_w0": 1.0}


class RecordingStore:
    """An open recording being written: samples, sim traces, events, gaps and the overview."""

    def __init__(
        self,
        path: Path,
        channels: Sequence[ChannelInfo],
        sample_rate_hz: float,
        metadata: RecordingMetadata,
        sim_trace_names: Sequence[str],
        first_sample_index: int,
        start_time_utc: datetime,
        *,
        run_up: bool = False,
        drift_figures: Sequence[str] | None = None,
    ) -> None:
        self.path = path
        self._run_up_ds: dict[str, h5py.Dataset] = {}
        self._drift_ds: dict[str, h5py.Dataset] = {}
        self._holds_ds: dict[str, h5py.Dataset] = {}
        self.n_samples = 0
        self._channel_names = tuple(c.name for c in channels)
        self._gaps: list[tuple[int, int]] = []  # recorded [start, end) ranges, for de-duplication
        # "x": a recording is evidence; never overwrite one that exists. The file format is pinned
        # to HDF5 1.10 (the oldest that has SWMR): "latest" under an HDF5 2.x h5py writes object
        # versions that the HDF5 1.10 inside MATLAB and the Debian h5dump cannot read.
        self._file = h5py.File(path, "x", libver=fmt.HDF5_LIBVER)
        try:
            self._create_layout(
                channels,
                sample_rate_hz,
                metadata,
                sim_trace_names,
                first_sample_index,
                start_time_utc,
            )
            if run_up:
                self._create_result_tables()
            if drift_figures is not None:
                self._create_drift(drift_figures)
            self._file.swmr_mode = True
        except BaseException:
            self._file.close()
            raise
        self._overview = OverviewAccumulator(
            len(channels),
            fmt.OVERVIEW_BASE,
            fmt.OVERVIEW_RATIO,
            fmt.OVERVIEW_LEVELS,
            fmt.SAMPLE_DTYPE,
        )

    def _create_layout(
        self,
        channels: Sequence[ChannelInfo],
        sample_rate_hz: float,
        metadata: RecordingMetadata,
        sim_trace_names: Sequence[str],
        first_sample_index: int,
        start_time_utc: datetime,
    ) -> None:
        f = self._file
        chunk = fmt.chunk_samples(sample_rate_hz)
        fmt.write_root_attributes(
            f.attrs,
            metadata,
            format_version=fmt.FORMAT_VERSION,
            start_time_utc=start_time_utc.isoformat().replace("+00:00", "Z"),
            sample_rate_hz=sample_rate_hz,
            first_sample_index=first_sample_index,
            channel_names=self._channel_names,
            sim_trace_names=sim_trace_names,
        )

        f.create_dataset(fmt.CONFIG_DATASET, data=metadata.config_text, dtype=h5py.string_dtype())
        # 0 while writing, 1 once closed cleanly: a dataset, because SWMR may not touch attributes.
        f.create_dataset(fmt.COMPLETE_DATASET, data=np.uint8(0))

        group = f.create_group(fmt.CHANNELS_GROUP)
        self._channel_ds: list[h5py.Dataset] = []
        for info in channels:
            ds = self._growable(group, info.name, fmt.SAMPLE_DTYPE, chunk, fmt.FILL_VALUE)
            fmt.write_channel_attributes(ds.attrs, info)
            self._channel_ds.append(ds)

        sim = f.create_group(fmt.SIM_GROUP)
        self._sim_ds: dict[str, h5py.Dataset] = {
            name: self._growable(sim, name, fmt.sim_dtype(name), chunk, fmt.FILL_VALUE)
            for name in sim_trace_names
        }

        overview = f.create_group(fmt.OVERVIEW_GROUP)
        self._overview_ds: list[list[h5py.Dataset]] = []
        for level in range(fmt.OVERVIEW_LEVELS):
            lg = overview.create_group(fmt.overview_level_name(level))
            lg.attrs["samples_per_bin"] = fmt.samples_per_bin(level)
            self._overview_ds.append(
                [
                    lg.create_dataset(
                        name,
                        shape=(0, 2),
                        maxshape=(None, 2),
                        chunks=(1024, 2),
                        dtype=fmt.SAMPLE_DTYPE,
                        fillvalue=fmt.FILL_VALUE,
                        fletcher32=True,
                        **_append_cache(1024 * 2 * fmt.SAMPLE_DTYPE.itemsize),
                    )
                    for name in self._channel_names
                ]
            )

        events = f.create_group(fmt.EVENTS_GROUP)
        self._event_index = self._growable(events, "sample_index", np.dtype(np.int64), 256, 0)
        self._event_kind = self._growable(
            events, "kind", fmt.fixed_string_type(fmt.KIND_LENGTH), 256, b""
        )
        # 64 rows a chunk: a chunk of 1 KiB messages is allocated whole on the first event.
        self._event_message = self._growable(
            events, "message", fmt.fixed_string_type(fmt.MESSAGE_LENGTH), 64, b""
        )
        gaps = f.create_group(fmt.GAPS_GROUP)
        self._gap_first = self._growable(gaps, "first_index", np.dtype(np.int64), 256, 0)
        self._gap_count = self._growable(gaps, "count", np.dtype(np.int64), 256, 0)

    def _create_result_tables(self) -> None:
        """The run's result tables (the run-up curve, the holds), empty until the run ends
        (SWMR cannot create them then)."""
        for (group_name, stored, columns), into in zip(
            fmt.RESULT_TABLES, (self._run_up_ds, self._holds_ds), strict=True
        ):
            group = self._file.create_group(group_name)
            for name, units, dtype in columns:
                ds = self._growable(group, name, dtype, 256, 0)
                ds.attrs["units"] = units
                into[name] = ds
            self._file.create_dataset(stored, data=np.uint8(0))

    def write_run_up(self, columns: Mapping[str, npt.NDArray[np.generic]]) -> None:
        """The run-up curve (every column of ``fmt.RUN_UP_COLUMNS``, one row a speed bin)."""
        self._write_table(self._run_up_ds, columns, "run-up", fmt.RUN_UP_STORED_DATASET)

    def write_holds(self, columns: Mapping[str, npt.NDArray[np.generic]]) -> None:
        """The run's steady holds (every column of ``fmt.HOLD_COLUMNS``, one row a hold)."""
        self._write_table(self._holds_ds, columns, "holds", fmt.HOLDS_STORED_DATASET)

    def _write_table(
        self,
        datasets: Mapping[str, h5py.Dataset],
        columns: Mapping[str, npt.NDArray[np.generic]],
        what: str,
        stored: str,
    ) -> None:
        if not datasets:
            raise ValueError(f"{self.path} was created without a {what} table")
        rows = {len(columns[name]) for name in datasets}
        if len(rows) != 1:
            raise ValueError(f"{what} columns of different lengths: {sorted(rows)}")
        n = rows.pop()
        for name, ds in datasets.items():
            ds.resize((n,))
            if n:
                ds[:] = np.asarray(columns[name], dtype=ds.dtype)
        self._file[stored][()] = np.uint8(1)

    def _create_drift(self, figures: Sequence[str]) -> None:
        """The drift table (one row per watched hold), empty until the run ends."""
        group = self._file.create_group(fmt.DRIFT_GROUP)
        group.attrs["figures"] = list(figures)
        for name, units, dtype in fmt.drift_columns(figures):
            ds = self._growable(group, name, dtype, 64, 0)
            ds.attrs["units"] = units
            self._drift_ds[name] = ds
        self._file.create_dataset(fmt.DRIFT_STORED_DATASET, data=np.uint8(0))

    def write_drift(self, columns: Mapping[str, npt.NDArray[np.generic]]) -> None:
        """The drift table (every column of ``fmt.drift_columns``, one row a hold)."""
        if not self._drift_ds:
            raise ValueError(f"{self.path} was created without a drift table")
        rows = {len(columns[name]) for name in self._drift_ds}
        if len(rows) != 1:
            raise ValueError(f"drift columns of different lengths: {sorted(rows)}")
        n = rows.pop()
        for name, ds in self._drift_ds.items():
            ds.resize((n,))
            if n:
                ds[:] = np.asarray(columns[name], dtype=ds.dtype)
        self._file[fmt.DRIFT_STORED_DATASET][()] = np.uint8(1)

    @staticmethod
    def _growable(
        group: h5py.Group, name: str, dtype: np.dtype | h5py.Datatype, chunk: int, fill: object
    ) -> h5py.Dataset:
        return fmt.growable_dataset(
            group, name, dtype, chunk, fill, **_append_cache(chunk * np.dtype(dtype).itemsize)
        )

    def append_samples(self, position: int, samples: npt.NDArray[np.float32]) -> None:
        """Write (channels × n) samples whose first one is at recording index ``position``."""
        if position < self.n_samples:
            raise ValueError(
                f"samples at index {position} overlap the {self.n_samples} already written"
            )
        if position > self.n_samples:
            self._skip_lost(position)
        end = position + samples.shape[1]
        for ds, row in zip(self._channel_ds, samples, strict=True):
            ds.resize((end,))
            ds[position:end] = row
        self.n_samples = end
        self._write_overview(self._overview.push(samples))

    def _skip_lost(self, position: int) -> None:
        """Lost samples: record the gap, grow the datasets (the fill value makes them NaN)."""
        first = self.n_samples
        self.record_gap(first, position - first)
        for ds in self._channel_ds:
            ds.resize((position,))
        n_channels = len(self._channel_ds)
        at = first
        while at < position:
            piece = min(_NAN_PIECE, position - at)
            nan = np.full((n_channels, piece), fmt.FILL_VALUE, dtype=fmt.SAMPLE_DTYPE)
            self._write_overview(self._overview.push(nan))
            at += piece
        self.n_samples = position

    def _write_overview(
        self, levels: list[tuple[npt.NDArray[np.floating], npt.NDArray[np.floating]]]
    ) -> None:
        for datasets, (mins, maxs) in zip(self._overview_ds, levels, strict=True):
            n_new = mins.shape[1]
            if n_new == 0:
                continue
            start = datasets[0].shape[0]
            pairs = np.stack((mins, maxs), axis=2)  # channels × bins × 2
            for ds, rows in zip(datasets, pairs, strict=True):
                ds.resize((start + n_new, 2))
                ds[start:] = rows

    def sim_samples(self) -> int:
        """The shortest model trace's length (``n_samples`` when there are none)."""
        if not self._sim_ds:
            return self.n_samples
        return min(ds.shape[0] for ds in self._sim_ds.values())

    def append_sim(self, position: int, traces: Mapping[str, npt.NDArray[np.floating]]) -> None:
        for name, values in traces.items():
            ds = self._sim_ds[name]
            end = position + values.shape[0]
            if end > ds.shape[0]:
                ds.resize((end,))
            ds[position:end] = values.astype(ds.dtype, copy=False)

    def append_events(self, events: Sequence[Event]) -> None:
        if not events:
            return
        self._append_rows(
            (
                (self._event_index, np.array([e.sample_index for e in events], dtype=np.int64)),
                # One byte of each fixed-length string is its NUL terminator.
                (
                    self._event_kind,
                    np.array(
                        [fmt.encode_fixed(e.kind, fmt.KIND_LENGTH - 1) for e in events],
                        dtype=fmt.KIND_DTYPE,
                    ),
                ),
                (
                    self._event_message,
                    np.array(
                        [fmt.encode_fixed(e.message, fmt.MESSAGE_LENGTH - 1) for e in events],
                        dtype=fmt.MESSAGE_DTYPE,
                    ),
                ),
            )
        )

    @staticmethod
    def _append_rows(columns: Sequence[tuple[h5py.Dataset, npt.NDArray[Any]]]) -> None:
        """Rows added to a table's columns together, or not at all: a write that fails (a full
        disk) after the columns were grown would leave rows reserved and never written (an
        event of kind "" at 0 s), so the columns are cut back to where they were."""
        start = int(columns[0][0].shape[0])
        end = start + len(columns[0][1])
        try:
            for ds, values in columns:
                ds.resize((end,))
                ds[start:end] = values
        except BaseException:
            with contextlib.suppress(Exception):
                for ds, _ in columns:
                    ds.resize((start,))
            raise

    def record_gap(self, first: int, count: int) -> None:
        """Add the part of [first, first + count) not already in the gaps table."""
        pieces = [(first, first + count)]
        for lo, hi in self._gaps:
            next_pieces = []
            for a, b in pieces:
                if b <= lo or a >= hi:
                    next_pieces.append((a, b))
                    continue
                if a < lo:
                    next_pieces.append((a, lo))
                if b > hi:
                    next_pieces.append((hi, b))
            pieces = next_pieces
        pieces = [(a, b) for a, b in pieces if b > a]
        if not pieces:
            return
        self._append_rows(
            (
                (self._gap_first, np.array([a for a, _ in pieces], dtype=np.int64)),
                (self._gap_count, np.array([b - a for a, b in pieces], dtype=np.int64)),
            )
        )
        self._gaps.extend(pieces)

    def gaps(self) -> list[Gap]:
        return [Gap(a, b - a) for a, b in self._gaps]

    def flush(self) -> None:
        self._file.flush()

    def finish(self) -> None:
        """Close the overview's last bins and mark the file complete (before the last flush)."""
        self._write_overview(self._overview.finish())
        indices = self._event_index[:]
        if indices.size and int(indices.max()) > self.n_samples:
            # An event after the last sample stored (the run stopped, or its recorder failed,
            # before the block it happened in was written) is kept at the file's end, where the
            # run stopped: a closed file's events point at its samples (docs/recording-format.md).
            self._event_index[:] = np.minimum(indices, self.n_samples)
        self._file[fmt.COMPLETE_DATASET][()] = np.uint8(1)
        self._file.flush()

    def abandon(self) -> None:
        """Close after a write failure without writing anything more to the file.

        HDF5 cannot close a file it cannot flush, and then crashes the process at exit retrying.
        The file on disk is already as good as it gets (every sample up to the last flush, as
        after a crash), so HDF5's descriptor is pointed at a scratch file first: its last
        writes land there, the close succeeds, the recording is left as it was.
        """
        with contextlib.suppress(BaseException):
            fd = self._file.id.get_vfd_handle()
            scratch = _scratch_fd()
            os.dup2(scratch, fd)
            os.close(scratch)
        # A process file-size limit (RLIMIT_FSIZE) bounds the scratch file too, and the last
        # writes land past it: lift the soft limit to the hard one for the close only.
        with _file_size_limit_lifted(), contextlib.suppress(BaseException):
            self.close()

    def close(self) -> None:
        # Drop our dataset handles before the file: after a failed write, HDF5 may refuse to
        # close the file, and handles still alive then crash at garbage collection.
        self._channel_ds = []
        self._sim_ds = {}
        self._overview_ds = []
        self._run_up_ds = {}
        self._drift_ds = {}
        self._holds_ds = {}
        for name in ("_event_index", "_event_kind", "_event_message", "_gap_first", "_gap_count"):
            self.__dict__.pop(name, None)
        self._file.close()


@contextlib.contextmanager
def _file_size_limit_lifted() -> Iterator[None]:
    try:
        import resource
    except ImportError:  # Windows: no such limit
        yield
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    lifted = False
    if soft != hard:
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(resource.RLIMIT_FSIZE, (hard, hard))
            lifted = True
    try:
        yield
    finally:
        if lifted:
            with contextlib.suppress(ValueError, OSError):
                resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))


def _scratch_fd() -> int:
    """A writable descriptor that does not touch the recording's disk."""
    if hasattr(os, "memfd_create"):
        return os.memfd_create("hwm-abandoned-recording")
    with tempfile.TemporaryFile() as scratch:
        return os.dup(scratch.fileno())
