"""The free space a recorder keeps on its disk: HDF5 cannot close a file on a full disk, so a
writer stops cleanly (the file closed and complete) once less than its reserve is left."""

from __future__ import annotations

import shutil
from pathlib import Path

from recordings import format as fmt


class LowDiskSpace(Exception):
    """Less than the reserve is free: ``free_bytes`` are."""

    def __init__(self, free_bytes: int) -> None:
        super().__init__(free_bytes)
        self.free_bytes = free_bytes


def reserve_bytes(sample_rate_hz: float, n_channels: int) -> int:
    """The free space a writer keeps on its disk by default: 64 MiB plus ten seconds of
    data."""
    return (64 << 20) + int(10 * sample_rate_hz * n_channels * fmt.SAMPLE_DTYPE.itemsize)


def check_space(folder: Path, min_free_bytes: int) -> None:
    """Raises LowDiskSpace when less than ``min_free_bytes`` are free where ``folder`` is."""
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return  # the next write will say what is wrong, if anything is
    if free < min_free_bytes:
        raise LowDiskSpace(free)
