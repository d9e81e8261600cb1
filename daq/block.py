"""The unit of data that flows through the whole application.

Every source (the NI card, the simulated card, a recording being replayed) yields blocks; every
consumer (calibration, recorder, live model, comparison, display) takes blocks and cannot tell which
source produced them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

# The array type of readings everywhere in daq: float64, (channels × samples) in a block.
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Block:
    """Consecutive samples of every channel on one hardware time base.

    ``volts`` is a (channels × samples) float64 array of the readings exactly as acquired: volts for
    analog inputs. A counter-based tach, when configured, is delivered as one more row holding the
    pulse frequency in Hz sampled on the same clock. Calibration into engineering units happens
    downstream, so a recording can keep the raw readings and a wrong calibration can be fixed later.
    """

    first_index: int
    sample_rate_hz: float
    channel_names: tuple[str, ...]
    volts: FloatArray

    def __post_init__(self) -> None:
        if self.volts.ndim != 2 or self.volts.shape[0] != len(self.channel_names):
            raise ValueError(
                f"block data must be (channels × samples) with {len(self.channel_names)} rows, "
                f"got shape {self.volts.shape}"
            )
        if self.first_index < 0:
            raise ValueError(f"block first_index must be >= 0, got {self.first_index}")
        if not self.sample_rate_hz > 0:
            raise ValueError(f"block sample_rate_hz must be > 0, got {self.sample_rate_hz}")

    @property
    def n_samples(self) -> int:
        return int(self.volts.shape[1])

    @property
    def end_index(self) -> int:
        """Index one past the last sample: the next block's ``first_index`` when none is lost."""
        return self.first_index + self.n_samples

    @property
    def start_time_s(self) -> float:
        return self.first_index / self.sample_rate_hz

    def times_s(self) -> npt.NDArray[np.float64]:
        """Time of every sample since the start of acquisition."""
        indices = self.first_index + np.arange(self.n_samples, dtype=np.float64)
        return indices / self.sample_rate_hz

    def channel(self, name: str) -> npt.NDArray[np.float64]:
        """One channel's row; raises KeyError naming the channels that exist."""
        try:
            row = self.channel_names.index(name)
        except ValueError:
            raise KeyError(
                f"no channel {name!r} in block; channels are {self.channel_names}"
            ) from None
        return self.volts[row]
