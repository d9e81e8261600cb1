"""``[channels.NAME]``: one analog input and its transducer; the ``sensor`` says which keys the
channel takes (an LVDT has an ``axis``, a spring cell a ``spring``, a damper cell a ``damper``)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from rig.config.file_schema import FileModel, why
from rig.config.schema.common import AnalogInput, InputRange, PlainText

Terminal = Literal["differential", "rse", "nrse"]


class _Channel(FileModel):
    physical_channel: AnalogInput = Field(description="an analog input, e.g. 'ai0'")
    terminal: Terminal = "differential"
    range_v: InputRange = 10.0
    # The sensor's (or its conditioner's) full-scale output, ±volts: what range_v must hold.
    sensor_output_v: float | None = Field(default=None, gt=0, le=60.0)
    scale: float = Field(description="a number is required: the sensitivity in units per volt")
    offset_v: float = 0.0
    sensor_model: PlainText = ""
    serial: PlainText = ""


class LvdtChannel(_Channel):
    sensor: Literal["lvdt"]
    units: Literal["mm", "m"] = "mm"
    axis: Literal["x", "y"]


class SpringCellChannel(_Channel):
    sensor: Literal["spring_cell"]
    units: Literal["N"] = "N"
    spring: Literal["right", "left"]


class DamperCellChannel(_Channel):
    sensor: Literal["damper_cell"]
    units: Literal["N"] = "N"
    damper: int = Field(
        ge=0,
        description="which damper of the model, 0 = first right one",
        json_schema_extra=why("the model's dampers are counted from 0, right ones first"),
    )


class VoltageChannel(_Channel):
    sensor: Literal["voltage"]
    units: Literal["V"] = "V"


ChannelSection = Annotated[
    LvdtChannel | SpringCellChannel | DamperCellChannel | VoltageChannel,
    Field(discriminator="sensor"),
]
