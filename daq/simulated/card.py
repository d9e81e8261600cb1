"""A simulated NI USB-6251 wired to the virtual rig: the backend of every test and demo.

It behaves like the real card seen through ``BlockSource``: blocks in order on one sample clock,
16-bit quantised volts, a finite buffer that overflows when the consumer falls behind (real-time
mode), drain before stop, outputs that drive the virtual motor. Samples are produced when read, a
block at a time (vectorised noise and quantisation, the model advanced once per block), so the
card needs no thread of its own.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from daq.block import Block
from daq.buffering import buffer_size_for
from daq.clock import Clock, SystemClock
from daq.config import AcquisitionConfig
from daq.device_spec import USB_6251, DeviceSpec
from daq.errors import (
    DaqConfigurationError,
    DaqError,
    DaqOverflowError,
    DaqTimeoutError,
    DeviceLostError,
)
from daq.faults import FaultPlan
from daq.sensors import FloatArray, quantise
from daq.simulated.loopback import SimulatedLoopback
from daq.simulated.virtual_rig import RigSignals, VirtualRig
from daq.validation import validate


class SimulatedCard:
    """A ``BlockSource`` for the simulated USB-6251; its outputs are ``card.outputs``.

    ``realtime=True`` paces blocks by ``clock`` (a block is returned once the clock has passed its
    last sample) and raises DaqOverflowError, as DAQmx -200279, when the consumer leaves more
    unread samples than the buffer holds. ``realtime=False`` delivers as fast as it is read
    (tests, offline runs); there is then nothing "in the buffer" to drain. The same ``seed`` gives
    the same samples in both modes.
    """

    def __init__(
        self,
        config: AcquisitionConfig,
        *,
        rig: VirtualRig | None = None,
        clock: Clock | None = None,
        realtime: bool = True,
        seed: int = 0,
        faults: FaultPlan | None = None,
        spec: DeviceSpec = USB_6251,
    ) -> None:
        validate(config, spec)
        self.config = config
        self.rig = rig if rig is not None else VirtualRig()
        self.spec = spec
        self.clock: Clock = clock if clock is not None else SystemClock()
        self._realtime = realtime
        self.seed = seed
        self.faults = faults if faults is not None else FaultPlan()
        self._rate = float(config.sample_rate_hz)
        self._block = config.samples_per_block
        self.buffer_size = buffer_size_for(self._rate, self._block)
        self._total = config.samples_per_channel
        analog = config.analog_channels
        speed = config.speed_input
        setpoint = config.speed_setpoint
        self._signals = RigSignals(
            self.rig,
            tuple(channel.physical_channel for channel in analog),
            speed.counter if speed is not None and speed.kind == "tach" else None,
            sample_rate_hz=self._rate,
            setpoint_volts_per_rpm=setpoint.volts_per_rpm if setpoint is not None else 0.01,
            tach_pulses_per_rev=speed.pulses_per_rev if speed is not None else 1.0,
            tach_min_frequency_hz=speed.min_frequency_hz if speed is not None else 1.0,
            relay_timeout_s=config.heartbeat.relay_timeout_s if config.heartbeat else None,
        )
        self._ranges = np.array([c.range_v for c in analog], dtype=np.float64)[:, None]
        self._noise = self._signals.noise_v
        self._n_analog = len(analog)
        self._rng = np.random.default_rng(seed)
        self._state = "configured"
        self._failure: DaqError | None = None
        self._next_index = 0
        self._t0 = 0.0
        self._drained: list[Block] | None = None
        self._drain_end: int | None = None
        self._unread_high_water = 0
        self._last_read_s: float | None = None
        self._longest_read_gap_s = 0.0
        self.outputs = SimulatedOutputs(self, config)

    # -- BlockSource ------------------------------------------------------------------------

    @property
    def channel_names(self) -> tuple[str, ...]:
        return self.config.channel_names

    @property
    def sample_rate_hz(self) -> float:
        return self._rate

    @property
    def description(self) -> str:
        mode = "real time" if self.realtime else "as fast as possible"
        return f"simulated NI {self.spec.product_type} (seed {self.seed}, {mode})"

    @property
    def simulated(self) -> bool:
        return True

    @property
    def signals(self) -> RigSignals:
        """The virtual rig's signals this card reads (its loopback outputs act on them)."""
        return self._signals

    def loopback(self) -> SimulatedLoopback:
        """Outputs for a loopback self-test, wired back by the virtual rig's wiring."""
        return SimulatedLoopback(self.spec, self._signals, self.output_time_s)

    @property
    def realtime(self) -> bool:
        return self._realtime

    @property
    def device_lost(self) -> bool:
        return isinstance(self._failure, DeviceLostError)

    def start(self) -> None:
        if self._state != "configured":
            raise RuntimeError(f"the simulated card cannot start: it is {self._state}")
        self._t0 = self.clock.now()
        self._state = "running"

    def output_time_s(self) -> float:
        """When an output written now acts, on the sample clock: in real time, the clock's
        present; as fast as possible, the start of the next block (there is no "present")."""
        next_sample_s = self._next_index / self._rate
        if self.realtime and self._state == "running":
            return max(self.clock.now() - self._t0, next_sample_s)
        return next_sample_s

    @property
    def stopped(self) -> bool:
        return self._state == "stopped"

    @property
    def unread_high_water(self) -> int:
        """The most samples per channel the buffer held unread at a read, in real time: how near
        the consumer came to an overflow (at ``buffer_size``)."""
        return self._unread_high_water

    @property
    def longest_read_gap_s(self) -> float:
        """The longest time on the card's clock between one read's return and the next read,
        in real time: the consumer's longest stall."""
        return self._longest_read_gap_s

    def read_block(self, timeout_s: float = 1.0) -> Block | None:
        if self._state != "running":
            raise RuntimeError(f"read_block on a card that is {self._state}")
        if self._failure is not None:
            raise self._failure
        if self._total is not None and self._next_index >= self._total:
            return None
        first = self._next_index
        end = first + self._block if self._total is None else min(first + self._block, self._total)
        self._strike_faults(end, timeout_s)
        if self.realtime:
            now = self.clock.now()
            if self._last_read_s is not None:
                self._longest_read_gap_s = max(self._longest_read_gap_s, now - self._last_read_s)
            self._check_overflow(now)
            deadline = self._t0 + end / self._rate
            if deadline - now > timeout_s:
                self.clock.sleep_until(now + timeout_s)
                raise DaqTimeoutError(
                    f"no block within {timeout_s:g} s: the next one completes at sample {end}, "
                    f"{deadline - now:.3f} s from now"
                )
            self.clock.sleep_until(deadline)
            block = self._produce(first, end)
            self._last_read_s = self.clock.now()
            return block
        return self._produce(first, end)

    def drain(self) -> list[Block]:
        """In real time: every sample acquired but not read yet, as blocks (the last one may be
        short). After ``stop()``: what stop drained. Raises DaqOverflowError if they were lost."""
        if self._drained is not None:
            drained, self._drained = self._drained, []
            return drained
        if self._state != "running" or self._failure is not None or not self.realtime:
            return []
        now = self.clock.now()
        self._check_overflow(now)
        # Like the real card, a drain takes what was acquired when it was first called: the
        # caller repeats it until it is empty, and that ends even while the clock runs on.
        if self._drain_end is None:
            self._drain_end = self._acquired(now)
        acquired = self._drain_end
        blocks: list[Block] = []
        while self._next_index < acquired:
            first = self._next_index
            end = min(first + self._block, acquired)
            if self._fault_at(end) is not None:
                break
            blocks.append(self._produce(first, end))
        return blocks

    def stop(self) -> None:
        """Drain (kept for ``drain()``), stop acquiring, then put the outputs in the safe state."""
        try:
            if self._state == "running" and self._drained is None:
                try:
                    self._drained = self.drain()
                except DaqError:
                    self._drained = []
            self._state = "stopped"
        finally:
            self.outputs.safe_state()

    # -- internals --------------------------------------------------------------------------

    def _acquired(self, now: float) -> int:
        acquired = math.floor((now - self._t0) * self._rate + 1e-9)
        return acquired if self._total is None else min(acquired, self._total)

    def _check_overflow(self, now: float) -> None:
        unread = self._acquired(now) - self._next_index
        self._unread_high_water = max(self._unread_high_water, unread)
        if unread > self.buffer_size:
            self._failure = DaqOverflowError(
                f"samples lost: {unread} unread samples per channel exceed the "
                f"{self.buffer_size}-sample buffer; sample {self._next_index} was overwritten "
                "(the consumer did not keep up; as DAQmx error -200279)",
                first_lost_index=self._next_index,
            )
            raise self._failure

    def _fault_at(self, end: int) -> str | None:
        plan = self.faults
        for kind, limit in (
            ("device_lost", plan.device_lost_after_samples),
            ("overflow", plan.overflow_after_samples),
            ("stall", plan.stall_after_samples),
        ):
            if limit is not None and end > limit:
                return kind
        return None

    def _strike_faults(self, end: int, timeout_s: float) -> None:
        kind = self._fault_at(end)
        if kind == "device_lost":
            self._failure = DeviceLostError(
                f"simulated {self.spec.product_type} lost at sample {self._next_index} "
                "(injected fault; as DAQmx error -50405)"
            )
            raise self._failure
        if kind == "overflow":
            self._failure = DaqOverflowError(
                f"samples lost from sample {self._next_index} (injected fault; as DAQmx error "
                "-200279)",
                first_lost_index=self._next_index,
            )
            raise self._failure
        if kind == "stall":
            self.clock.sleep_until(self.clock.now() + timeout_s)
            raise DaqTimeoutError(
                f"no block within {timeout_s:g} s: the simulated card stalled at sample "
                f"{self._next_index} (injected fault)"
            )

    def _produce(self, first: int, end: int) -> Block:
        n = end - first
        for time_s, setpoint_v, enabled, beat in self.outputs.take_commands():
            if beat:
                self._signals.heartbeat(time_s)
            else:
                self._signals.command(time_s, setpoint_v, enabled)
        rows = self._n_analog + (1 if self.config.has_tach else 0)
        volts = np.empty((rows, n), dtype=np.float64)
        analog = volts[: self._n_analog]
        tach = self._signals.produce(first, analog)
        noise = self._rng.standard_normal((self._n_analog, n))
        noise *= self._noise
        analog += noise
        self._quantise(analog)
        if self.config.has_tach:
            volts[-1] = tach if tach is not None else 0.0
        self._next_index = end
        return Block(first, self._rate, self.channel_names, volts)

    def _quantise(self, analog: FloatArray) -> None:
        quantise(analog, self._ranges, self.spec.ai_resolution_bits)


