"""Recovering a recording whose writer never closed it (killed, its PC lost power, its disk
failed): a closed, complete copy that any HDF5 tool opens, or the status flags cleared in place.

HDF5 marks a file open for writing in its superblock; a killed writer leaves the mark, and every
reader but a SWMR one (h5py without ``swmr=True``, MATLAB, HDFView, h5dump) refuses the file until
it is cleared. The copy holds what a reader of the original sees: every channel at the length
they all have (the samples up to the writer's last flush), the model traces, events and gaps up
to there, the overview's whole bins, the metadata, with ``/complete`` = 1, the root attributes
``recovered_from`` and ``recovered_utc``, and a last event of kind ``recovered`` saying so.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import h5py
import numpy as np

from recordings import format as fmt
from recordings.damaged import read_head, read_superblock, writers_of
from recordings.errors import DamagedRecordingError, RecordingFormatError
from recordings.metadata import ChannelInfo, Event, Gap
from recordings.reader import Recording

_ROWS_PER_COPY = 1 << 20


@dataclass(frozen=True, slots=True)
class FileState:
    """What a recording's header and the system say about who has it open."""

    complete: bool  # /complete = 1: closed cleanly by its writer
    marked_open: bool  # the superblock's status flags say a writer has it open
    writer_pids: tuple[int, ...]  # processes that have it open now (Linux; () elsewhere)

    @property
    def killed(self) -> bool:
        """Left open by a writer that is gone: what ``hwm recover`` is for."""
        return self.marked_open and not self.writer_pids

    def describe(self, path: Path) -> str:
        if self.writer_pids:
            pids = ", ".join(str(p) for p in self.writer_pids)
            return f"being written (process {pids} has it open)"
        if self.marked_open:
            return (
                "not closed: its writer was killed or lost power, and other HDF5 tools (h5py "
                f"without SWMR, MATLAB, HDFView) refuse it until recovered: hwm recover {path}"
            )
        if not self.complete:
            return "not closed (its writer stopped without closing it)"
        return "complete"


def file_state(recording: Recording) -> FileState:
    path = recording.path
    try:
        block = read_superblock(read_head(path))
    except OSError:
        block = None
    marked = block is not None and block.open_for_writing
    complete = recording.complete
    pids = tuple(writers_of(path)) if (marked or not complete) else ()
    return FileState(complete, marked, pids)


@dataclass(frozen=True, slots=True)
class Recovered:
    samples: int
    duration_s: float
    events: int
    gaps: int
    sim_traces: dict[str, int]  # rows of each model trace kept
    left_out: dict[str, int]  # rows of a dataset past what every channel has, not copied
    not_saved: dict[str, str] = field(default_factory=dict)  # object → why it is not in the copy


# The objects a recording has, rebuilt in the copy from what the reader accepted of them (the
# tables, the flag, the configuration): a damaged one is never copied byte for byte into a copy
# that says it is complete.
_REBUILT = (
    fmt.CHANNELS_GROUP,
    fmt.SIM_GROUP,
    fmt.EVENTS_GROUP,
    fmt.GAPS_GROUP,
    fmt.CONFIG_DATASET,
    fmt.COMPLETE_DATASET,
)


