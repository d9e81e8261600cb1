"""Typed errors of the recordings layer: what the session and the CLI can act on."""

from __future__ import annotations


class RecorderError(Exception):
    """The recording cannot take more data: the queue is full, the writer failed or is closed.

    The message says what happened and how far the file is good, so the session can put it in
    the run's log and on the operator's screen as is.
    """


class RecordingFormatError(ValueError):
    """A file cannot be read as a recording; the message names the file and what is wrong."""


class NotHdf5Error(RecordingFormatError):
    """The file is not HDF5 at all (empty, another format, or garbage)."""


class TruncatedRecordingError(RecordingFormatError):
    """The file is HDF5 but shorter than its own superblock says: it was cut off."""


class DamagedRecordingError(RecordingFormatError):
    """The file is an hwm-rig recording whose contents contradict each other or its format
    (channels of different lengths in a closed file, a dataset of the wrong shape or type)."""


class NotARecordingError(RecordingFormatError):
    """The file is valid HDF5 but lacks the attributes or groups of an hwm-rig recording."""


class UnsupportedVersionError(RecordingFormatError):
    """The recording was written by a newer format version than this software reads."""


class TdmsChannelError(RecordingFormatError):
    """A TDMS file lacks a channel the channel map asks for, or its channels do not line up."""
