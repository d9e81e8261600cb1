"""Open any file the rig can read (an HDF5 recording or a TDMS file), choosing by its signature."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from recordings.base import RecordingBase
from recordings.damaged import HDF5_SIGNATURE, TDMS_SIGNATURE
from recordings.errors import NotHdf5Error, RecordingFormatError
from recordings.reader import Recording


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
    sample_rate_hz: float | None = None,
) -> RecordingBase:
    """A Recording for HDF5, a TdmsRecording for TDMS; the channel map and ``sample_rate_hz``
    (for a TDMS file without ``wf_increment``) apply to TDMS only.

    ``salvage`` opens a truncated file at its intact samples (see ``Recording.open``,
    ``open_tdms``). A file named ``.tdms`` that is neither TDMS nor HDF5 is "not a TDMS file".
    """
    if is_tdms(path):
        # Imported here: npTDMS (and the asyncio it loads) is for LabVIEW files only.
        from recordings.tdms import open_tdms

        return open_tdms(path, channel_map, sample_rate_hz, salvage=salvage)
    p = Path(path)
    if p.suffix.lower() == ".tdms" and p.is_file():
        # Named as TDMS but without its lead-in: say what it is not by the name it was given.
        with p.open("rb") as stream:
            head = stream.read(8)
        if not head:
            raise NotHdf5Error(f"{p} is empty (0 bytes), not a TDMS file")
        if not head.startswith(HDF5_SIGNATURE):
            raise RecordingFormatError(
                f"{p} is not a TDMS file (it starts with {head!r}, not the TDMS lead-in "
                f"{TDMS_SIGNATURE!r})"
            )
    if channel_map:
        raise ValueError(f"{path} is not a TDMS file; a channel map applies to TDMS files only")
    if sample_rate_hz is not None:
        raise ValueError(f"{path} is not a TDMS file; an HDF5 recording stores its own sample rate")
    return Recording.open(path, salvage=salvage)
