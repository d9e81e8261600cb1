"""Each channel's input range against what its sensor outputs: a ±10 V conditioner read on the
±5 V range clips every reading beyond 5 V, and a ±1 V sensor read on ±10 V wastes resolution.
``hwm config check`` prints these; the card cannot tell (it reads the clipped volts faithfully)."""

from __future__ import annotations

from daq import USB_6251
from rig.config import RigConfig


def range_findings(config: RigConfig) -> tuple[list[str], list[str]]:
    """(warnings, notes): a range that clips the sensor's output; a range far wider than it, or
    channels whose sensor output the file does not state."""
    ranges = sorted(USB_6251.ai_voltage_ranges_v)
    warnings: list[str] = []
    notes: list[str] = []
    unstated: list[str] = []
    for channel in config.channels:
        output = channel.sensor_output_v
        if output is None:
            unstated.append(channel.name)
            continue
        fitting = [r for r in ranges if r >= output]
        where = f"channels.{channel.name}"
        if output > channel.range_v:
            fix = f"set range_v = {fitting[0]:g}" if fitting else "no range of the card holds it"
            warnings.append(
                f"{where}: its sensor outputs up to ±{output:g} V but range_v = "
                f"{channel.range_v:g}: readings beyond ±{channel.range_v:g} V would clip; {fix}"
            )
        elif fitting and fitting[0] < channel.range_v and channel.range_v >= 4 * output:
            notes.append(
                f"{where}: its sensor outputs up to ±{output:g} V on range_v = "
                f"{channel.range_v:g}: range_v = {fitting[0]:g} would resolve it "
                f"{channel.range_v / fitting[0]:g}× finer"
            )
    if unstated:
        notes.append(
            f"no sensor_output_v for {', '.join(unstated)}: their input ranges are not checked "
            "against their sensors"
        )
    return warnings, notes
