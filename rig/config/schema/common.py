"""Field types the rig file's sections share: the card's own names and ranges, and text that
can become a file or dataset name."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Annotated

from pydantic import AfterValidator

from daq import USB_6251
from rig.config.file_schema import PlainText, choices_text

__all__ = [
    "AnalogInput",
    "AnalogOutputChannel",
    "Counter",
    "DigitalLine",
    "InputRange",
    "PfiLine",
    "PlainText",
    "Product",
]


def _one_of(choices: Sequence[str], what: str = "") -> Callable[[str], str]:
    def check(value: str) -> str:
        if value not in choices:
            raise ValueError(f"must be one of {what}{choices_text(choices)}")
        return value

    return check


def _analog_input(value: str) -> str:
    channels = USB_6251.ai_physical_channels
    if value not in channels:
        raise ValueError(
            f"must be an analog input of the {USB_6251.product_type}, ai0–ai{len(channels) - 1}"
        )
    return value


def _input_range(value: float) -> float:
    if value not in USB_6251.ai_voltage_ranges_v:
        ranges = ", ".join(f"{r:g}" for r in USB_6251.ai_voltage_ranges_v)
        raise ValueError(
            f"must be one of the {USB_6251.product_type}'s input ranges ±{{{ranges}}} V"
        )
    return value


AnalogInput = Annotated[str, AfterValidator(_analog_input)]
InputRange = Annotated[float, AfterValidator(_input_range)]
AnalogOutputChannel = Annotated[str, AfterValidator(_one_of(USB_6251.ao_physical_channels))]
DigitalLine = Annotated[str, AfterValidator(_one_of(USB_6251.do_lines))]
Counter = Annotated[str, AfterValidator(_one_of(USB_6251.counters))]
PfiLine = Annotated[
    str, AfterValidator(_one_of(tuple(f"PFI{i}" for i in range(USB_6251.pfi_lines))))
]
Product = Annotated[str, AfterValidator(_one_of(("USB-6251",)))]
