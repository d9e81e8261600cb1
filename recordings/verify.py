"""Checking a recording's integrity: read every chunk of every dataset and its checksum.

A recording's chunked datasets carry HDF5's Fletcher-32 filter: each chunk is stored with a
checksum that HDF5 checks whenever the chunk is read, so a bit flipped on the disk or in a copy
is a read error, never a wrong number. ``verify`` reads every chunk once and says which ones
fail, as dataset, chunk number and, for a channel or a model trace, the samples and seconds it
covers; datasets written without checksums (an older file) are read and reported as unchecked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import h5py

from recordings import format as fmt
from recordings.reader import Recording


@dataclass(frozen=True, slots=True)
class DamagedChunk:
    dataset: str  # "/channels/lvdt_x"
    chunk: int  # its number along the time axis, from 0
    first_row: int
    stop_row: int
    reason: str

    def describe(self, sample_rate_hz: float | None) -> str:
        where = f"{self.dataset} chunk {self.chunk} (rows {self.first_row}–{self.stop_row - 1}"
        if sample_rate_hz:
            where += (
                f", {self.first_row / sample_rate_hz:.3f}–{self.stop_row / sample_rate_hz:.3f} s"
            )
        return f"{where}): {self.reason}"


@dataclass(frozen=True, slots=True)
class VerifyReport:
    datasets: int = 0
    chunks: int = 0
    checked_chunks: int = 0  # of those, with a checksum
    unchecked: tuple[str, ...] = ()  # chunked datasets without Fletcher-32
    damaged: tuple[DamagedChunk, ...] = field(default_factory=tuple)
    # Datasets whose samples are time-indexed (channels, model traces): their rows are samples.
    sample_rate_hz: float | None = None

    @property
    def intact(self) -> bool:
        return not self.damaged

    def lines(self) -> list[str]:
        if self.damaged:
            head = (
                f"DAMAGED: {len(self.damaged)} of {self.chunks} chunks fail their checksum or "
                "cannot be read"
            )
            return [head, *(d.describe(self._rate_for(d)) for d in self.damaged)]
        out = [
            f"intact: {self.chunks} chunks of {self.datasets} datasets read, "
            f"{self.checked_chunks} with a Fletcher-32 checksum that matches"
        ]
        if self.unchecked:
            out.append(
                f"no checksums in {len(self.unchecked)} datasets (written without them): "
                f"{', '.join(self.unchecked)}; those were only read"
            )
        return out

    def _rate_for(self, chunk: DamagedChunk) -> float | None:
        timed = chunk.dataset.startswith((f"/{fmt.CHANNELS_GROUP}/", f"/{fmt.SIM_GROUP}/"))
        return self.sample_rate_hz if timed else None


def _has_fletcher32(ds: h5py.Dataset) -> bool:
    plist = ds.id.get_create_plist()
    return any(
        plist.get_filter(i)[0] == h5py.h5z.FILTER_FLETCHER32 for i in range(plist.get_nfilters())
    )


def verify(recording: Recording) -> VerifyReport:
    """Read every chunk of every dataset of ``recording`` (only the rows the reader shows for a
    file cut short or not closed); a chunk that fails is reported, the rest still read."""
    file = recording.hdf5_file
    datasets: list[h5py.Dataset] = []

    def collect(_: str, obj: object) -> None:
        if isinstance(obj, h5py.Dataset):
            datasets.append(obj)

    chunks = checked = 0
    unchecked: list[str] = []
    damaged: list[DamagedChunk] = []
    try:
        file.visititems(collect)
    except (OSError, RuntimeError, KeyError, ValueError) as error:
        # The objects listed before the damage are still checked; the damage itself is named.
        damaged.append(DamagedChunk("/", 0, 0, 1, f"the file's object tree {_reason(error)}"))
    for ds in datasets:
        try:
            has_sum = _has_fletcher32(ds) if ds.chunks is not None else False
            rows = recording.readable_rows(ds) if ds.chunks is not None else 0
        except (OSError, RuntimeError, KeyError, ValueError, TypeError) as error:
            damaged.append(DamagedChunk(ds.name or "?", 0, 0, 1, _reason(error)))
            continue
        if ds.chunks is None:
            try:
                ds[()]
            except (OSError, RuntimeError, ValueError) as error:
                damaged.append(DamagedChunk(ds.name, 0, 0, 1, _reason(error)))
            chunks += 1
            continue
        if not has_sum:
            unchecked.append(ds.name)
        step = int(ds.chunks[0])
        for number, first in enumerate(range(0, rows, step)):
            stop = min(rows, first + step)
            chunks += 1
            checked += has_sum
            try:
                ds[first:stop]
            except (OSError, RuntimeError, ValueError) as error:
                damaged.append(DamagedChunk(ds.name, number, first, stop, _reason(error)))
    return VerifyReport(
        datasets=len(datasets),
        chunks=chunks,
        checked_chunks=checked,
        unchecked=tuple(unchecked),
        damaged=tuple(damaged),
        sample_rate_hz=recording.sample_rate_hz,
    )


def _reason(error: BaseException) -> str:
    text = str(error)
    if "fletcher32" in text.lower() or "filter returned failure" in text:
        return "checksum mismatch (the data was changed after it was written)"
    return f"cannot be read ({text.splitlines()[0] if text else type(error).__name__})"