class SimulatedOutputs:
    """The simulated card's AO speed setpoint and DO drive enable, driving the virtual motor.

    Safe to call from any thread. In real time a write acts at the clock's present, as on the
    real card; as fast as possible, at the start of the next block. After ``stop()`` (or a lost
    card) writes raise, as the real card's closed tasks do; ``safe_state`` never raises.
    """

    def __init__(self, card: SimulatedCard, config: AcquisitionConfig) -> None:
        self._card = card
        self._setpoint = config.speed_setpoint
        self._enable = config.drive_enable
        self._heartbeat = config.heartbeat
        self._lock = threading.Lock()
        self._setpoint_v = 0.0
        self._enabled = False
        self._beats = 0
        self._commands: list[tuple[float, float, bool, bool]] = []

    def take_commands(self) -> list[tuple[float, float, bool, bool]]:
        """The (time, setpoint volts, enabled, heartbeat edge) writes since the last call, in
        order."""
        with self._lock:
            commands, self._commands = self._commands, []
        return commands

    def set_speed_setpoint_rpm(self, rpm: float) -> None:
        if self._setpoint is None:
            raise DaqConfigurationError("speed_setpoint: no AO speed setpoint is configured")
        volts = self._setpoint.volts_for(rpm)
        self._check_writable()
        self._write(volts, self._enabled)

    def set_drive_enable(self, enabled: bool) -> None:
        if self._enable is None:
            raise DaqConfigurationError("drive_enable: no DO enable line is configured")
        self._check_writable()
        self._write(self._setpoint_v, bool(enabled))

    def heartbeat(self) -> None:
        if self._heartbeat is None:
            return
        self._check_writable()
        time_s = self._card.output_time_s()
        with self._lock:
            self._beats += 1
            self._commands.append((time_s, self._setpoint_v, self._enabled, True))

    @property
    def heartbeats(self) -> int:
        """Heartbeat edges written so far."""
        with self._lock:
            return self._beats

    def safe_state(self) -> None:
        # Written even to a lost simulated card, so the virtual drive sees its inputs drop. A
        # real USB-6251 that is lost keeps its last outputs (its own supply holds them): there
        # only the heartbeat relay stops the drive (docs/hardware.md).
        self._write(0.0, False)

    @property
    def setpoint_v(self) -> float:
        with self._lock:
            return self._setpoint_v

    @property
    def enabled(self) -> bool:
        with self._lock:
            return self._enabled

    def _write(self, setpoint_v: float, enabled: bool) -> None:
        time_s = self._card.output_time_s()
        with self._lock:
            self._setpoint_v, self._enabled = setpoint_v, enabled
            self._commands.append((time_s, setpoint_v, enabled, False))

    def _check_writable(self) -> None:
        if self._card.device_lost:
            raise DeviceLostError(f"simulated {self._card.spec.product_type} is lost")
        if self._card.stopped:
            raise DaqError("simulated card outputs are closed: the card was stopped")
