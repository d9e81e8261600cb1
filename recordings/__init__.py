"""Recordings: the HDF5 writer, the lazy reader, replay as a block source, TDMS import, export.

The file layout is described in ``docs/recording-format.md`` (format version ``FORMAT_VERSION``).

``import recordings`` does not import ``daq``: any daq module runs daq/__init__, which loads the
simulated card and numba (most of a second in a fresh process), and reading a file needs none of
it. ``ReplaySource`` (a daq block source) is therefore imported on first use.
"""

from typing import TYPE_CHECKING

from recordings.base import UNITS, RecordingBase, Units, Window
from recordings.errors import (
    DamagedRecordingError,
    NotARecordingError,
    NotHdf5Error,
    RecorderError,
    RecordingFormatError,
    TdmsChannelError,
    TruncatedRecordingError,
    UnsupportedVersionError,
)
from recordings.export import export_csv
from recordings.format import FORMAT_NAME, FORMAT_VERSION
from recordings.metadata import CalibrationInfo, ChannelInfo, Event, Gap, RecordingMetadata
from recordings.opening import is_tdms, open_recording
from recordings.overview import Overview
from recordings.reader import Recording
from recordings.tdms import TdmsRecording, import_tdms, open_tdms
from recordings.writer import RecordingWriter

if TYPE_CHECKING:
    from recordings.replay import ReplaySource


def __getattr__(name: str) -> object:
    if name == "ReplaySource":
        from recordings.replay import ReplaySource

        return ReplaySource
    raise AttributeError(f"module 'recordings' has no attribute {name!r}")


__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "UNITS",
    "CalibrationInfo",
    "ChannelInfo",
    "DamagedRecordingError",
    "Event",
    "Gap",
    "NotARecordingError",
    "NotHdf5Error",
    "Overview",
    "RecorderError",
    "Recording",
    "RecordingBase",
    "RecordingFormatError",
    "RecordingMetadata",
    "RecordingWriter",
    "ReplaySource",
    "TdmsChannelError",
    "TdmsRecording",
    "TruncatedRecordingError",
    "Units",
    "UnsupportedVersionError",
    "Window",
    "export_csv",
    "import_tdms",
    "is_tdms",
    "open_recording",
    "open_tdms",
]
