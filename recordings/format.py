"""The on-disk layout of a recording, in one place: names, versions, sizes.

``docs/recording-format.md`` describes the same layout for people; keep the two in step.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import h5py
import numpy as np
import numpy.typing as npt

from recordings.errors import NotARecordingError, UnsupportedVersionError
from recordings.metadata import ChannelInfo, RecordingMetadata

FORMAT_NAME = "hwm-rig recording"
# major.minor: a reader accepts any minor of its major (minor versions only add things) and refuses
# a newer major, which may change the meaning of what is already there.
# 1.1 added /result/run_up; 1.2 the model angle wrapped (model_angle_rad); 1.3 the run's steady
# holds (/result/holds) and the model's angle in float64
FORMAT_VERSION = "1.3"
FORMAT_MAJOR = 1


def check_version(path: Path, version: str) -> str:
    """``version`` when a reader of ``FORMAT_MAJOR`` reads it (any minor of its major, or an
    older major); raises NotARecordingError or UnsupportedVersionError."""
    try:
        major = int(version.split(".")[0])
    except ValueError:
        raise NotARecordingError(f"{path} has an unreadable format_version {version!r}") from None
    if major > FORMAT_MAJOR:
        raise UnsupportedVersionError(
            f"{path} is recording format {version}, newer than this hwm-rig reads "
            f"({FORMAT_MAJOR}.x); install a newer hwm-rig to open it"
        )
    return version


# The HDF5 file-format versions a recording is written with: both bounds at 1.10, the oldest that
# has SWMR, so HDF5 1.10 readers (MATLAB R2021b and later, h5dump/HDFView 1.10) open every object.
HDF5_LIBVER = ("v110", "v110")

# Root attributes without which a file is not a readable recording (the others have defaults).
REQUIRED_ROOT_ATTRIBUTES = (
    "format",
    "format_version",
    "start_time_utc",
    "sample_rate_hz",
    "first_sample_index",
    "channel_names",
)

CHANNELS_GROUP = "channels"
SIM_GROUP = "sim"
OVERVIEW_GROUP = "overview"
EVENTS_GROUP = "events"
GAPS_GROUP = "gaps"
CONFIG_DATASET = "config"
COMPLETE_DATASET = "complete"
# The session's result kept in the file (written as the recording is closed).
RESULT_GROUP = "result"
RUN_UP_GROUP = "result/run_up"
# 0 until the run-up curve is written (a run killed first, a file whose writer was given none).
RUN_UP_STORED_DATASET = "result/run_up_stored"
# The run-up curve, one row per speed bin: column, unit, numpy type (docs/recording-format.md).
RUN_UP_COLUMNS: tuple[tuple[str, str, np.dtype], ...] = (
    ("speed_rpm", "rpm", np.dtype(np.float64)),
    ("revolutions", "1", np.dtype(np.int64)),
    ("amplitude_x_measured_mm", "mm", np.dtype(np.float64)),
    ("amplitude_x_model_mm", "mm", np.dtype(np.float64)),
    ("amplitude_y_measured_mm", "mm", np.dtype(np.float64)),
    ("amplitude_y_model_mm", "mm", np.dtype(np.float64)),
    ("energy_per_rev_measured_j", "J", np.dtype(np.float64)),
    ("energy_per_rev_model_j", "J", np.dtype(np.float64)),
)

# The drift test's figures per steady hold it watched (rig/session/drift.py), one row per hold,
# written at the close like the run-up curve: the hold's columns, then per drift figure
# ``<figure>.<field>`` (a catalog reads a hold's figures from its row).
DRIFT_GROUP = "result/drift"
DRIFT_STORED_DATASET = "result/drift_stored"
DRIFT_HOLD_COLUMNS: tuple[tuple[str, str, np.dtype], ...] = (
    ("speed_rpm", "rpm", np.dtype(np.float64)),
    ("start_s", "s", np.dtype(np.float64)),
    ("end_s", "s", np.dtype(np.float64)),
    ("revolutions", "1", np.dtype(np.int64)),
)
# Per figure: its residual's mean and scatter over the hold (%), the revolutions it was taken
# over, and the test's decision: the change (%) and from when (s), NaN when it did not decide.
DRIFT_FIGURE_FIELDS: tuple[tuple[str, str, np.dtype], ...] = (
    ("mean_pct", "%", np.dtype(np.float64)),
    ("scatter_pct", "%", np.dtype(np.float64)),
    ("revolutions", "1", np.dtype(np.int64)),
    ("shift_pct", "%", np.dtype(np.float64)),
    ("since_s", "s", np.dtype(np.float64)),
)


def drift_columns(figures: Sequence[str]) -> tuple[tuple[str, str, np.dtype], ...]:
    """The drift table's columns for these figures (``rig.kinds.drift_figure_names``)."""
    return DRIFT_HOLD_COLUMNS + tuple(
        (f"{figure}.{name}", units, dtype)
        for figure in figures
        for name, units, dtype in DRIFT_FIGURE_FIELDS
    )


