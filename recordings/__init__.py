"""Recordings: the HDF5 writer, the lazy reader, replay as a block source, TDMS import, export.

The file layout is described in ``docs/recording-format.md`` (format version ``FORMAT_VERSION``).
"""

from recordings.base import UNITS, RecordingBase, Units, Window
from recordings.errors import (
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
from recordings.replay import ReplaySource
from recordings.tdms import TdmsRecording, import_tdms, open_tdms
from recordings.writer import RecordingWriter

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "UNITS",
    "CalibrationInfo",
    "ChannelInfo",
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
