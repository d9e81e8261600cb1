"""Acquire from the simulated USB-6251: spin the virtual rig up to a speed and print what the
sensors saw, block by block, then stop (drain, outputs safe).

    python examples/acquire_simulated.py [--rpm 600] [--seconds 8] [--fast]

``--fast`` delivers as fast as possible instead of in real time. The same code runs on the real
card by passing its device name (``--device Dev1``) when the NI-DAQmx driver is installed; there
the drum turns only with ``--enable-drive`` (without it the sensors are read at rest, the drive
disabled): an example run by hand on the rig's PC must not start the machine by surprise.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from daq import (
    AcquisitionConfig,
    AnalogInputChannel,
    AnalogOutput,
    DaqError,
    DigitalOutput,
    Heartbeat,
    SimulatedSensors,
    SpeedInput,
    open_card,
)

CHANNELS = (
    AnalogInputChannel("lvdt_x", "ai0", "differential", 5.0),
    AnalogInputChannel("lvdt_y", "ai1", "differential", 5.0),
    AnalogInputChannel("spring_right", "ai2", "differential", 5.0),
    AnalogInputChannel("damper_0", "ai4", "differential", 5.0),
)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rpm", type=float, default=600.0)
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--rate", type=float, default=5000.0)
    parser.add_argument("--device", default="sim")
    parser.add_argument("--fast", action="store_true", help="do not pace in real time")
    parser.add_argument(
        "--enable-drive",
        action="store_true",
        help="on a real card, enable the drive and spin the drum (the simulated card always does)",
    )
    args = parser.parse_args(argv)
    spin = args.device == "sim" or args.enable_drive

    config = AcquisitionConfig(
        channels=CHANNELS,
        sample_rate_hz=args.rate,
        speed_input=SpeedInput(kind="tach", counter="ctr0", pulses_per_rev=1),
        speed_setpoint=AnalogOutput("ao0", volts_per_rpm=0.01),
        drive_enable=DigitalOutput("port0/line0"),
        # The missing-pulse relay on P0.1 (docs/hardware.md): the drive runs only while the
        # program beats; a real card is refused without it (it keeps its outputs if we die).
        heartbeat=Heartbeat("port0/line1", relay_timeout_s=0.5),
        samples_per_channel=round(args.seconds * args.rate),
    )
    try:
        source, outputs = open_card(config, args.device, realtime=not args.fast)
    except DaqError as error:
        print(f"cannot open {args.device}: {error}")
        return 2
    mm_per_v = SimulatedSensors().lvdt_m_per_v * 1e3
    print(f"{source.description}: {', '.join(source.channel_names)} at {args.rate:g} S/s")
    if not spin:
        print(f"{args.device}: the drive stays disabled (give --enable-drive to spin the drum)")
    try:
        if spin:
            outputs.set_speed_setpoint_rpm(args.rpm)
            outputs.set_drive_enable(True)
        source.start()
        seconds_seen = 0
        while (block := source.read_block(timeout_s=2.0)) is not None:
            outputs.heartbeat()  # once per block handled: the relay keeps the drive enabled
            if block.end_index // round(args.rate) > seconds_seen:
                seconds_seen = block.end_index // round(args.rate)
                x = block.channel("lvdt_x") * mm_per_v
                y = block.channel("lvdt_y") * mm_per_v
                print(
                    f"t = {block.end_index / args.rate:5.1f} s  "
                    f"speed {60 * float(np.median(block.channel('speed'))):6.1f} rpm  "
                    f"x ±{(x.max() - x.min()) / 2:4.2f} mm  y ±{(y.max() - y.min()) / 2:4.2f} mm  "
                    f"spring {block.channel('spring_right').mean():5.3f} V"
                )
        left = source.drain()
        print(f"done: {sum(b.n_samples for b in left)} samples left in the buffer at the end")
    finally:
        try:
            source.stop()  # drains what is left
        finally:
            outputs.safe_state()  # setpoint 0 V and enable off, also when the start failed
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
