"""Reading an HDF5 recording lazily: open an hour-long file in milliseconds, read what is asked.

A file still being written (or left by a killed writer) is opened in SWMR read mode, which sees
everything up to the writer's last flush; ``refresh()`` shows what was flushed since.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar, cast

import h5py
import numpy as np
import numpy.typing as npt

from recordings import format as fmt
from recordings import layout
from recordings.base import RecordingBase, Units
from recordings.damaged import (
    dataset_problem,
    intact_samples,
    open_hdf5,
)
from recordings.errors import (
    DamagedRecordingError,
    NotARecordingError,
    RecordingFormatError,
    TruncatedRecordingError,
)
from recordings.metadata import Event, Gap, RecordingMetadata
from recordings.opening_checks import channel_info, check_layout, check_lengths, check_tables
from recordings.overview import Overview

_Method = TypeVar("_Method", bound=Callable[..., Any])
_T = TypeVar("_T")


def _reads_file(method: _Method) -> _Method:
    """What h5py raises while it reads a damaged file after it opened (an object header that
    fails its checksum, a table that cannot be opened) is a DamagedRecordingError naming the
    file and what was being read, never an h5py error."""

    @functools.wraps(method)
    def reading(self: Recording, *args: Any, **kwargs: Any) -> Any:
        try:
            return method(self, *args, **kwargs)
        except RecordingFormatError:
            raise
        except (KeyError, OSError, RuntimeError, TypeError, IndexError) as error:
            what = method.__name__.strip("_").replace("_", " ")
            text = str(error).splitlines()[0].strip("'\"") if str(error) else type(error).__name__
            raise DamagedRecordingError(
                f"{self.path} is damaged: its {what} cannot be read ({text})"
            ) from None

    return cast(_Method, reading)


_SUFFIX_UNITS = {"rpm": "rpm", "j": "J", "rad": "rad", "mm": "mm", "n": "N", "s": "s", "w": "W"}


def _unit_from_suffix(name: str) -> str:
    return _SUFFIX_UNITS.get(name.rsplit("_", 1)[-1].lower(), "") if "_" in name else ""


def _text(value: object) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    return str(value)


class Recording(RecordingBase):
    """An HDF5 recording opened for reading. Use ``Recording.open(path)``."""

    sim_trace_names: tuple[str, ...]
    _sim_ds: dict[str, h5py.Dataset]

    def __init__(
        self,
        path: Path,
        file: h5py.File,
        swmr: bool,
        cut: bool = False,
        salvage: bool = False,
        stored_eof: int | None = None,
    ) -> None:
        self.path = path
        self._file = file
        self._swmr = swmr
        self._limit: int | None = None
        self._file_size = 0
        attrs = file.attrs
        try:
            present = set(attrs.keys())
            kind = layout.readable_text(attrs.get("format", ""))
        except (RuntimeError, OSError, KeyError):
            # Not even the list of attributes reads: their storage is damaged or cut off.
            present, kind = set(), ""
        missing = [name for name in fmt.REQUIRED_ROOT_ATTRIBUTES if name not in present]
        if cut and (missing or kind != fmt.FORMAT_NAME):
            # Past the cut HDF5 reads zeros: the root attributes of a badly cut file are gone.
            size = path.stat().st_size
            promised = f" of the {stored_eof}" if stored_eof is not None else ""
            raise TruncatedRecordingError(
                f"{path} is truncated beyond repair: it has {size} bytes{promised} its HDF5 "
                f"header says, and its root attributes lie past the cut"
            )
        if kind != fmt.FORMAT_NAME:
            tops = sorted(file.keys())
            raise NotARecordingError(
                f"{path} is an HDF5 file but not an hwm-rig recording (no root attribute "
                f"format = {fmt.FORMAT_NAME!r}; top-level objects: {tops})"
            )
        if missing:
            raise NotARecordingError(
                f"{path} is an incomplete or damaged recording: it lacks the root "
                f"attribute{'s' if len(missing) > 1 else ''} {', '.join(missing)}"
            )
        self.format_version = fmt.check_version(path, layout.readable_text(attrs["format_version"]))
        try:
            self._read_header(attrs, salvage)
        except RecordingFormatError:
            raise
        except (KeyError, ValueError, TypeError, OSError) as error:
            raise NotARecordingError(
                f"{path} is an incomplete or damaged recording: {error}"
            ) from None
        # Open for SWMR (a writer running, or killed): the writer may have allocated more than
        # it has written yet, so only the samples wholly in the file are shown.
        self._bound_by_file = swmr or cut
        self._update_limit()
        if cut and not salvage:
            intact = self.n_samples
            readable = (
                f"its first {intact} samples ({intact / self.sample_rate_hz:.3f} s) are intact "
                f"and can be read with salvage (--salvage)"
                if intact
                else "none of its samples is intact"
            )
            raise TruncatedRecordingError(
                f"{path} is truncated: it has {path.stat().st_size} bytes, fewer than its HDF5 "
                f"header says; {readable}"
            )
        self._cut = cut
        self.notices: list[str] = list(self._header_notices)
        if cut:  # opened with salvage: said wherever the file is read, not only in its error
            intact = self.n_samples
            self.notices.append(
                f"truncated: it has {path.stat().st_size} bytes, fewer than its HDF5 header says; "
                f"read at its first {intact} samples ({intact / self.sample_rate_hz:.3f} s), "
                "which are intact"
            )
        self._set_aside: set[str] = set()
        # Each field once, here (recordings/opening_checks.py): a replay or an export then never
        # meets a table row or a dataset the format does not allow.
        check_layout(self, salvage)
        check_lengths(self, salvage)
        check_tables(self, salvage)

    def _update_limit(self) -> None:
        if not self._bound_by_file:
            return
        size = self.path.stat().st_size
        self._file_size = size
        self._limit = min(intact_samples(ds, size) for ds in self._channel_ds)

    def _field(self, check: Callable[[], _T], default: _T, salvage: bool) -> _T:
        """One field through its layout check: a value the format does not allow is damage,
        refused, or with salvage replaced by ``default`` with a notice."""
        try:
            return check()
        except layout.LayoutProblem as problem:
            if not salvage:
                raise DamagedRecordingError(
                    f"{self.path} is damaged: {problem}; the rest of it can be read with salvage "
                    "(--salvage)"
                ) from None
            self._header_notices.append(f"{problem}: read as {default!r}")
            return default

    def _read_header(self, attrs: h5py.AttributeManager, salvage: bool) -> None:
        f = self._file
        self._header_notices: list[str] = []
        try:
            # Without a time base or the list of channels nothing can be read: never salvaged.
            self.sample_rate_hz = layout.sample_rate(attrs["sample_rate_hz"])
            names = layout.name_list(
                attrs["channel_names"], "root attribute channel_names", allow_empty=False
            )
        except layout.LayoutProblem as refused:
            raise DamagedRecordingError(f"{self.path} is damaged: {refused}") from None
        self.start_time_utc = self._field(
            lambda: layout.start_time(attrs["start_time_utc"]), "", salvage
        )
        self.first_sample_index = self._field(
            lambda: layout.first_sample_index(attrs["first_sample_index"]), 0, salvage
        )
        self.sim_trace_names = self._field(
            lambda: layout.name_list(
                attrs.get("sim_trace_names", "[]"),
                "root attribute sim_trace_names",
                allow_empty=True,
            ),
            (),
            salvage,
        )
        group = f.get(fmt.CHANNELS_GROUP)
        if not isinstance(group, h5py.Group):
            raise KeyError(f"no /{fmt.CHANNELS_GROUP} group")
        missing = [n for n in names if n not in group]
        if missing:
            raise KeyError(f"channel datasets {missing} are missing from /{fmt.CHANNELS_GROUP}")
        self._channel_ds: list[h5py.Dataset] = [group[n] for n in names]
        for name, ds in zip(names, self._channel_ds, strict=True):
            problem = dataset_problem(ds, layout.READINGS)
            if problem:
                raise DamagedRecordingError(
                    f"{self.path} is damaged: /{fmt.CHANNELS_GROUP}/{name} {problem} (a channel "
                    "is one reading per sample)"
                )
        self.channels = tuple(
            channel_info(self, n, ds, salvage)
            for n, ds in zip(names, self._channel_ds, strict=True)
        )
        config = f.get(fmt.CONFIG_DATASET)
        properties: dict[str, str | float] = {}
        for key, value in attrs.items():
            if key.startswith("test."):
                check = functools.partial(layout.test_property, value, f"root attribute {key}")
                read = self._field(check, cast(str | float, ""), salvage)
                properties[key[5:]] = read
        texts = {
            name: self._field(
                functools.partial(layout.text, attrs.get(name, ""), f"root attribute {name}"),
                "",
                salvage,
            )
            for name in ("operator", "notes", "source", "software_version")
        }
        self.metadata = RecordingMetadata(
            operator=texts["operator"],
            notes=texts["notes"],
            source=texts["source"],
            simulated=self._field(
                lambda: layout.flag(attrs.get("simulated", 0), "root attribute simulated"),
                False,
                salvage,
            ),
            test_properties=properties,
            config_text=self._field(lambda: self._config_text(config), "", salvage),
            software_version=texts["software_version"],
        )
        self._sim_ds = {
            n: f[f"{fmt.SIM_GROUP}/{n}"]
            for n in self.sim_trace_names
            if f"{fmt.SIM_GROUP}/{n}" in f
        }
        absent = [n for n in self.sim_trace_names if n not in self._sim_ds]
        if absent:
            # Listed but not stored (a /sim group deleted or never written): every reader goes
            # by what is stored, so a replay never asks for a trace that is not there.
            self._header_notices.append(
                f"root attribute sim_trace_names lists {', '.join(absent)}, which /"
                f"{fmt.SIM_GROUP} does not hold: read without {'them' if len(absent) > 1 else 'it'}"
            )
            self.sim_trace_names = tuple(self._sim_ds)

    @staticmethod
    def _config_text(config: object) -> str:
        if config is None:
            return ""
        if not isinstance(config, h5py.Dataset) or config.shape not in ((), (1,)):
            raise layout.LayoutProblem(f"/{fmt.CONFIG_DATASET}", "is not one string")
        return layout.text(config[()], f"/{fmt.CONFIG_DATASET}")

    @property
    def set_aside(self) -> frozenset[str]:
        """The objects (``events``, ``events/kind``, ``overview``, ...) opened with salvage and
        set aside as not readable as the format says."""
        return frozenset(self._set_aside)

    @property
    def channel_datasets(self) -> tuple[h5py.Dataset, ...]:
        """The channels' datasets, in channel order (for tools that copy them)."""
        return tuple(self._channel_ds)

    @property
    def sim_datasets(self) -> dict[str, h5py.Dataset]:
        """The model traces' datasets the reader accepted, by name."""
        return dict(self._sim_ds)

    @property
    def stored_sim_traces(self) -> tuple[str, ...]:
        """The model traces the file holds (``sim_trace_names`` less any never created)."""
        return tuple(self._sim_ds)

    @property
    def sim_trace_units(self) -> tuple[str, ...]:
        """The unit of each stored model trace (as ``stored_sim_traces``), from its name:
        ``model_<channel>`` is in that channel's engineering unit; ``…_rpm`` rpm, ``…_j`` J,
        ``…_rad`` rad, ``…_mm`` mm, ``…_n`` N; "" when the name says none."""
        by_channel = {f"model_{c.name}": c.calibration.units for c in self.channels}
        return tuple(by_channel.get(n) or _unit_from_suffix(n) for n in self._sim_ds)

    @classmethod
    def open(cls, path: str | os.PathLike[str], *, salvage: bool = False) -> Recording:
        """Open without loading any samples; raises a RecordingFormatError saying what is wrong.

        A truncated file (cut off in a copy, or by a disk that filled) raises
        TruncatedRecordingError unless ``salvage`` is true: then only its intact leading samples
        are readable (``truncated`` is true) and its overview is computed from them.
        """
        p = Path(path)
        file, swmr, stored_eof = open_hdf5(p)
        cut = stored_eof is not None
        try:
            return cls(p, file, swmr, cut, salvage, stored_eof)
        except RecordingFormatError:
            file.close()
            raise
        except (KeyError, OSError, RuntimeError, IndexError, TypeError, ValueError) as error:
            # Whatever else a damaged file makes h5py or numpy raise is still "damaged".
            file.close()
            if cut:
                raise TruncatedRecordingError(
                    f"{p} is truncated beyond repair: it has {p.stat().st_size} bytes of the "
                    f"{stored_eof} its HDF5 header says ({error})"
                ) from None
            raise RecordingFormatError(f"{p} is damaged: {error}") from None
        except BaseException:
            file.close()
            raise

    # ---- what is in the file -------------------------------------------------------------------

    @property
    def description(self) -> str:
        source = f" of {self.metadata.source}" if self.metadata.source else ""
        return f"recording {self.path}{source}"

    @property
    def live(self) -> bool:
        """True when opened in SWMR mode: a writer has it open, or was killed before closing."""
        return self._swmr

    @property
    @_reads_file
    def complete(self) -> bool:
        """True once the writer closed the file cleanly."""
        ds = self._file.get(fmt.COMPLETE_DATASET)
        if ds is None or fmt.COMPLETE_DATASET in self._set_aside:
            return False
        if self._swmr:
            ds.refresh()
        return bool(np.asarray(ds[()]).reshape(-1)[0])

    @property
    def truncated(self) -> bool:
        """True when opened with salvage: the file is shorter than HDF5 says it should be."""
        return self._cut

    @property
    @_reads_file
    def n_samples(self) -> int:
        n = min(int(ds.shape[0]) for ds in self._channel_ds)
        return n if self._limit is None else min(n, self._limit)

    @_reads_file
    def _read_into(self, start: int, stop: int, out: npt.NDArray[np.float64]) -> None:
        for row, ds in zip(out, self._channel_ds, strict=True):
            row[:] = self._read_rows(ds, start, stop)

    def _read_rows(self, ds: h5py.Dataset, start: int, stop: int) -> npt.NDArray[np.generic]:
        """``ds[start:stop]``; a chunk whose checksum fails (or that cannot be read) is a
        DamagedRecordingError naming the dataset and the samples, never an h5py error."""
        try:
            return np.asarray(ds[start:stop])
        except (OSError, RuntimeError) as error:
            rate = self.sample_rate_hz
            raise DamagedRecordingError(
                f"{self.path} is damaged: {ds.name} samples {start}–{stop - 1} "
                f"({start / rate:.3f}–{stop / rate:.3f} s) cannot be read "
                f"({str(error).splitlines()[0] if str(error) else type(error).__name__}); "
                "`hwm info --verify` lists every damaged chunk"
            ) from None

    @property
    def hdf5_file(self) -> h5py.File:
        """The open h5py file, for tools that look at its objects (``recordings.verify``)."""
        return self._file

    def readable_rows(self, ds: h5py.Dataset) -> int:
        """Rows of ``ds`` really in the file (fewer than its shape in a file cut short or not
        closed, where HDF5 would read zeros or fill past what was written)."""
        return self._readable(ds)

    @_reads_file
    def read_sim(
        self, start_s: float = 0.0, end_s: float | None = None
    ) -> dict[str, npt.NDArray[np.float64]]:
        """The model's traces over the same window as ``read``; NaN where none was recorded."""
        start, stop = self.index_range(start_s, end_s)
        return self.read_sim_indices(start, stop)

    @_reads_file
    def read_sim_indices(
        self,
        start: int,
        stop: int,
        names: Sequence[str] | None = None,
        dtype: npt.DTypeLike = np.float64,
    ) -> dict[str, npt.NDArray[Any]]:
        """The model's traces at recording indices [start, stop) (only ``names`` when given:
        KeyError for one not stored; as ``dtype``, float32 being the values as stored); NaN
        where none was recorded."""
        out = {}
        chosen = self._sim_ds if names is None else {n: self._sim_ds[n] for n in names}
        for name, ds in chosen.items():
            values = np.full(stop - start, np.nan, dtype=dtype)
            have = max(0, min(stop, self._readable(ds)) - start)
            if have:
                values[:have] = self._read_rows(ds, start, start + have)
            out[name] = values
        return out

    def _readable(self, ds: h5py.Dataset) -> int:
        """Rows of ``ds`` that are really in the file (all of them unless opened for SWMR)."""
        n = int(ds.shape[0])
        return min(n, intact_samples(ds, self._file_size)) if self._bound_by_file else n

    def _table_length(self, group: str, names: tuple[str, ...]) -> list[h5py.Dataset]:
        if group in self._set_aside:
            return []
        g = self._file.get(group)
        if not isinstance(g, h5py.Group):
            return []
        return [g[n] for n in names if n in g]

    @property
    @_reads_file
    def events(self) -> tuple[Event, ...]:
        ds = self._table_length(fmt.EVENTS_GROUP, ("sample_index", "kind", "message"))
        if len(ds) != 3:
            return ()
        n = min(self._readable(d) for d in ds)
        if n == 0:
            return ()
        index, kind, message = (self._read_rows(d, 0, n) for d in ds)
        events = [
            Event(int(i), fmt.decode_fixed(k), fmt.decode_fixed(m))
            for i, k, m in zip(index, kind, message, strict=True)
        ]
        return tuple(sorted(events, key=lambda e: e.sample_index))

    @property
    @_reads_file
    def gaps(self) -> tuple[Gap, ...]:
        ds = self._table_length(fmt.GAPS_GROUP, ("first_index", "count"))
        if len(ds) != 2:
            return ()
        n = min(self._readable(d) for d in ds)
        if n == 0:
            return ()
        first, count = (self._read_rows(d, 0, n) for d in ds)
        # Rows are in the order losses were reported; readers want them in time order.
        return tuple(sorted(Gap(int(a), int(c)) for a, c in zip(first, count, strict=True)))

    @property
    @_reads_file
    def drift(self) -> dict[str, npt.NDArray[np.generic]] | None:
        group = self._file.get(fmt.DRIFT_GROUP)
        figures = group.attrs.get("figures", []) if isinstance(group, h5py.Group) else []
        columns = fmt.drift_columns([str(f) for f in figures])
        return self._result_table(fmt.DRIFT_GROUP, fmt.DRIFT_STORED_DATASET, columns)

    @property
    @_reads_file
    def run_up(self) -> dict[str, npt.NDArray[np.generic]] | None:
        return self._result_table(fmt.RUN_UP_GROUP, fmt.RUN_UP_STORED_DATASET, fmt.RUN_UP_COLUMNS)

    @property
    @_reads_file
    def holds(self) -> dict[str, npt.NDArray[np.generic]] | None:
        return self._result_table(fmt.HOLDS_GROUP, fmt.HOLDS_STORED_DATASET, fmt.HOLD_COLUMNS)

    def _result_table(
        self, where: str, stored_flag: str, layout: tuple[tuple[str, str, np.dtype], ...]
    ) -> dict[str, npt.NDArray[np.generic]] | None:
        if fmt.RESULT_GROUP in self._set_aside or where not in self._file:
            return None
        if not self.complete:
            return None  # still being written, or its writer was killed: not stored yet
        stored = self._file[stored_flag]
        if not bool(np.asarray(stored[()]).reshape(-1)[0]):
            return None
        group = self._file[where]
        columns = {
            name: self._read_rows(group[name], 0, int(group[name].shape[0]))
            for name, _, _ in layout
            if name in group  # a drift table keeps the columns of the figures it watched
        }
        if len({c.shape[0] for c in columns.values()}) != 1:
            raise DamagedRecordingError(
                f"{self.path} is damaged: the columns of /{where} differ in length "
                f"({', '.join(f'{n} {c.shape[0]}' for n, c in columns.items())})"
            )
        return columns

    @_reads_file
    def overview(
        self,
        level: int | None = None,
        max_points: int = 2000,
        units: Units = "volts",
        start_s: float = 0.0,
        end_s: float | None = None,
    ) -> Overview:
        """The stored min/max at one level, completed from raw samples the writer had not binned.

        Reads only the bins of the window (at most about ``max_points``), so drawing a whole
        file costs the same for a minute and for an hour.
        """
        level, first_bin, stop = self._overview_span(level, max_points, start_s, end_s)
        spb = fmt.samples_per_bin(level)
        group = self._file.get(f"{fmt.OVERVIEW_GROUP}/{fmt.overview_level_name(level)}")
        if (
            not isinstance(group, h5py.Group)
            or self.truncated
            or fmt.OVERVIEW_GROUP in (self._set_aside)
        ):
            return super().overview(level, max_points, units, start_s, end_s)
        n = self.n_samples
        datasets = [group[name] for name in self.channel_names]
        if self._swmr:
            for ds in datasets:
                ds.refresh()
        stored = min(self._readable(ds) for ds in datasets)
        # A closed file's last stored bin is partial and final; a live file's bins are all whole,
        # and the samples after them are binned here from the raw data.
        use = min(stored, math.ceil(n / spb)) if self.complete else min(stored, n // spb)
        last_bin = max(first_bin, min(use, -(-stop // spb)))
        mins = np.empty((len(datasets), last_bin - first_bin))
        maxs = np.empty_like(mins)
        if last_bin > first_bin:
            for row, ds in enumerate(datasets):
                pairs = self._read_rows(ds, first_bin, last_bin)
                mins[row], maxs[row] = pairs[:, 0], pairs[:, 1]
        covered = max(first_bin, last_bin) * spb
        if covered < stop:
            tail_min, tail_max = self._computed_bins(covered, stop, spb)
            mins = np.concatenate((mins, tail_min), axis=1)
            maxs = np.concatenate((maxs, tail_max), axis=1)
        return self._make_overview(level, mins, maxs, units, first_bin)

    @_reads_file
    def refresh(self) -> None:
        if not self._swmr:
            return
        for ds in (*self._channel_ds, *self._sim_ds.values()):
            ds.refresh()
        self._update_limit()
        for group, names in (
            (fmt.EVENTS_GROUP, ("sample_index", "kind", "message")),
            (fmt.GAPS_GROUP, ("first_index", "count")),
        ):
            for ds in self._table_length(group, names):
                ds.refresh()

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> Recording:
        return self
