"""The rig the simulated card is wired to: the 2-DOF model with its own "true" parameters, a motor
drive, and the transducers, producing the volts each input would see.

Its true parameters differ slightly from the nominal model's by default, so that comparing the
measurement with the nominal live model shows a real, known difference.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import numpy.typing as npt

from daq.drive import DriveModel, DriveParameters
from daq.errors import DaqConfigurationError
from daq.sensors import SimulatedSensors
from daq.tach import TachDecoder
from sim import LiveModel, RigParameters, output_every_for, rad_s_to_rpm

FloatArray = npt.NDArray[np.float64]


def default_true_parameters(nominal: RigParameters | None = None) -> RigParameters:
    """The virtual rig's "truth": the nominal rig with a 4 % larger unbalance radius and dampers
    10 % stronger than the fitted law, differences a comparison must be able to see."""
    base = nominal if nominal is not None else RigParameters()
    return dataclasses.replace(
        base,
        unbalance_radius_m=base.unbalance_radius_m * 1.04,
        damper_law=base.damper_law.scaled(1.1),
    )


DEFAULT_WIRING: Mapping[str, str] = MappingProxyType(
    {
        "ai0": "lvdt_x",
        "ai1": "lvdt_y",
        "ai2": "spring_right",
        "ai3": "spring_left",
        "ai4": "damper_0",
        "ai5": "damper_1",
        "ai6": "damper_2",
        "ai7": "speed_monitor",
        "ctr0": "tach",
    }
)
"""Which transducer is on which input of the virtual rig (the bundled rig file uses the same).
Signals: lvdt_x, lvdt_y, spring_right, spring_left, damper_<j> (order of the true parameters'
dampers), speed_monitor on an AI; tach on a counter. An input wired to nothing reads a floating
input's noise around 0 V; a counter wired to nothing reads 0 Hz. For a loopback test an AI may be
wired to an analog output ("ao1": it reads what that output writes) and a counter to another
counter's pulse output ("ctr1": it counts the pulse train that counter generates)."""

LOOPBACK_SIGNALS = frozenset({"ao0", "ao1", "ctr0", "ctr1"})


@dataclass(frozen=True, slots=True)
class VirtualRig:
    """Everything about the simulated rig that is not the card: physics, drive, sensors, wiring.

    ``true_parameters=None`` means ``default_true_parameters()``; ``tach_pulses_per_rev=None``
    means the tach wheel has the pulses per revolution the configuration says.
    """

    true_parameters: RigParameters | None = None
    sensors: SimulatedSensors = field(default_factory=SimulatedSensors)
    drive: DriveParameters = field(default_factory=DriveParameters)
    wiring: Mapping[str, str] = field(default_factory=lambda: DEFAULT_WIRING)
    tach_pulses_per_rev: float | None = None

    def parameters(self) -> RigParameters:
        if self.true_parameters is not None:
            return self.true_parameters
        return default_true_parameters()


