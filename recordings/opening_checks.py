"""The checks a recording passes as it is opened (``recordings.reader.Recording``): the datasets
beside the channels of their shape and type, the channels of one length, the tables' rows
pointing into the recording, and each channel's attributes read through their checks. A file
that fails one is damaged: refused with what is wrong, or with salvage the part set aside (or
the field read as its default) with a notice, the channels still read."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import h5py

from recordings import format as fmt
from recordings import layout
from recordings.damaged import BINS, CHANNEL, COUNTS, FLAG, TEXT, Expected, dataset_problem
from recordings.errors import DamagedRecordingError
from recordings.metadata import CalibrationInfo, ChannelInfo

if TYPE_CHECKING:
    from recordings.reader import Recording


def check_layout(rec: Recording, salvage: bool) -> None:
    """The datasets beside the channels (model traces, events, gaps, overview, the complete
    flag) must be of their shape and type; one that is not makes the file damaged: refused,
    or with salvage set aside with a notice (the channels still read)."""
    f = rec._file
    expected: list[tuple[str, Expected]] = [(fmt.COMPLETE_DATASET, FLAG)]
    expected += [(f"{fmt.SIM_GROUP}/{n}", layout.READINGS) for n in rec._sim_ds]
    expected += [
        (f"{fmt.EVENTS_GROUP}/sample_index", COUNTS),
        (f"{fmt.EVENTS_GROUP}/kind", TEXT),
        (f"{fmt.EVENTS_GROUP}/message", TEXT),
        (f"{fmt.GAPS_GROUP}/first_index", COUNTS),
        (f"{fmt.GAPS_GROUP}/count", COUNTS),
    ]
    for group, stored, columns in fmt.RESULT_TABLES:
        if group in f:
            expected += [(stored, FLAG)]
            expected += [
                (f"{group}/{name}", COUNTS if dtype.kind == "i" else CHANNEL)
                for name, _, dtype in columns
            ]
    for level in range(fmt.OVERVIEW_LEVELS):
        base = f"{fmt.OVERVIEW_GROUP}/{fmt.overview_level_name(level)}"
        if base in f:
            expected += [(f"{base}/{n}", BINS) for n in rec.channel_names]
    for where, shape in expected:
        try:
            obj = f.get(where)
        except (KeyError, OSError, RuntimeError, TypeError, ValueError) as error:
            obj, problem = None, f"cannot be read ({error})"
        else:
            if obj is None:
                # Missing tables read as empty and a missing overview is computed, but a
                # missing level dataset, run-up column or flag is damage.
                damage = where.startswith((fmt.OVERVIEW_GROUP, fmt.RESULT_GROUP))
                if not damage and where != fmt.COMPLETE_DATASET:
                    continue
                problem = "is missing"
            else:
                problem = dataset_problem(obj, shape) or ""
        if not problem:
            continue
        if not salvage:
            raise DamagedRecordingError(
                f"{rec.path} is damaged: /{where} {problem}; its channels can be read with "
                "salvage (--salvage)"
            )
        rec._set_aside.add(where.split("/")[0] if "/" in where else where)
        rec._set_aside.add(where)
        rec.notices.append(f"/{where} {problem}: set aside")
    for name in list(rec._sim_ds):
        if f"{fmt.SIM_GROUP}/{name}" in rec._set_aside:
            del rec._sim_ds[name]
    rec.sim_trace_names = tuple(n for n in rec.sim_trace_names if n in rec._sim_ds)


def check_lengths(rec: Recording, salvage: bool) -> None:
    """Channels are sampled together: a closed file whose channels differ in length is
    damaged, and is read (at the common length) only with salvage."""
    lengths = {
        c.name: int(ds.shape[0]) for c, ds in zip(rec.channels, rec._channel_ds, strict=True)
    }
    if len(set(lengths.values())) <= 1:
        return
    common = min(lengths.values())
    listed = ", ".join(f"{name} {n} samples" for name, n in lengths.items())
    seconds = common / rec.sample_rate_hz
    if not rec.complete:
        # A writer running (or killed) extends one channel after the other.
        rec.notices.append(
            f"its channels differ in length ({listed}), as in a file not closed: read at "
            f"the {common} samples ({seconds:.3f} s) every channel has"
        )
        return
    if not salvage:
        raise DamagedRecordingError(
            f"{rec.path} is damaged: it was closed as complete but its channels differ in "
            f"length ({listed}); the {common} samples ({seconds:.3f} s) every channel has "
            "can be read with salvage (--salvage)"
        )
    rec.notices.append(
        f"its channels differ in length ({listed}): read at the {common} samples "
        f"({seconds:.3f} s) every channel has; the rest of the longer channels is left out"
    )


def check_tables(rec: Recording, salvage: bool) -> None:
    """The rows of the events and gaps tables point at samples of the recording, gaps do not
    overlap, and a closed file's model traces are no longer than its channels: checked once
    here, so a replay or an export never meets an event 4.6e14 s into a 4 s file. A table
    that breaks them is refused, or with salvage set aside with a notice."""
    n = rec.n_samples
    # A file not closed may have events and gaps a little ahead of its flushed samples; a
    # cut one's rows may point past its intact samples, up to the samples it was written with.
    ahead = 0 if rec.complete else int(60 * rec.sample_rate_hz)
    written = max(int(ds.shape[0]) for ds in rec._channel_ds) if rec._cut else n
    span = layout.SamplesSpan(max(n, written) + ahead)
    # A closed file's last event may be stamped a block after its last stored sample (the
    # writer kept it so before format 1.3): up to a second past the end is the run's end.
    events_span = layout.SamplesSpan(span.n_samples + max(0, int(rec.sample_rate_hz) - ahead))
    tables: list[tuple[str, Callable[[], None]]] = []
    events = rec._table_length(fmt.EVENTS_GROUP, ("sample_index",))
    if events:
        event_rows = rec._readable(events[0])
        tables.append(
            (
                fmt.EVENTS_GROUP,
                lambda: layout.event_rows(rec._read_rows(events[0], 0, event_rows), events_span),
            )
        )
    gaps = rec._table_length(fmt.GAPS_GROUP, ("first_index", "count"))
    if len(gaps) == 2:
        gap_rows = min(rec._readable(d) for d in gaps)
        tables.append(
            (
                fmt.GAPS_GROUP,
                lambda: layout.gap_rows(
                    rec._read_rows(gaps[0], 0, gap_rows),
                    rec._read_rows(gaps[1], 0, gap_rows),
                    span,
                ),
            )
        )
    for group, check in tables:
        try:
            check()
        except layout.LayoutProblem as problem:
            if not salvage:
                raise DamagedRecordingError(
                    f"{rec.path} is damaged: {problem}; its channels can be read with "
                    "salvage (--salvage)"
                ) from None
            rec._set_aside.add(group)
            rec.notices.append(f"{problem}: /{group} set aside")
    if not rec.complete or rec._cut:
        return
    longer = layout.longer_traces([(name, int(ds.shape[0])) for name, ds in rec._sim_ds.items()], n)
    if longer:
        listed = ", ".join(f"{name} {rows}" for name, rows in longer)
        if not salvage:
            raise DamagedRecordingError(
                f"{rec.path} is damaged: its model traces are longer than its {n} samples "
                f"a channel ({listed}); read at the channels' length with salvage (--salvage)"
            )
        rec.notices.append(
            f"its model traces are longer than its {n} samples a channel ({listed}): read "
            "at the channels' length"
        )


def channel_info(rec: Recording, name: str, ds: h5py.Dataset, salvage: bool) -> ChannelInfo:
    """A channel's attributes, each through its layout check (``Recording._field``)."""
    a = ds.attrs
    where = f"/{fmt.CHANNELS_GROUP}/{name} attribute"

    def number(key: str, default: float, nan_allowed: bool = False) -> float:
        return rec._field(
            lambda: layout.finite_number(
                a.get(key, default), f"{where} {key}", nan_allowed=nan_allowed
            ),
            default,
            salvage,
        )

    def words(key: str, default: str) -> str:
        return rec._field(
            lambda: layout.text(a.get(key, default), f"{where} {key}"), default, salvage
        )

    return ChannelInfo(
        name=name,
        physical_channel=words("physical_channel", ""),
        units=words("units", "V"),
        range_v=number("range_v", math.nan, nan_allowed=True),
        calibration=CalibrationInfo(
            scale=number("calibration_scale", 1.0),
            offset=number("calibration_offset", 0.0),
            units=words("calibration_units", "V"),
            date=words("calibration_date", ""),
            method=words("calibration_method", ""),
            sensor_model=words("sensor_model", ""),
            serial=words("sensor_serial", ""),
        ),
    )
