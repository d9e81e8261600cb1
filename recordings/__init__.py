"""Recordings: the HDF5 writer, the lazy reader, replay as a block source, TDMS import, export.

The file layout is described in ``docs/recording-format.md`` (format version ``FORMAT_VERSION``).

``import recordings`` does not import ``daq``: any daq module runs daq/__init__, which loads the
simulated card and numba (most of a second in a fresh process), and reading a file needs none of
it. ``ReplaySource`` (a daq block source) is therefore imported on first use.
"""

import importlib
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
from recordings.writer import RecordingWriter

if TYPE_CHECKING:
    from recordings.replay import ReplaySource
    from recordings.tdms import TdmsRecording, import_tdms, open_tdms


# Loaded on first use: the replay source is a daq block source, and the TDMS reader loads
# npTDMS (and asyncio with it); reading an HDF5 recording needs neither.
_ON_FIRST_USE = {
    "ReplaySource": "recordings.replay",
    "TdmsRecording": "recordings.tdms",
    "import_tdms": "recordings.tdms",
    "open_tdms": "recordings.tdms",
}


def __getattr__(name: str) -> object:
    module = _ON_FIRST_USE.get(name)
    if module is None:
        raise AttributeError(f"module 'recordings' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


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
