"""`hwm devices`: the cards this machine can acquire from, the simulated USB-6251 always among
them."""

from __future__ import annotations

import argparse
import math
import textwrap
from typing import Any

from daq import DeviceSpec, list_devices
from rig.cli.support import print_json


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "devices",
        help="list the NI devices (or say the driver is missing) and the simulated card",
        description="List the NI-DAQmx devices the driver reports, or why there are none, and "
        "the simulated NI USB-6251 (device 'sim') that every demo and test can use.",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run_devices)


def _limits(spec: DeviceSpec) -> list[tuple[str, str]]:
    """What a lab engineer checks a wiring plan against, one labelled line each."""
    ai = spec.ai_physical_channels
    n_diff = spec.n_differential
    pairs = ""
    if 0 < n_diff < len(ai):
        pairs = f" ({ai[0]}–{ai[n_diff - 1]}, negatives {ai[n_diff]}–{ai[-1]})"
    return [
        (
            "AI",
            f"{len(ai)} single-ended / {n_diff} differential{pairs}, {spec.ai_resolution_bits}-bit",
        ),
        ("ranges", ", ".join(f"±{r:g}" for r in spec.ai_voltage_ranges_v) + " V"),
        (
            "rate",
            f"{spec.ai_max_single_channel_rate_hz / 1e6:.2f} MS/s on one channel, "
            f"{spec.ai_max_multi_channel_rate_hz / 1e6:.2f} MS/s aggregate "
            f"({math.floor(spec.ai_max_multi_channel_rate_hz / 7):,} S/s each on 7 channels)",
        ),
        ("AO", f"{', '.join(spec.ao_physical_channels)} (±{spec.ao_max_volts:g} V)"),
        ("DIO", f"{len(spec.do_lines)} lines, {spec.do_lines[0]}–{spec.do_lines[-1]}"),
        ("counters", f"{', '.join(spec.counters)} ({spec.counter_bits}-bit)"),
    ]


_SOURCES = {
    "device": "the device itself",
    "device+spec": "the device, the rest from the USB-6251 spec",
    "spec": "the USB-6251 spec",
}


def _limits_json(spec: DeviceSpec) -> dict[str, Any]:
    return {
        "product_type": spec.product_type,
        "ai_channels": len(spec.ai_physical_channels),
        "ai_differential_channels": spec.n_differential,
        "ai_resolution_bits": spec.ai_resolution_bits,
        "ai_max_multi_channel_rate_hz": spec.ai_max_multi_channel_rate_hz,
        "ai_max_single_channel_rate_hz": spec.ai_max_single_channel_rate_hz,
        "ai_voltage_ranges_v": list(spec.ai_voltage_ranges_v),
        "ao_channels": list(spec.ao_physical_channels),
        "ao_max_volts": spec.ao_max_volts,
        "do_lines": len(spec.do_lines),
        "counters": list(spec.counters),
        "counter_bits": spec.counter_bits,
        "source": spec.source,
    }


def run_devices(args: argparse.Namespace) -> int:
    listing = list_devices()
    sim_name, spec = listing.simulated
    simulated = {"name": sim_name, **_limits_json(spec)}
    limits = listing.ni_limits or (None,) * len(listing.ni_devices)
    ni = [
        {
            "name": name,
            "product_type": product,
            "serial_number": serial,
            "is_simulated": is_sim,
            "limits": None if spec_of is None else _limits_json(spec_of),
        }
        for (name, product, serial, is_sim), spec_of in zip(listing.ni_devices, limits, strict=True)
    ]
    if args.json:
        print_json(
            {"ni_devices": ni, "driver_message": listing.driver_message, "simulated": simulated}
        )
        return 0
    if listing.driver_message is not None:
        print("NI devices: none")
        message = listing.driver_message
        print(
            textwrap.fill(
                message[:1].upper() + message[1:],
                96,
                initial_indent="  ",
                subsequent_indent="  ",
                break_on_hyphens=False,
                break_long_words=False,
            )
        )
    else:
        print("NI devices:")
    for device, spec_of in zip(ni, limits, strict=True):
        serial = f", serial {device['serial_number']:X}" if device["serial_number"] else ""
        flag = " (NI-DAQmx simulated device)" if device["is_simulated"] else ""
        name = device["name"]
        print(f"  {name}: {device['product_type']}{serial}{flag} (--device {name})")
        if spec_of is None:
            print("    limits    the driver did not report them; the USB-6251 spec is assumed")
            continue
        for label, text in _limits(spec_of):
            print(f"    {label:<9} {text}")
        print(f"    {'from':<9} {_SOURCES.get(spec_of.source, spec_of.source)}")
    print("Simulated card:")
    print(
        f"  {sim_name}: simulated NI {spec.product_type} on the virtual rig (--device {sim_name})"
    )
    for label, text in _limits(spec):
        print(f"    {label:<9} {text}")
    return 0
