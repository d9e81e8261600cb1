"""Outputs a loopback self-test drives besides the rig's own, and the digital inputs it reads
the rig's output lines back on: a counter's pulse train wired into the tach input, an analog
output wired into a spare analog input, a DO line wired into another (docs/hardware.md shows the
wiring). The real card drives them through nidaqmx (daq/ni_outputs.py), the simulated card through
its virtual rig, whose wiring models the loopback wires."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from daq.errors import DaqConfigurationError

if TYPE_CHECKING:
    from daq.simulated_card import SimulatedCard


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


class SimulatedLoopback:
    """The simulated card's loopback outputs, acting on its virtual rig's signals. Used from the
    thread that reads the card (the self-test's), like the card itself."""

    def __init__(self, card: SimulatedCard) -> None:
        self._card = card
        self._trains: set[str] = set()
        self._volts: set[str] = set()

    def start_pulse_train(self, counter: str, frequency_hz: float) -> float:
        spec = self._card.spec
        if counter not in spec.counters:
            raise DaqConfigurationError(
                f"loopback: {counter} is not a counter of a {spec.product_type}"
            )
        if not 0 < frequency_hz <= spec.counter_timebase_hz / 2:
            raise DaqConfigurationError(
                f"loopback: pulse frequency {frequency_hz:g} Hz is out of range"
            )
        generated = spec.coerced_pulse_frequency_hz(frequency_hz)
        self._card.signals.set_pulse_train(counter, generated, self._card.output_time_s())
        self._trains.add(counter)
        return generated

    def write_voltage(self, physical_channel: str, volts: float) -> None:
        spec = self._card.spec
        if physical_channel not in spec.ao_physical_channels:
            raise DaqConfigurationError(
                f"loopback: {physical_channel} is not an analog output of a {spec.product_type}"
            )
        if abs(volts) > spec.ao_max_volts:
            raise DaqConfigurationError(
                f"loopback: {volts:g} V is outside ±{spec.ao_max_volts:g} V"
            )
        self._card.signals.set_test_voltage(physical_channel, volts)
        self._volts.add(physical_channel)

    def read_line(self, line: str) -> bool:
        spec = self._card.spec
        if line not in spec.do_lines:
            raise DaqConfigurationError(
                f"loopback: {line} is not a digital line of a {spec.product_type}"
            )
        # The line reads what the output wired to it drives; a line wired to nothing reads low
        # (the M Series lines' pull-down).
        wired = self._card.rig.wiring.get(line)
        config, outputs = self._card.config, self._card.outputs
        if config.drive_enable is not None and wired == config.drive_enable.line:
            return outputs.enabled
        if config.heartbeat is not None and wired == config.heartbeat.line:
            return outputs.heartbeat_level
        return False

    def close(self) -> None:
        for counter in self._trains:
            self._card.signals.set_pulse_train(counter, None, 0.0)
        for output in self._volts:
            self._card.signals.set_test_voltage(output, 0.0)
        self._trains.clear()
        self._volts.clear()