# The run's steady holds, one row a hold, as its table quotes them (docs/recording-format.md):
# the figures draw these holds. 0 in the flag until they are written, as the run-up's.
HOLDS_GROUP = "result/holds"
HOLDS_STORED_DATASET = "result/holds_stored"
HOLD_COLUMNS: tuple[tuple[str, str, np.dtype], ...] = (
    ("speed_rpm", "rpm", np.dtype(np.float64)),
    ("start_time_s", "s", np.dtype(np.float64)),
    ("end_time_s", "s", np.dtype(np.float64)),
    ("revolutions", "1", np.dtype(np.int64)),
)

# The run's result tables: (group, its "stored" flag, its columns), each written at the close.
RESULT_TABLES: tuple[tuple[str, str, tuple[tuple[str, str, np.dtype], ...]], ...] = (
    (RUN_UP_GROUP, RUN_UP_STORED_DATASET, RUN_UP_COLUMNS),
    (HOLDS_GROUP, HOLDS_STORED_DATASET, HOLD_COLUMNS),
)

# The stored reading: float32 keeps a 16-bit ADC's codes distinct with room to spare (its
# resolution at ±10 V is ~1 µV against an LSB of 305 µV) at half the size of float64.
SAMPLE_DTYPE = np.dtype(np.float32)
# The model traces kept in float64 (1.3; float32 before, still read): the model's drum angle,
# from which a replay cuts the revolutions as the live run cut them. Float32 rounds an angle by
# up to 2.4e-7 rad near 2π, so a played-back revolution could start a sample away from the live
# one; float64 keeps the live run's angle exactly, at 8 bytes a sample for this one trace.
SIM_FLOAT64_TRACES = frozenset({"model_angle_rad"})


def sim_dtype(name: str) -> np.dtype:
    """The stored type of the ``/sim`` trace ``name``."""
    return np.dtype(np.float64) if name in SIM_FLOAT64_TRACES else SAMPLE_DTYPE


# Lost samples are never written; a resized, unwritten region reads as this fill value.
FILL_VALUE = np.float32(np.nan)

# The overview: level k holds one (min, max) pair per OVERVIEW_BASE × OVERVIEW_RATIO**k samples.
# Eight levels at ratio 8 span 64 samples to 134 M samples a bin, so the whole of a day-long file at
# 142 kS/s still fits in a few hundred points at the coarsest level.
OVERVIEW_BASE = 64
OVERVIEW_RATIO = 8
OVERVIEW_LEVELS = 8

KIND_LENGTH = 32
# Room for a calibration summary of every channel (~300 bytes for the rig's seven): a message is
# evidence, so it should fit whole; a longer one is cut and says so with a trailing "…".
MESSAGE_LENGTH = 1024
CUT_MARK = "…"
# In memory the tables' strings are numpy bytes tagged UTF-8 (h5py converts only UTF-8 to UTF-8).
KIND_DTYPE = h5py.string_dtype("utf-8", KIND_LENGTH)
MESSAGE_DTYPE = h5py.string_dtype("utf-8", MESSAGE_LENGTH)


def fixed_string_type(length: int) -> h5py.Datatype:
    """The tables' on-disk string: ``length`` bytes of UTF-8, NUL-terminated (holds length − 1).

    NUL-terminated rather than h5py's NUL-padded default: h5dump and HDFView print a padded
    string with every pad byte (a thousand ``\000`` per message), a terminated one as its text.
    Fixed-length because SWMR cannot append variable-length data safely.
    """
    tid = h5py.h5t.C_S1.copy()
    tid.set_size(length)
    tid.set_strpad(h5py.h5t.STR_NULLTERM)
    tid.set_cset(h5py.h5t.CSET_UTF8)
    return h5py.Datatype(tid)


def samples_per_bin(level: int) -> int:
    return OVERVIEW_BASE * OVERVIEW_RATIO**level


def overview_level_name(level: int) -> str:
    return f"level{level}"


def chunk_samples(sample_rate_hz: float) -> int:
    """Up to half a second of one channel per chunk: the largest power of two not over it,
    between 1 Ki and 64 Ki (4 Ki at 10 kS/s, 64 Ki at 142 857 S/s).

    Big enough that the per-chunk index stays small for an hour-long file, small enough that a
    reader of a short window does not pull megabytes it does not need, and no longer than the
    writer's flushes are apart: it flushes whole chunks (recordings/writer.py), so a chunk
    completes well within its flush interval.
    """
    target = max(1.0, sample_rate_hz * 0.5)
    size = 1 << int(np.floor(np.log2(target)))
    return int(min(65536, max(1024, size)))


