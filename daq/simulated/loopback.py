"""The simulated card's loopback outputs (``daq.loopback.LoopbackOutputs``): a pulse train and a
test voltage written into its virtual rig's signals, which its wiring carries back to the inputs.
It is given the card's limits, its signals and its output clock, not the card, so the card and
its loopback do not import each other."""

from __future__ import annotations

from collections.abc import Callable

from daq.device_spec import DeviceSpec
from daq.errors import DaqConfigurationError
from daq.simulated.virtual_rig import RigSignals


class SimulatedLoopback:
    """The simulated card's loopback outputs, acting on its virtual rig's signals. Used from the
    thread that reads the card (the self-test's), like the card itself."""

    def __init__(
        self, spec: DeviceSpec, signals: RigSignals, output_time_s: Callable[[], float]
    ) -> None:
        self._spec = spec
        self._signals = signals
        self._output_time_s = output_time_s
        self._trains: set[str] = set()
        self._volts: set[str] = set()

    def start_pulse_train(self, counter: str, frequency_hz: float) -> float:
        spec = self._spec
        if counter not in spec.counters:
            raise DaqConfigurationError(
                f"loopback: {counter} is not a counter of a {spec.product_type}"
            )
        if not 0 < frequency_hz <= spec.counter_timebase_hz / 2:
            raise DaqConfigurationError(
                f"loopback: pulse frequency {frequency_hz:g} Hz is out of range"
            )
        generated = spec.coerced_pulse_frequency_hz(frequency_hz)
        self._signals.set_pulse_train(counter, generated, self._output_time_s())
        self._trains.add(counter)
        return generated

    def write_voltage(self, physical_channel: str, volts: float) -> None:
        spec = self._spec
        if physical_channel not in spec.ao_physical_channels:
            raise DaqConfigurationError(
                f"loopback: {physical_channel} is not an analog output of a {spec.product_type}"
            )
        if abs(volts) > spec.ao_max_volts:
            raise DaqConfigurationError(
                f"loopback: {volts:g} V is outside ±{spec.ao_max_volts:g} V"
            )
        self._signals.set_test_voltage(physical_channel, volts)
        self._volts.add(physical_channel)

    def close(self) -> None:
        for counter in self._trains:
            self._signals.set_pulse_train(counter, None, 0.0)
        for output in self._volts:
            self._signals.set_test_voltage(output, 0.0)
        self._trains.clear()
        self._volts.clear()
