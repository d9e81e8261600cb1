"""The drive: ``[speed_setpoint]`` (AO), ``[drive_enable]`` (DO), ``[drive]`` (its ramp limits)
and the optional ``[speed_input]`` (a tach on a counter, or the drive's analog speed monitor)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from daq import USB_6251
from daq.validation import MAX_COUNTER_FILTER_S
from rig.config.file_schema import FileModel, why
from rig.config.schema.common import (
    AnalogInput,
    AnalogOutputChannel,
    Counter,
    DigitalLine,
    InputRange,
    PfiLine,
    PlainText,
)

# The card's 16-bit converters resolve about 0.3 mV on ±10 V: with a smaller scale one step of
# the setpoint (or of the monitor's reading) is more than 3 rpm.
MIN_VOLTS_PER_RPM = 1e-4
_RESOLUTION = "the card's 16 bits resolve 0.3 mV on ±10 V: below it one step is over 3 rpm"


class SpeedSetpointSection(FileModel):
    physical_channel: AnalogOutputChannel = "ao0"
    volts_per_rpm: float = Field(
        default=0.01, ge=MIN_VOLTS_PER_RPM, json_schema_extra=why(_RESOLUTION, "lower")
    )
    max_volts: float = Field(
        default=10.0,
        gt=0,
        le=USB_6251.ao_max_volts,
        json_schema_extra=why(f"the {USB_6251.product_type}'s analog outputs span ±10 V"),
    )


class DriveEnableSection(FileModel):
    line: DigitalLine = "port0/line0"
    # A real card with this line and no [heartbeat] is refused unless this says, in so many
    # words, that the drive runs without the relay (docs/hardware.md).
    run_without_heartbeat: bool = False


class HeartbeatSection(FileModel):
    line: DigitalLine = "port0/line1"
    relay_timeout_s: float = Field(
        default=0.5,
        gt=0,
        le=10.0,
        json_schema_extra=why("the missing-pulse relay's timeout: how long the drive may run on"),
    )


class DriveSection(FileModel):
    accel_rpm_per_s: float = Field(default=150.0, gt=0)
    brake_rpm_per_s: float = Field(default=300.0, gt=0)


class TachInput(FileModel):
    kind: Literal["tach"]
    name: PlainText = "speed"
    counter: Counter = "ctr0"
    pulses_per_rev: float = Field(default=1.0, gt=0)
    min_frequency_hz: float = Field(default=1.0, gt=0)
    max_frequency_hz: float = Field(default=2000.0, gt=0)
    # The PFI the tach is wired to when not the counter's default source (ctr0: PFI8).
    input_terminal: PfiLine | None = None
    # The counter's digital filter: pulses shorter than this are noise, not edges.
    filter_min_pulse_s: float | None = Field(
        default=None,
        gt=0,
        le=MAX_COUNTER_FILTER_S,
        json_schema_extra=why("the M Series counters' longest digital filter is 2.56 ms"),
    )


class MonitorInput(FileModel):
    kind: Literal["monitor"]
    name: PlainText = "speed"
    physical_channel: AnalogInput = "ai7"
    terminal: Literal["differential", "rse", "nrse"] = "differential"
    range_v: InputRange = 10.0
    volts_per_rpm: float = Field(
        default=0.01, ge=MIN_VOLTS_PER_RPM, json_schema_extra=why(_RESOLUTION, "lower")
    )


SpeedInputSection = Annotated[TachInput | MonitorInput, Field(discriminator="kind")]
