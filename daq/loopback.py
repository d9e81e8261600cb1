"""Outputs a loopback self-test drives besides the rig's own: a counter's pulse train wired into
the tach input and an analog output wired into a spare analog input (docs/hardware.md shows the
wiring). The real card drives them through nidaqmx (daq/ni_card.py), the simulated card through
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

    def close(self) -> None:
        """Stop the pulse train, the voltage back to 0 V, the outputs released; never raises."""
        ...