def write_recovered_copy(recording: Recording, target: Path) -> Recovered:
    """Write ``recording`` as a closed, complete recording at ``target`` (created or replaced:
    the caller chooses a path that may be written, e.g. through ``rig.output_files``).

    The copy holds what the reader accepted (opened with salvage, it has set aside what it could
    not read): the channels at the length they all have, the model traces, events and gaps up to
    there, the overview and the run's result where they are whole, the metadata as read. What
    could not be saved is named in ``Recovered.not_saved``."""
    n = recording.n_samples
    rate = recording.sample_rate_hz
    src = recording.hdf5_file
    left_out: dict[str, int] = {}
    sim_rows: dict[str, int] = {}
    not_saved = {
        f"/{where}": "set aside: not as the format says (hwm info --salvage says why)"
        for where in sorted(recording.set_aside)
        if where != fmt.COMPLETE_DATASET  # written again: the copy is complete
    }
    with h5py.File(target, "w", libver=fmt.HDF5_LIBVER) as dst:
        _write_root_attributes(recording, dst)
        chunk = fmt.chunk_samples(rate)
        channels = dst.create_group(fmt.CHANNELS_GROUP)
        for info, ds in zip(recording.channels, recording.channel_datasets, strict=True):
            out = fmt.growable_dataset(channels, info.name, fmt.SAMPLE_DTYPE, chunk, fmt.FILL_VALUE)
            _copy_rows(recording, ds, out, n)
            readable = recording.readable_rows(ds)
            if readable > n:
                left_out[ds.name] = readable - n
            _write_channel_attributes(info, ds, out)
        sim = dst.create_group(fmt.SIM_GROUP)
        for name, ds in recording.sim_datasets.items():
            rows = min(recording.readable_rows(ds), n)
            # the source's own type: a 1.3 file's float64 model angle stays float64, a 1.2
            # file's float32 one stays as it was written
            out = fmt.growable_dataset(sim, name, ds.dtype, chunk, fmt.FILL_VALUE)
            _copy_rows(recording, ds, out, rows)
            _copy_attributes(ds, out)
            sim_rows[name] = rows
            if recording.readable_rows(ds) > rows:
                left_out[ds.name] = recording.readable_rows(ds) - rows
        dst.create_dataset(
            fmt.CONFIG_DATASET, data=recording.metadata.config_text, dtype=h5py.string_dtype()
        )
        dst.create_dataset(fmt.COMPLETE_DATASET, data=np.uint8(1))
        kept_events = [e for e in recording.events if e.sample_index <= n]
        kept_gaps = [g for g in recording.gaps if g.first_index <= n]
        for table, had, kept in (
            (fmt.EVENTS_GROUP, len(recording.events), len(kept_events)),
            (fmt.GAPS_GROUP, len(recording.gaps), len(kept_gaps)),
        ):
            if had > kept:
                left_out[f"/{table}"] = had - kept
        _write_tables(dst, kept_events, kept_gaps)
        skipped = set(recording.set_aside)
        if fmt.OVERVIEW_GROUP in src and not _whole_overview(recording):
            # A cut file's overview lies partly past the cut: a reader computes it again from
            # the samples, as for a file without one; half of one would be damage.
            skipped.add(fmt.OVERVIEW_GROUP)
            not_saved[f"/{fmt.OVERVIEW_GROUP}"] = (
                "not whole in the file (cut short): computed from the samples when read"
            )
        for name, obj in _other_objects(src):
            if any(name == top or name.startswith(f"{top}/") for top in skipped):
                continue
            try:
                _copy_other(recording, name, obj, dst, n, left_out)
            except (OSError, RuntimeError, KeyError, TypeError, ValueError) as error:
                not_saved[f"/{name}"] = f"cannot be read ({_first_line(error)})"
        events = _append_event(
            dst,
            n,
            f"recovered from {recording.path.name}, which its writer had not closed (killed, "
            f"or its PC lost power): {n} samples a channel ({n / rate:.3f} s) kept, up to its "
            "last flush",
        )
        gaps = len(kept_gaps)
    return Recovered(n, n / rate, events, gaps, sim_rows, left_out, not_saved)


def _whole_overview(recording: Recording) -> bool:
    """Every level of the overview present with a dataset for every channel, each read whole."""
    if recording.truncated or fmt.OVERVIEW_GROUP in recording.set_aside:
        return False
    src = recording.hdf5_file
    try:
        for level in range(fmt.OVERVIEW_LEVELS):
            group = src.get(f"{fmt.OVERVIEW_GROUP}/{fmt.overview_level_name(level)}")
            if not isinstance(group, h5py.Group):
                return False
            if any(
                not isinstance(group.get(name), h5py.Dataset) for name in recording.channel_names
            ):
                return False
    except (OSError, RuntimeError, KeyError):
        return False
    return True


def _first_line(error: BaseException) -> str:
    text = str(error).splitlines()
    return text[0].strip("'\"") if text and text[0] else type(error).__name__


def _write_root_attributes(recording: Recording, dst: h5py.File) -> None:
    """The source's attributes, with every field of the format as the reader read it (a field
    salvage replaced is written as read, so the copy opens without salvage)."""
    src = recording.hdf5_file
    for key, value in src.attrs.items():
        try:
            dst.attrs[key] = value
        except (TypeError, ValueError, OSError):
            continue  # an attribute of no HDF5 type the copy can hold: left out
    attrs = dst.attrs
    for key in [k for k in attrs if k.startswith("test.")]:
        del attrs[key]  # the test properties as the reader read them, and no other
    fmt.write_root_attributes(
        attrs,
        recording.metadata,
        format_version=recording.format_version,
        start_time_utc=recording.start_time_utc
        or datetime.now(UTC).isoformat().replace("+00:00", "Z"),
        sample_rate_hz=recording.sample_rate_hz,
        first_sample_index=recording.first_sample_index,
        channel_names=recording.channel_names,
        sim_trace_names=recording.stored_sim_traces,
    )
    attrs["recovered_from"] = str(recording.path)
    attrs["recovered_utc"] = datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")


def _write_channel_attributes(info: ChannelInfo, src: h5py.Dataset, out: h5py.Dataset) -> None:
    _copy_attributes(src, out)
    fmt.write_channel_attributes(out.attrs, info)


def _copy_attributes(src: h5py.HLObject, out: h5py.HLObject) -> None:
    for key, value in src.attrs.items():
        try:
            out.attrs[key] = value
        except (TypeError, ValueError, OSError):
            continue


def _copy_rows(recording: Recording, ds: h5py.Dataset, out: h5py.Dataset, rows: int) -> None:
    out.resize((rows, *out.shape[1:]))
    for at in range(0, rows, _ROWS_PER_COPY):
        stop = min(rows, at + _ROWS_PER_COPY)
        try:
            out[at:stop] = ds[at:stop]
        except (OSError, RuntimeError) as error:
            raise DamagedRecordingError(
                f"{recording.path} is damaged: {ds.name} rows {at}–{stop - 1} cannot be read "
                f"({_first_line(error)}); `hwm info --verify` lists every damaged chunk"
            ) from None


