"""``[device]``: the card and how fast it samples."""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import AfterValidator, Field

from daq import USB_6251
from rig.config.file_schema import FileModel, why
from rig.config.schema.common import Product


def _serial(value: str) -> str:
    # NI MAX and `hwm devices` show a serial as up to 8 hexadecimal digits ("1A2B3C4D").
    if not re.fullmatch(r"(0[xX])?[0-9A-Fa-f]{1,8}", value):
        raise ValueError(
            "must be the card's serial number as NI MAX and `hwm devices` show it: up to 8 "
            "hexadecimal digits, e.g. '1A2B3C4D'"
        )
    return value


class DeviceSection(FileModel):
    product: Product = "USB-6251"
    # The one card the rig file may run on: a run on any other NI device is refused.
    serial: Annotated[str, AfterValidator(_serial)] | None = None
    sample_rate_hz: float = Field(
        gt=0,
        le=USB_6251.ai_max_single_channel_rate_hz,
        description="samples per second per channel",
        json_schema_extra=why(f"the {USB_6251.product_type}'s fastest sample clock", "upper"),
    )
    block_size: int | None = Field(
        default=None, ge=1, description="samples per channel in each read of the card"
    )
