"""The on-disk layout of a recording, in one place: names, versions, sizes.

``docs/recording-format.md`` describes the same layout for people; keep the two in step.
"""

from __future__ import annotations

import h5py
import numpy as np

FORMAT_NAME = "hwm-rig recording"
# major.minor: a reader accepts any minor of its major (minor versions only add things) and refuses
# a newer major, which may change the meaning of what is already there.
FORMAT_VERSION = "1.0"
FORMAT_MAJOR = 1

CHANNELS_GROUP = "channels"
SIM_GROUP = "sim"
OVERVIEW_GROUP = "overview"
EVENTS_GROUP = "events"
GAPS_GROUP = "gaps"
CONFIG_DATASET = "config"
COMPLETE_DATASET = "complete"

# The stored reading: float32 keeps a 16-bit ADC's codes distinct with room to spare (its
# resolution at ±10 V is ~1 µV against an LSB of 305 µV) at half the size of float64.
SAMPLE_DTYPE = np.dtype(np.float32)
# Lost samples are never written; a resized, unwritten region reads as this fill value.
FILL_VALUE = np.float32(np.nan)

# The overview: level k holds one (min, max) pair per OVERVIEW_BASE × OVERVIEW_RATIO**k samples.
# Eight levels at ratio 8 span 64 samples to 134 M samples a bin, so the whole of a day-long file at
# 142 kS/s still fits in a few hundred points at the coarsest level.
OVERVIEW_BASE = 64
OVERVIEW_RATIO = 8
OVERVIEW_LEVELS = 8

KIND_LENGTH = 32
MESSAGE_LENGTH = 256
KIND_DTYPE = h5py.string_dtype("utf-8", KIND_LENGTH)
MESSAGE_DTYPE = h5py.string_dtype("utf-8", MESSAGE_LENGTH)


def samples_per_bin(level: int) -> int:
    return OVERVIEW_BASE * OVERVIEW_RATIO**level


def overview_level_name(level: int) -> str:
    return f"level{level}"


def chunk_samples(sample_rate_hz: float) -> int:
    """About half a second of one channel per chunk, a power of two between 1 Ki and 64 Ki.

    Big enough that the per-chunk index stays small for an hour-long file, small enough that a
    reader of a short window does not pull megabytes it does not need.
    """
    target = max(1.0, sample_rate_hz * 0.5)
    size = 1 << int(np.ceil(np.log2(target)))
    return int(min(65536, max(1024, size)))


def encode_fixed(text: str, length: int) -> bytes:
    """UTF-8 bytes cut to ``length`` at a character boundary (a fixed-length HDF5 string)."""
    data = text.encode("utf-8")
    if len(data) <= length:
        return data
    return data[:length].decode("utf-8", errors="ignore").encode("utf-8")


def decode_fixed(value: bytes | str) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace").rstrip("\x00")
    return value