def _write_tables(dst: h5py.File, events: list[Event], gaps: list[Gap]) -> None:
    group = dst.create_group(fmt.EVENTS_GROUP)
    columns: tuple[tuple[str, np.dtype | h5py.Datatype, int, object, np.ndarray], ...] = (
        (
            "sample_index",
            np.dtype(np.int64),
            256,
            0,
            np.array([e.sample_index for e in events], dtype=np.int64),
        ),
        (
            "kind",
            fmt.fixed_string_type(fmt.KIND_LENGTH),
            256,
            b"",
            np.array(
                [fmt.encode_fixed(e.kind, fmt.KIND_LENGTH - 1) for e in events], fmt.KIND_DTYPE
            ),
        ),
        (
            "message",
            fmt.fixed_string_type(fmt.MESSAGE_LENGTH),
            64,
            b"",
            np.array(
                [fmt.encode_fixed(e.message, fmt.MESSAGE_LENGTH - 1) for e in events],
                fmt.MESSAGE_DTYPE,
            ),
        ),
    )
    for name, dtype, chunk, fill, values in columns:
        ds = fmt.growable_dataset(group, name, dtype, chunk, fill)
        if values.size:
            ds.resize((values.size,))
            ds[:] = values
    group = dst.create_group(fmt.GAPS_GROUP)
    for name, numbers in (
        ("first_index", [g.first_index for g in gaps]),
        ("count", [g.count for g in gaps]),
    ):
        ds = fmt.growable_dataset(group, name, np.dtype(np.int64), 256, 0)
        if numbers:
            ds.resize((len(numbers),))
            ds[:] = np.array(numbers, dtype=np.int64)


def _other_objects(src: h5py.File) -> list[tuple[str, h5py.Group | h5py.Dataset]]:
    """The objects of the source not rebuilt (the overview, the result, anything added)."""
    objects: list[tuple[str, h5py.Group | h5py.Dataset]] = []

    def visit(name: str, obj: h5py.Group | h5py.Dataset) -> None:
        if not any(name == top or name.startswith(f"{top}/") for top in _REBUILT):
            objects.append((name, obj))

    with contextlib.suppress(OSError, RuntimeError, KeyError):
        src.visititems(visit)  # on damage: what was listed before it is copied
    return objects


def _copy_other(
    recording: Recording,
    name: str,
    obj: h5py.Group | h5py.Dataset,
    dst: h5py.File,
    n: int,
    left_out: dict[str, int],
) -> None:
    if isinstance(obj, h5py.Group):
        group = dst.require_group(name)
        _copy_attributes(obj, group)
        return
    if obj.chunks is None:
        out = dst.create_dataset(name, data=obj[()], dtype=obj.dtype)
        _copy_attributes(obj, out)
        return
    rows = _rows_to_copy(recording, name, obj, n)
    readable = recording.readable_rows(obj)
    if readable > rows:
        left_out[f"/{name}"] = readable - rows
    out = dst.create_dataset(
        name,
        shape=(rows, *obj.shape[1:]),
        maxshape=obj.maxshape,
        chunks=obj.chunks,
        # The stored type itself: a table's strings stay NUL-terminated UTF-8.
        dtype=h5py.Datatype(obj.id.get_type()),
        fillvalue=obj.fillvalue,
        fletcher32=True,
    )
    for at in range(0, rows, _ROWS_PER_COPY):
        stop = min(rows, at + _ROWS_PER_COPY)
        out[at:stop] = obj[at:stop]
    _copy_attributes(obj, out)


def _rows_to_copy(recording: Recording, name: str, ds: h5py.Dataset, n: int) -> int:
    readable = recording.readable_rows(ds)
    if name.startswith(f"{fmt.OVERVIEW_GROUP}/"):
        # Whole bins of the samples kept (the reader bins the rest from the raw samples); a
        # closed file's last bin is partial and final, and kept.
        spb = max(1, int(ds.parent.attrs.get("samples_per_bin", 1)))
        bins = -(-n // spb) if recording.complete else n // spb
        return min(readable, bins)
    return readable


def _append_event(dst: h5py.File, sample_index: int, message: str) -> int:
    group = dst.get(fmt.EVENTS_GROUP)
    if not isinstance(group, h5py.Group) or not all(
        k in group for k in ("sample_index", "kind", "message")
    ):
        raise RecordingFormatError(f"the copy has no /{fmt.EVENTS_GROUP} table to note it in")
    n = int(group["sample_index"].shape[0])
    for key, value in (
        ("sample_index", np.array([sample_index], dtype=np.int64)),
        ("kind", np.array([fmt.encode_fixed("recovered", fmt.KIND_LENGTH - 1)], fmt.KIND_DTYPE)),
        (
            "message",
            np.array([fmt.encode_fixed(message, fmt.MESSAGE_LENGTH - 1)], fmt.MESSAGE_DTYPE),
        ),
    ):
        group[key].resize((n + 1,))
        group[key][n : n + 1] = value
    return n + 1