def growable_dataset(
    group: h5py.Group,
    name: str,
    dtype: np.dtype | h5py.Datatype,
    chunk: int,
    fill: object,
    **access: float,
) -> h5py.Dataset:
    """A one-dimensional dataset of ``dtype`` in ``group``, empty and growable without limit in
    chunks of ``chunk`` rows, as the writer lays out every column it appends to (and a recovered
    copy the same); ``access``: h5py's chunk-cache options for this handle (``rdcc_*``), which
    the file does not keep.

    Fletcher-32 on every chunk: a bit flipped on the disk or in a copy is a read error (HDF5
    checks it on every read; `hwm info --verify` reads every chunk), never a wrong number. Every
    HDF5 reader (MATLAB, h5dump, HDFView) applies it without being asked.
    """
    return group.create_dataset(
        name,
        shape=(0,),
        maxshape=(None,),
        chunks=(chunk,),
        dtype=dtype,
        fillvalue=fill,
        fletcher32=True,
        **access,
    )


def write_root_attributes(
    attrs: h5py.AttributeManager,
    metadata: RecordingMetadata,
    *,
    format_version: str,
    start_time_utc: str,
    sample_rate_hz: float,
    first_sample_index: int,
    channel_names: Sequence[str],
    sim_trace_names: Sequence[str],
) -> None:
    """The recording's root attributes: the format, the run's time base, its metadata, the
    names of its channels and model traces, and every test property as ``test.<key>``."""
    attrs["format"] = FORMAT_NAME
    attrs["format_version"] = format_version
    attrs["start_time_utc"] = start_time_utc
    attrs["sample_rate_hz"] = float(sample_rate_hz)
    attrs["first_sample_index"] = int(first_sample_index)
    attrs["source"] = metadata.source
    # 0/1, not numpy's bool (an HDF5 enum that MATLAB reads as a cell of 'TRUE'/'FALSE').
    attrs["simulated"] = np.uint8(metadata.simulated)
    attrs["software_version"] = metadata.software_version
    attrs["operator"] = metadata.operator
    attrs["notes"] = metadata.notes
    attrs["channel_names"] = json.dumps(list(channel_names))
    attrs["sim_trace_names"] = json.dumps(list(sim_trace_names))
    for key, value in metadata.test_properties.items():
        attrs[f"test.{key}"] = value if isinstance(value, str) else float(value)


def write_channel_attributes(attrs: h5py.AttributeManager, info: ChannelInfo) -> None:
    """A channel's attributes: its units, its input, and the calibration and sensor in force."""
    cal = info.calibration
    attrs["units"] = info.units
    attrs["physical_channel"] = info.physical_channel
    attrs["range_v"] = float(info.range_v)
    attrs["calibration_scale"] = float(cal.scale)
    attrs["calibration_offset"] = float(cal.offset)
    attrs["calibration_units"] = cal.units
    attrs["calibration_date"] = cal.date
    attrs["calibration_method"] = cal.method
    attrs["sensor_model"] = cal.sensor_model
    attrs["sensor_serial"] = cal.serial


def encode_fixed(text: str, length: int) -> bytes:
    """UTF-8 bytes of at most ``length`` (a fixed-length HDF5 string); a longer text is cut at a
    character boundary and ends in ``CUT_MARK``, so a reader knows it was cut."""
    data = text.encode("utf-8")
    if len(data) <= length:
        return data
    mark = CUT_MARK.encode("utf-8")
    kept = data[: length - len(mark)].decode("utf-8", errors="ignore").encode("utf-8")
    return kept + mark


def decode_fixed(value: bytes | str) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace").rstrip("\x00")
    return value


def table_arrays(
    columns: Mapping[str, npt.ArrayLike],
    layout: tuple[tuple[str, str, np.dtype], ...],
    what: str,
) -> dict[str, npt.NDArray[np.generic]]:
    """A result table's columns as the file keeps them (``layout``: name, units, dtype each),
    checked: exactly the layout's names, 1-D, of one length (ValueError naming ``what``)."""
    wanted = [name for name, _, _ in layout]
    if sorted(columns) != sorted(wanted):
        raise ValueError(f"{what} columns must be {wanted}, got {sorted(columns)}")
    arrays = {name: np.asarray(columns[name], dtype=dtype) for name, _, dtype in layout}
    lengths = {a.shape for a in arrays.values()}
    if len(lengths) != 1 or len(next(iter(lengths))) != 1:
        raise ValueError(f"{what} columns must be 1-D of one length, got {sorted(lengths)}")
    return arrays