class RigSignals:
    """Turns the model's motion at the sample times into clean volts (before noise and ADC) for a
    given list of inputs, and a tach's measured pulse frequency. One instance per run."""

    def __init__(
        self,
        rig: VirtualRig,
        analog_inputs: tuple[str, ...],
        counter: str | None,
        *,
        sample_rate_hz: float,
        setpoint_volts_per_rpm: float,
        tach_pulses_per_rev: float = 1.0,
        tach_min_frequency_hz: float = 1.0,
        relay_timeout_s: float | None = None,
    ) -> None:
        self.rig = rig
        self.parameters = rig.parameters()
        self.model = LiveModel(self.parameters)
        self.drive = DriveModel(rig.drive, setpoint_volts_per_rpm)
        n_dampers = len(self.parameters.dampers)
        known = {"lvdt_x", "lvdt_y", "spring_right", "spring_left", "speed_monitor", "tach"}
        known |= {f"damper_{j}" for j in range(n_dampers)} | LOOPBACK_SIGNALS
        for physical, signal in rig.wiring.items():
            if signal not in known:
                raise DaqConfigurationError(
                    f"virtual rig wiring: {physical} is wired to {signal!r}, which this rig does "
                    f"not have ({n_dampers} dampers; signals are {', '.join(sorted(known))})"
                )
        self._signals = tuple(rig.wiring.get(physical) for physical in analog_inputs)
        self._tach = counter is not None and rig.wiring.get(counter) == "tach"
        wired = rig.wiring.get(counter) if counter is not None else None
        self._pulse_source = wired if wired in LOOPBACK_SIGNALS else None
        # The missing-pulse relay in the enable circuit (None: no heartbeat, enable wired
        # straight): open until the first pulse, and again once none came for its timeout.
        self._relay_timeout_s = relay_timeout_s
        self._relay_closed = relay_timeout_s is None
        self._last_beat_s = 0.0
        self._enable_line = False
        self._setpoint_v = 0.0
        self._test_volts: dict[str, float] = {}
        # Per counter output: (frequency in Hz, time it started in s).
        self._pulse_trains: dict[str, tuple[float, float]] = {}
        self._pulses_per_rev = rig.tach_pulses_per_rev or tach_pulses_per_rev
        self._rate = sample_rate_hz
        # The physics is integrated at >= 10 kS/s and interpolated between (sim/model.py); the
        # sensors' noise and the ADC act on every sample.
        self._model_every = output_every_for(sample_rate_hz)
        self._decoder = TachDecoder(sample_rate_hz, tach_min_frequency_hz)

    @property
    def noise_v(self) -> FloatArray:
        """Per-row noise (V) of the analog inputs, a column for broadcasting."""
        s = self.rig.sensors
        table = {
            "lvdt_x": s.lvdt_noise_v,
            "lvdt_y": s.lvdt_noise_v,
            "speed_monitor": s.monitor_noise_v,
        }
        rows = [
            table.get(sig, s.load_cell_noise_v) if sig is not None else s.floating_input_noise_v
            for sig in self._signals
        ]
        return np.array(rows, dtype=np.float64)[:, None]

    def command(self, time_s: float, setpoint_v: float, enabled: bool) -> None:
        self._relay_dropout(time_s)
        self._setpoint_v, self._enable_line = setpoint_v, enabled
        self.drive.command(time_s, setpoint_v=setpoint_v, enabled=enabled and self._relay_closed)

    def heartbeat(self, time_s: float) -> None:
        """A heartbeat edge at ``time_s``: the relay (re)closes and holds for its timeout."""
        if self._relay_timeout_s is None:
            return
        self._relay_dropout(time_s)
        self._last_beat_s = time_s
        if not self._relay_closed:
            self._relay_closed = True
            if self._enable_line:
                self.drive.command(time_s, setpoint_v=self._setpoint_v, enabled=True)

    @property
    def relay_closed(self) -> bool:
        """Whether the drive's enable circuit is closed (always, without a heartbeat)."""
        return self._relay_closed

    def _relay_dropout(self, until_s: float) -> None:
        """The relay opening, if its timeout ran out before ``until_s``: the drive sees its
        enable drop then, whatever the DO line still says."""
        if self._relay_timeout_s is None or not self._relay_closed:
            return
        dropout_s = self._last_beat_s + self._relay_timeout_s
        if dropout_s <= until_s:
            self._relay_closed = False
            self.drive.command(dropout_s, setpoint_v=self._setpoint_v, enabled=False)

    def set_test_voltage(self, output: str, volts: float) -> None:
        """What an analog output wired back to an input writes (a loopback test)."""
        self._test_volts[output] = float(volts)

    def set_pulse_train(self, counter: str, frequency_hz: float | None, time_s: float) -> None:
        """A counter output generating ``frequency_hz`` from ``time_s`` on (None: stopped)."""
        if frequency_hz is None:
            self._pulse_trains.pop(counter, None)
        else:
            self._pulse_trains[counter] = (float(frequency_hz), float(time_s))

    def produce(self, first_index: int, out: FloatArray) -> FloatArray | None:
        """Fill ``out`` (analog inputs × samples) with clean volts at samples ``first_index …``;
        return the tach row (Hz) when a tach is wired to the configured counter, else None."""
        times_s = (first_index + np.arange(out.shape[1], dtype=np.float64)) / self._rate
        if times_s.size:
            self._relay_dropout(float(times_s[-1]))
        omega = self.drive.omega_at(times_s)
        trace = self.model.advance(times_s, omega, output_every=self._model_every)
        s = self.rig.sensors
        springs: FloatArray | None = None
        dampers: FloatArray | None = None
        for row, signal in enumerate(self._signals):
            if signal is None:
                out[row] = 0.0
            elif signal == "lvdt_x":
                out[row] = s.lvdt_volts(trace.x_m)
            elif signal == "lvdt_y":
                out[row] = s.lvdt_volts(trace.y_m)
            elif signal in ("spring_right", "spring_left"):
                if springs is None:
                    springs = trace.spring_forces_n
                out[row] = s.spring_cell_volts(springs[0 if signal == "spring_right" else 1])
            elif signal == "speed_monitor":
                out[row] = rad_s_to_rpm(omega) * self.rig.drive.monitor_volts_per_rpm
            elif signal.startswith("damper_"):
                if dampers is None:
                    dampers = trace.damper_forces_n
                out[row] = s.damper_cell_volts(dampers[int(signal.removeprefix("damper_"))])
            elif signal in self._test_volts:
                out[row] = self._test_volts[signal]
            else:  # a pulse train on an AI, an output never written: 0 V
                out[row] = 0.0
        if self._pulse_source is not None:
            return self._pulse_row(first_index, times_s)
        return self._tach_row(first_index, trace.phase_rad) if self._tach else None

    def _pulse_row(self, first_index: int, times_s: FloatArray) -> FloatArray:
        """A counter counting another counter's pulse train, decoded like a tach."""
        train = self._pulse_trains.get(self._pulse_source or "")
        if train is None:
            counts = np.zeros(times_s.shape[0], dtype=np.uint32)
        else:
            frequency_hz, start_s = train
            # A rising edge at the start of every period, the first one at the start.
            elapsed = np.maximum(times_s - start_s, -1.0)
            pulses = np.where(elapsed >= 0, np.floor(elapsed * frequency_hz + 1e-9) + 1, 0)
            counts = (pulses.astype(np.int64) % (1 << 32)).astype(np.uint32)
        return self._decoder.frequency(counts, first_index, np.empty(counts.shape[0]))

    def _tach_row(self, first_index: int, phase_rad: FloatArray) -> FloatArray:
        """What the counter latches (the pulse count of the tach wheel at each sample), decoded
        into a frequency exactly as the real card's counts are."""
        pulses = np.floor(phase_rad * (self._pulses_per_rev / (2.0 * math.pi))).astype(np.int64)
        counts = (pulses % (1 << 32)).astype(np.uint32)
        return self._decoder.frequency(counts, first_index, np.empty(counts.shape[0]))
