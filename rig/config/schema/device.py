"""``[device]``: the card and how fast it samples."""

from __future__ import annotations

from pydantic import Field

from rig.config.schema.common import Product
from rig.schema import FileModel


class DeviceSection(FileModel):
    product: Product = "USB-6251"
    sample_rate_hz: float = Field(gt=0, description="samples per second per channel")
    block_size: int | None = Field(
        default=None, ge=1, description="samples per channel in each read of the card"
    )
