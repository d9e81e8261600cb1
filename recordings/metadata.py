"""What the session hands the writer, and what a reader hands back: plain frozen records.

These mirror the rig's own configuration types without importing ``rig/`` (the layer rule), so the
session converts its calibration and channel configuration into them when a recording starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class CalibrationInfo:
    """The calibration in force for one channel: engineering = (reading − offset) × scale.

    ``offset`` is in the reading's unit (volts for an analog input), ``scale`` in engineering
    units per reading unit (mm/V, N/V). The identity calibration leaves the reading unchanged.
    """

    scale: float = 1.0
    offset: float = 0.0
    units: str = "V"
    date: str = ""
    sensor_model: str = ""
    serial: str = ""
    # How it was made ("datasheet", "tare", "two-point", "manual"); "" in files older than this
    # attribute, where ``date`` may hold the method instead of a date.
    method: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale) and self.scale != 0.0):
            raise ValueError(f"calibration scale must be finite and non-zero, got {self.scale}")
        if not math.isfinite(self.offset):
            raise ValueError(f"calibration offset must be finite, got {self.offset}")


@dataclass(frozen=True, slots=True)
class ChannelInfo:
    """One recorded channel: where it is wired, what the card reads, and its calibration.

    ``units`` is the unit of the stored reading (``"V"`` for an analog input, ``"Hz"`` for a
    counter-based tach row); ``range_v`` is the symmetric input range (±range_v) the card used,
    NaN when a range does not apply.
    """

    name: str
    physical_channel: str = ""
    units: str = "V"
    range_v: float = 10.0
    calibration: CalibrationInfo = field(default_factory=CalibrationInfo)

    def __post_init__(self) -> None:
        # The name becomes an HDF5 path component and a CSV column: keep it unambiguous.
        if not self.name or "/" in self.name or self.name in (".", ".."):
            raise ValueError(
                f"channel name must be non-empty and contain no '/', got {self.name!r}"
            )


@dataclass(frozen=True, slots=True)
class RecordingMetadata:
    """Provenance of a run: who, what source, which configuration, which test properties."""

    operator: str = ""
    notes: str = ""
    source: str = ""
    simulated: bool = False
    test_properties: dict[str, str | float] = field(default_factory=dict)
    config_text: str = ""
    software_version: str = ""


@dataclass(frozen=True, slots=True)
class Event:
    """Something that happened at a sample: an alarm, an interlock trip, a mark, a speed change.

    ``sample_index`` counts from the recording's first sample (index 0 at time 0).
    """

    sample_index: int
    kind: str
    message: str


@dataclass(frozen=True, slots=True, order=True)
class Gap:
    """``count`` samples lost from ``first_index`` on (recording indices); they read as NaN."""

    first_index: int
    count: int

    @property
    def end_index(self) -> int:
        return self.first_index + self.count
