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

from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import h5py
import numpy as np

from recordings import format as fmt
from recordings.damaged import read_head, read_superblock, writers_of
from recordings.errors import DamagedRecordingError, RecordingFormatError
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


def write_recovered_copy(recording: Recording, target: Path) -> Recovered:
    """Write ``recording`` as a closed, complete recording at ``target`` (created or replaced:
    the caller chooses a path that may be written, e.g. through ``rig.output_files``)."""
    n = recording.n_samples
    rate = recording.sample_rate_hz
    src = recording.hdf5_file
    left_out: dict[str, int] = {}
    sim_rows: dict[str, int] = {}
    with h5py.File(target, "w", libver=fmt.HDF5_LIBVER) as dst:
        for key, value in src.attrs.items():
            dst.attrs[key] = value
        dst.attrs["recovered_from"] = str(recording.path)
        dst.attrs["recovered_utc"] = (
            datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")
        )
        objects: list[tuple[str, h5py.Group | h5py.Dataset]] = []
        src.visititems(lambda name, obj: objects.append((name, obj)))
        for name, obj in objects:
            if isinstance(obj, h5py.Group):
                group = dst.require_group(name)
                for key, value in obj.attrs.items():
                    group.attrs[key] = value
                continue
            rows = _rows_to_copy(recording, name, obj, n)
            if obj.chunks is not None:
                readable = recording.readable_rows(obj)
                if readable > rows:
                    left_out[f"/{name}"] = readable - rows
                if name.startswith(f"{fmt.SIM_GROUP}/"):
                    sim_rows[name.split("/", 1)[1]] = rows
            _copy_dataset(recording, obj, dst, name, rows)
        dst[fmt.COMPLETE_DATASET][()] = np.uint8(1)
        events = _append_event(
            dst,
            n,
            f"recovered from {recording.path.name}, which its writer had not closed (killed, "
            f"or its PC lost power): {n} samples a channel ({n / rate:.3f} s) kept, up to its "
            "last flush",
        )
        gaps = int(dst[f"{fmt.GAPS_GROUP}/first_index"].shape[0]) if fmt.GAPS_GROUP in dst else 0
    return Recovered(n, n / rate, events, gaps, sim_rows, left_out)


def _rows_to_copy(recording: Recording, name: str, ds: h5py.Dataset, n: int) -> int:
    if ds.chunks is None:
        return 0
    readable = recording.readable_rows(ds)
    if name.startswith((f"{fmt.CHANNELS_GROUP}/", f"{fmt.SIM_GROUP}/")):
        return min(readable, n)
    if name.startswith(f"{fmt.OVERVIEW_GROUP}/"):
        # Whole bins of the samples kept: the reader bins the rest from the raw samples.
        spb = int(ds.parent.attrs.get("samples_per_bin", 1))
        return min(readable, n // max(1, spb))
    if name.startswith((f"{fmt.EVENTS_GROUP}/", f"{fmt.GAPS_GROUP}/")):
        # A table's columns are written row by row together: keep the rows every column has.
        siblings = [d for d in ds.parent.values() if isinstance(d, h5py.Dataset)]
        return min(recording.readable_rows(d) for d in siblings)
    return readable


def _copy_dataset(
    recording: Recording, ds: h5py.Dataset, dst: h5py.File, name: str, rows: int
) -> None:
    if ds.chunks is None:
        out = dst.create_dataset(name, data=ds[()], dtype=ds.dtype)
    else:
        out = dst.create_dataset(
            name,
            shape=(rows, *ds.shape[1:]),
            maxshape=ds.maxshape,
            chunks=ds.chunks,
            # The stored type itself: a table's strings stay NUL-terminated UTF-8.
            dtype=h5py.Datatype(ds.id.get_type()),
            fillvalue=ds.fillvalue,
            fletcher32=True,
        )
        for at in range(0, rows, _ROWS_PER_COPY):
            stop = min(rows, at + _ROWS_PER_COPY)
            try:
                out[at:stop] = ds[at:stop]
            except (OSError, RuntimeError) as error:
                raise DamagedRecordingError(
                    f"{recording.path} is damaged: /{name} rows {at}–{stop - 1} cannot be read "
                    f"({str(error).splitlines()[0]}); `hwm info --verify` lists every damaged "
                    "chunk"
                ) from None
    for key, value in ds.attrs.items():
        out.attrs[key] = value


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
