"""Every revolution of a run held as columns of numbers (``RevolutionLog``), handed out as
``RevolutionFigures``; one field of every revolution as an array (``revolution_column``), and the
columns the holds and the run-up are found by (``RevolutionColumns``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import overload

import numpy as np
import numpy.typing as npt

from rig.analysis.revolution import ForceChannel, ForceFigures, RevolutionFigures

FloatArray = npt.NDArray[np.float64]


def revolution_column(revolutions: Sequence[RevolutionFigures], name: str) -> FloatArray:
    """One field of every revolution (``RevolutionLog.column``'s names), as an array: from a
    ``RevolutionLog`` without making a figures object per revolution."""
    if isinstance(revolutions, RevolutionLog):
        return revolutions.column(name)
    return np.array([getattr(r, name) for r in revolutions], dtype=np.float64)


class RevolutionColumns:
    """The numbers of a run's revolutions that holds and stretches are found by, as arrays
    (taken from a ``RevolutionLog`` without making a figures object per revolution)."""

    def __init__(self, revolutions: Sequence[RevolutionFigures]) -> None:
        def get(name: str) -> FloatArray:
            return revolution_column(revolutions, name)

        self.get = get
        self.speed = get("speed_rpm")
        self.start_index = get("start_index")
        self.end_index = get("end_index")
        self.start_time = get("end_time_s") - get("duration_s")
        self.end_time = get("end_time_s")


# A revolution's figures, in ``RevolutionFigures``' order: every field but its number, its
# sample indices and its load cells' figures (which follow, ``FORCE_FIELDS`` a cell).
_REVOLUTION_FIELDS = tuple(
    f.name
    for f in dataclasses.fields(RevolutionFigures)
    if f.name not in ("number", "start_index", "end_index", "forces")
)
# The figures a summary averages: not a revolution's times (the summary spans its window) nor
# the amplitudes' and the energy's errors (computed again from the averages: ``summary``).
SUMMARY_FIELDS = tuple(
    name
    for name in _REVOLUTION_FIELDS
    if name not in ("end_time_s", "duration_s", "error_x_pct", "error_y_pct", "energy_error_pct")
)
FORCE_FIELDS = (
    "amplitude_measured_n",
    "amplitude_model_n",
    "error_pct",
    "mean_measured_n",
    "mean_model_n",
)
_LOG_CHUNK = 1024
ANGLE_FIELDS = (
    "phase_lag_x_measured_deg",
    "phase_lag_x_model_deg",
    "phase_lag_y_measured_deg",
    "phase_lag_y_model_deg",
    "orbit_phase_deg",
)


def row_of(rev: RevolutionFigures) -> list[float]:
    """A revolution as a row of numbers in ``RevolutionLog``'s layout."""
    row = [float(rev.number), float(rev.start_index), float(rev.end_index)]
    row.extend(getattr(rev, name) for name in _REVOLUTION_FIELDS)
    for f in rev.forces:
        row.extend(getattr(f, name) for name in FORCE_FIELDS)
    return row


COLUMNS = {
    name: i for i, name in enumerate(("number", "start_index", "end_index", *_REVOLUTION_FIELDS))
}
SUMMARY_COLUMNS = [COLUMNS[name] for name in SUMMARY_FIELDS]
ANGLE_COLUMNS = [COLUMNS[name] for name in ANGLE_FIELDS]


class RevolutionLog(Sequence[RevolutionFigures]):
    """Every revolution of a run, kept as rows of numbers (400 bytes a revolution with five
    load cells, not the ~2 kB of the figures' objects: a ten-minute run at full speed stays
    within a few MB) and handed out as ``RevolutionFigures``, exactly as they were added.
    Appended to by one thread; indexing and ``len`` are safe from others."""

    def __init__(self, forces: Sequence[ForceChannel]) -> None:
        self._forces = tuple(forces)
        self.width = 3 + len(_REVOLUTION_FIELDS) + len(FORCE_FIELDS) * len(self._forces)
        self._chunks: list[FloatArray] = []
        self._count = 0

    @property
    def force_names(self) -> list[tuple[str, str]]:
        """(name, kind) of every load cell, in the rows' order."""
        return [(f.name, f.kind) for f in self._forces]

    def append(self, rev: RevolutionFigures) -> None:
        self._add(np.array([row_of(rev)], dtype=np.float64))

    def extend(self, revs: Sequence[RevolutionFigures]) -> None:
        for rev in revs:
            self.append(rev)

    def extend_rows(self, table: FloatArray) -> list[RevolutionFigures]:
        """Add revolutions given as rows of numbers (number, start and end index, then the
        figures in the log's order); returns them as ``RevolutionFigures``."""
        self._add(table)
        return [self._figures(values) for values in table.tolist()]

    def add_rows(self, table: FloatArray) -> None:
        """Add revolutions given as rows of numbers in the log's layout (``rows_since``'s), as
        they are: no figures object made per revolution."""
        if table.ndim != 2 or (table.size and table.shape[1] != self.width):
            raise ValueError(f"rows must be (n, {self.width}), got {table.shape}")
        self._add(table)

    def _add(self, table: FloatArray) -> None:
        count, done = self._count, 0
        while done < table.shape[0]:
            chunk, at = divmod(count + done, _LOG_CHUNK)
            if chunk == len(self._chunks):
                self._chunks.append(np.empty((_LOG_CHUNK, self.width)))
            take = min(table.shape[0] - done, _LOG_CHUNK - at)
            self._chunks[chunk][at : at + take] = table[done : done + take]
            done += take
        self._count = count + done  # after the rows are written: readers see whole rows

    def __len__(self) -> int:
        return self._count

    def column(self, name: str, since: int = 0) -> FloatArray:
        """One field of every revolution from ``since`` on, in order: ``number``,
        ``start_index``, ``end_index`` or one of ``RevolutionFigures``' figures."""
        index = COLUMNS[name]
        count = self._count
        first = since // _LOG_CHUNK
        parts = [chunk[:, index] for chunk in self._chunks[first : -(-count // _LOG_CHUNK)]]
        if not parts:
            return np.empty(0)
        return np.concatenate(parts)[since - first * _LOG_CHUNK : count - first * _LOG_CHUNK]

    def rows_since(self, since: int) -> FloatArray:
        """The revolutions from ``since`` on as rows of numbers (a view when they lie in one
        chunk; do not write to it)."""
        count = self._count
        first, last = since // _LOG_CHUNK, max(since, count - 1) // _LOG_CHUNK
        if since >= count:
            return np.empty((0, self.width))
        if first == last:
            return self._chunks[first][since - first * _LOG_CHUNK : count - first * _LOG_CHUNK]
        head = self._chunks[first][since - first * _LOG_CHUNK :]
        tail = self._chunks[last][: count - last * _LOG_CHUNK]
        return np.concatenate([head, *self._chunks[first + 1 : last], tail])

    def rows(self, indices: npt.NDArray[np.intp]) -> FloatArray:
        """The revolutions at ``indices`` as rows of numbers (a copy)."""
        chunk, at = np.divmod(indices, _LOG_CHUNK)
        if indices.size and chunk[0] == chunk[-1]:
            return self._chunks[int(chunk[0])][at]
        return np.array([self._chunks[c][a] for c, a in zip(chunk, at, strict=True)])

    def _figures(self, values: list[float]) -> RevolutionFigures:
        n = len(_REVOLUTION_FIELDS)
        width = len(FORCE_FIELDS)
        forces = tuple(
            ForceFigures(fc.name, fc.kind, *values[3 + n + k * width : 3 + n + (k + 1) * width])
            for k, fc in enumerate(self._forces)
        )
        return RevolutionFigures(
            number=int(values[0]),
            start_index=int(values[1]),
            end_index=int(values[2]),
            forces=forces,
            **dict(zip(_REVOLUTION_FIELDS, values[3 : 3 + n], strict=True)),
        )

    def _row(self, i: int) -> RevolutionFigures:
        chunk, at = divmod(i, _LOG_CHUNK)
        return self._figures(self._chunks[chunk][at].tolist())

    @overload
    def __getitem__(self, index: int) -> RevolutionFigures: ...

    @overload
    def __getitem__(self, index: slice) -> list[RevolutionFigures]: ...

    def __getitem__(self, index: int | slice) -> RevolutionFigures | list[RevolutionFigures]:
        count = self._count
        if isinstance(index, slice):
            return [self._row(i) for i in range(*index.indices(count))]
        if index < 0:
            index += count
        if not 0 <= index < count:
            raise IndexError("revolution index out of range")
        return self._row(index)
