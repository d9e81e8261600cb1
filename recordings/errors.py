"""Typed errors of the recordings layer: what the session and the CLI can act on."""

from __future__ import annotations

import errno
import re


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


def describe_write_error(error: BaseException) -> str:
    """Say in plain words what a write failure means for the operator.

    HDF5 reports a failed system call inside a long multi-line message; the errno and the
    system's text are picked out of it.
    """
    text = " ".join(str(error).split()) or type(error).__name__
    code = getattr(error, "errno", None)
    found = re.search(r"errno = (\d+), error message = '([^']*)'", text)
    if found:
        code = int(found.group(1))
        text = f"{found.group(2)} (errno {code}) in HDF5: {text.split(' (')[0]}"
    if code == errno.ENOSPC:
        return f"the disk is full: {text}"
    if code == errno.EFBIG:
        return f"the file reached the file system's size limit: {text}"
    if code == errno.EDQUOT:
        return f"the disk quota is exhausted: {text}"
    return f"write error: {text}"
