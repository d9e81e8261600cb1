"""Outputs a loopback self-test drives besides the rig's own, and the digital inputs it reads
the rig's output lines back on: a counter's pulse train wired into the tach input, an analog
output wired into a spare analog input, a DO line wired into another (docs/hardware.md shows the
wiring). The real card drives them through nidaqmx (daq/ni_outputs.py), the simulated card through
its virtual rig, whose wiring models the loopback wires (daq/simulated/loopback.py)."""

from __future__ import annotations

from typing import Protocol


class LoopbackOutputs(Protocol):
    def start_pulse_train(self, counter: str, frequency_hz: float) -> float:
        """Generate a 50 % pulse train on ``counter``'s output; the frequency really generated."""
        ...

    def write_voltage(self, physical_channel: str, volts: float) -> None:
        """Hold ``volts`` on an analog output other than the speed setpoint."""
        ...

    def read_line(self, line: str) -> bool:
        """The level on digital line ``line`` ("port0/line2"), read as an input."""
        ...

    def close(self) -> None:
        """Stop the pulse train, the voltage back to 0 V, the outputs released; never raises."""
        ...
