"""``[device]``: the card and how fast it samples."""

from __future__ import annotations

from pydantic import Field

from daq import USB_6251
from rig.config.file_schema import FileModel, why
from rig.config.schema.common import Product


class DeviceSection(FileModel):
    product: Product = "USB-6251"
    sample_rate_hz: float = Field(
        gt=0,
        le=USB_6251.ai_max_single_channel_rate_hz,
        description="samples per second per channel",
        json_schema_extra=why(f"the {USB_6251.product_type}'s fastest sample clock", "upper"),
    )
    block_size: int | None = Field(
        default=None, ge=1, description="samples per channel in each read of the card"
    )
