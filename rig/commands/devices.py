"""`hwm devices`: the cards this machine can acquire from, the simulated USB-6251 always among
them."""

from __future__ import annotations

import argparse
from typing import Any

from daq import list_devices
from rig.cli_support import print_json


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "devices",
        help="list the NI devices (or say the driver is missing) and the simulated card",
        description="List the NI-DAQmx devices the driver reports, or why there are none, and "
        "the simulated NI USB-6251 (device 'sim') that every demo and test can use.",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run_devices)


def run_devices(args: argparse.Namespace) -> int:
    listing = list_devices()
    sim_name, spec = listing.simulated
    simulated = {
        "name": sim_name,
        "product_type": spec.product_type,
        "ai_channels": len(spec.ai_physical_channels),
        "ai_differential_channels": spec.n_differential,
        "ai_max_multi_channel_rate_hz": spec.ai_max_multi_channel_rate_hz,
        "ai_max_single_channel_rate_hz": spec.ai_max_single_channel_rate_hz,
        "ai_voltage_ranges_v": list(spec.ai_voltage_ranges_v),
        "ao_channels": list(spec.ao_physical_channels),
        "do_lines": len(spec.do_lines),
        "counters": list(spec.counters),
    }
    ni = [
        {"name": name, "product_type": product, "serial_number": serial, "is_simulated": is_sim}
        for name, product, serial, is_sim in listing.ni_devices
    ]
    if args.json:
        print_json(
            {"ni_devices": ni, "driver_message": listing.driver_message, "simulated": simulated}
        )
        return 0
    print("NI devices:")
    if listing.driver_message is not None:
        print(f"  none: {listing.driver_message}")
    for device in ni:
        serial = f", serial {device['serial_number']:X}" if device["serial_number"] else ""
        flag = " (NI-DAQmx simulated device)" if device["is_simulated"] else ""
        print(f"  {device['name']}: {device['product_type']}{serial}{flag}")
    print("Simulated card:")
    print(
        f"  {sim_name}: simulated NI {spec.product_type} on the virtual rig "
        f"({len(spec.ai_physical_channels)} SE / {spec.n_differential} differential AI, "
        f"{spec.ai_resolution_bits}-bit, {spec.ai_max_multi_channel_rate_hz / 1e6:g} MS/s "
        f"aggregate, {len(spec.ao_physical_channels)} AO, {len(spec.do_lines)} DIO lines, "
        f"{len(spec.counters)} counters)"
    )
    return 0
