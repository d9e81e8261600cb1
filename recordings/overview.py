"""Min/max decimation: the incremental reducer the writer feeds and the one-shot form readers use.

Each level keeps, per channel, the minimum and maximum over consecutive bins. NaN (lost samples)
is ignored inside a bin; a bin with nothing but lost samples is NaN. ``np.fmin``/``np.fmax`` give
exactly that without the all-NaN warnings of ``np.nanmin``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.floating]


def reduce_bins(mins: FloatArray, maxs: FloatArray, factor: int) -> tuple[FloatArray, FloatArray]:
    """(channels × n) → (channels × ceil(n / factor)); the last bin may be partial."""
    n = mins.shape[1]
    whole = n // factor
    out_min = np.empty((mins.shape[0], whole + (1 if n % factor else 0)), dtype=mins.dtype)
    out_max = np.empty_like(out_min)
    if whole:
        shape = (mins.shape[0], whole, factor)
        out_min[:, :whole] = np.fmin.reduce(mins[:, : whole * factor].reshape(shape), axis=2)
        out_max[:, :whole] = np.fmax.reduce(maxs[:, : whole * factor].reshape(shape), axis=2)
    if n % factor:
        out_min[:, whole] = np.fmin.reduce(mins[:, whole * factor :], axis=1)
        out_max[:, whole] = np.fmax.reduce(maxs[:, whole * factor :], axis=1)
    return out_min, out_max


class _LevelReducer:
    """One level: takes finer (min, max) columns, emits whole bins, carries the remainder."""

    def __init__(self, n_channels: int, factor: int, dtype: np.dtype) -> None:
        self.factor = factor
        self._carry_min = np.empty((n_channels, 0), dtype=dtype)
        self._carry_max = np.empty((n_channels, 0), dtype=dtype)

    def push(self, mins: FloatArray, maxs: FloatArray) -> tuple[FloatArray, FloatArray]:
        if self._carry_min.shape[1]:
            mins = np.concatenate((self._carry_min, mins), axis=1)
            maxs = np.concatenate((self._carry_max, maxs), axis=1)
        whole = (mins.shape[1] // self.factor) * self.factor
        # Copies, so the carry never pins the caller's (possibly large) array.
        self._carry_min = mins[:, whole:].copy()
        self._carry_max = maxs[:, whole:].copy()
        return reduce_bins(mins[:, :whole], maxs[:, :whole], self.factor)

    def flush_partial(self) -> tuple[FloatArray, FloatArray]:
        """The carried remainder as one partial bin (or nothing), clearing the carry."""
        out = reduce_bins(self._carry_min, self._carry_max, self.factor)
        self._carry_min = self._carry_min[:, :0]
        self._carry_max = self._carry_max[:, :0]
        return out


class OverviewAccumulator:
    """Every level at once: push raw samples, get the newly completed bins of each level."""

    def __init__(
        self, n_channels: int, base: int, ratio: int, levels: int, dtype: np.dtype
    ) -> None:
        factors = [base] + [ratio] * (levels - 1)
        self._levels = [_LevelReducer(n_channels, f, dtype) for f in factors]

    def push(self, samples: FloatArray) -> list[tuple[FloatArray, FloatArray]]:
        out = []
        mins, maxs = samples, samples
        for level in self._levels:
            mins, maxs = level.push(mins, maxs)
            out.append((mins, maxs))
        return out

    def finish(self) -> list[tuple[FloatArray, FloatArray]]:
        """The last, partial bin of every level, so a closed file's overview covers every sample."""
        out: list[tuple[FloatArray, FloatArray]] = []
        for k, level in enumerate(self._levels):
            if k:
                # Whatever the finer level emitted at the end feeds this one before it closes.
                whole_min, whole_max = level.push(*out[-1])
            part_min, part_max = level.flush_partial()
            if k:
                part_min = np.concatenate((whole_min, part_min), axis=1)
                part_max = np.concatenate((whole_max, part_max), axis=1)
            out.append((part_min, part_max))
        return out


@dataclass(frozen=True, slots=True, eq=False)
class Overview:
    """(min, max) per bin for every channel: enough to draw a whole file as a peak envelope.

    ``first_index[i]`` is the recording index of bin i's first sample; the last bin may cover
    fewer than ``samples_per_bin`` samples.
    """

    level: int
    samples_per_bin: int
    sample_rate_hz: float
    channel_names: tuple[str, ...]
    units: tuple[str, ...]
    first_index: npt.NDArray[np.int64]
    min: npt.NDArray[np.float64]
    max: npt.NDArray[np.float64]

    @property
    def n_bins(self) -> int:
        return int(self.first_index.shape[0])

    def times_s(self) -> npt.NDArray[np.float64]:
        """Start time of every bin."""
        return self.first_index / self.sample_rate_hz
