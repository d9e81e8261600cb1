"""Open any file the rig can read (an HDF5 recording or a TDMS file), choosing by its signature."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from recordings.base import RecordingBase
from recordings.reader import TDMS_SIGNATURE, Recording
from recordings.tdms import open_tdms


def is_tdms(path: str | os.PathLike[str]) -> bool:
    p = Path(path)
    if not p.is_file():
        return False
    with p.open("rb") as stream:
        return stream.read(4) == TDMS_SIGNATURE


def open_recording(
    path: str | os.PathLike[str],
    channel_map: Mapping[str, str] | None = None,
    *,
    salvage: bool = False,
) -> RecordingBase:
    """A Recording for HDF5, a TdmsRecording for TDMS; the channel map applies to TDMS only.

    ``salvage`` opens a truncated HDF5 recording at its intact samples (see ``Recording.open``).
    """
    if is_tdms(path):
        return open_tdms(path, channel_map)
    if channel_map:
        raise ValueError(f"{path} is not a TDMS file; a channel map applies to TDMS files only")
    return Recording.open(path, salvage=salvage)
