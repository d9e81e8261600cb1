"""The real NI card through nidaqmx: the one module of the project that imports ``nidaqmx``.

The import is lazy (inside functions), so the project runs on a machine without the NI-DAQmx
driver; anything that needs the driver raises DriverMissingError saying how to get it.

Acquisition follows nidaqmx-python's and labscript's pattern: continuous hardware-timed AI, an
every-N-samples callback on the driver's thread that reads exactly N samples with
``read_many_sample`` into a (channels × N) float64 array allocated for that block and queues the
block (never waits, catches everything, returns 0), a buffer that holds a whole number of
blocks, and a drain of what is left before stopping. The AI read has timeout 0 (the event says
the N samples are there); with a tach, the counts latched on the same clock edges come by their
own transfer and may trail: the callback reads only the counts that have arrived, and a block is
queued once its counts are complete (on a later event, or in the drain, which may wait).
"""

from __future__ import annotations

import collections
import contextlib
import math
import os
import threading
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
import numpy.typing as npt

from daq.block import Block, FloatArray
from daq.buffering import buffer_size_for
from daq.config import AcquisitionConfig
from daq.device_spec import USB_6251, DeviceSpec, spec_from_device
from daq.errors import (
    DaqConfigurationError,
    DaqError,
    DaqOverflowError,
    DaqTimeoutError,
    DeviceInUseError,
    DeviceLostError,
    DriverMissingError,
)
from daq.tach import TachDecoder

DRIVER_HELP = (
    "the NI-DAQmx driver is not installed. Get it from https://www.ni.com/en/support/downloads/"
    "drivers/download.ni-daq-mx.html (Windows, or NI's Linux repository), or on a supported "
    "Linux run `python -m nidaqmx installdriver`. The simulated card (device 'sim') works "
    "without it."
)

DRIVER_SWITCH = "HWM_NI_DRIVER"
"""``HWM_NI_DRIVER=absent`` makes this process behave as if the NI-DAQmx driver were not
installed: the test suite sets it, so no default test (nor a program it starts) can reach a real
card on the rig's PC."""

# Samples lost: the buffer overwritten (-200279), the FIFO overflowed (-200361, -200010), the
# counter's data overwritten (-200141), the driver unable to keep up over USB (-200714, -50410).
OVERFLOW_CODES = frozenset({-200279, -200361, -200141, -200010, -200714, -50410})
# The device gone: unplugged, powered off, or no longer answering on USB (also mid-route).
DEVICE_LOST_CODES = frozenset(
    {-201003, -200045, -50808, -201190, -200324, -50405, -88709, -89130, -50300}
)
# Another program holds the device's resources (an NI MAX test panel, LabVIEW, another hwm).
DEVICE_IN_USE_CODES = frozenset({-50103, -200022})
TIMEOUT_CODES = frozenset({-200284})


def import_nidaqmx() -> ModuleType:
    """The nidaqmx package with the submodules this backend uses; DriverMissingError without it
    (or when ``HWM_NI_DRIVER=absent`` switches the driver off for this process)."""
    if os.environ.get(DRIVER_SWITCH, "").strip().lower() == "absent":
        raise DriverMissingError(
            f"the NI-DAQmx driver is switched off in this process ({DRIVER_SWITCH}=absent, as "
            "the test suite sets it so that nothing reaches a real card); unset it to use an "
            "NI device. The simulated card (device 'sim') works without it."
        )
    try:
        import nidaqmx
        import nidaqmx.constants
        import nidaqmx.errors
        import nidaqmx.stream_readers
        import nidaqmx.stream_writers
        import nidaqmx.system
    except ImportError as error:
        raise DriverMissingError(
            f"the nidaqmx Python package is missing ({error}): `pip install nidaqmx`; if "
            + DRIVER_HELP
        ) from error
    return nidaqmx


def map_daqmx_error(error: BaseException, context: str) -> DaqError:
    """The typed error the session acts on for whatever nidaqmx (or the callback) raised."""
    if isinstance(error, DaqError):
        return error
    # Only nidaqmx raises what is mapped here, so the package is there (the switch is not asked:
    # it decides whether the driver is reached, not how its errors read).
    import nidaqmx.errors

    if isinstance(error, nidaqmx.errors.DaqNotFoundError | nidaqmx.errors.DaqNotSupportedError):
        return DriverMissingError(f"{context}: {DRIVER_HELP}")
    code = getattr(error, "error_code", None)
    first_line = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
    if not code:
        return DaqError(f"{context}: {error!r}")
    return error_for_code(int(code), f"{context}: {first_line}")


def error_for_code(code: int, message: str) -> DaqError:
    """The typed error for a DAQmx status ``code`` (a done event's status has no exception)."""
    text = f"{message} (DAQmx error {code})"
    if code in OVERFLOW_CODES:
        return DaqOverflowError(text)
    if code in DEVICE_LOST_CODES:
        return DeviceLostError(text)
    if code in DEVICE_IN_USE_CODES:
        return DeviceInUseError(
            f"{text}: the device is in use by another program (an NI MAX test panel, LabVIEW, "
            "another hwm); close it and try again"
        )
    if code in TIMEOUT_CODES:
        return DaqTimeoutError(text)
    return DaqError(text)


def daqmx_error_name(code: int) -> str:
    """DAQmx's name for a status code ("SAMPLES_NO_LONGER_AVAILABLE"), or the number."""
    try:
        from nidaqmx.error_codes import DAQmxErrors

        return str(DAQmxErrors(code).name)
    except Exception:  # an unknown code (a newer driver) is still reported, by its number
        return f"status {code}"


@dataclass(frozen=True, slots=True)
class NiDeviceInfo:
    name: str
    product_type: str
    serial_number: int | None
    is_simulated: bool


def list_ni_devices() -> list[NiDeviceInfo]:
    """The NI devices the driver knows; DriverMissingError when there is no driver."""
    nidaqmx = import_nidaqmx()
    try:
        devices = list(nidaqmx.system.System.local().devices)
        infos = []
        for device in devices:
            try:
                serial: int | None = int(device.serial_num)
            except Exception:  # a simulated or network device may not tell its serial
                serial = None
            infos.append(
                NiDeviceInfo(
                    name=str(device.name),
                    product_type=str(device.product_type),
                    serial_number=serial,
                    is_simulated=bool(device.is_simulated),
                )
            )
        return infos
    except Exception as error:
        mapped = map_daqmx_error(error, "listing NI devices")
        if isinstance(mapped, DriverMissingError):
            raise DriverMissingError(DRIVER_HELP) from error  # the whole message, no context
        raise mapped from error


def read_device_spec(device_name: str, fallback: DeviceSpec = USB_6251) -> DeviceSpec:
    """The limits the real device reports (``ai_max_multi_chan_rate``, ``ai_voltage_rngs``, …),
    each field the driver cannot tell taken from ``fallback``."""
    nidaqmx = import_nidaqmx()
    try:
        device = nidaqmx.system.Device(device_name)
        if device_name not in nidaqmx.system.System.local().devices.device_names:
            raise DaqConfigurationError(f"device: no NI device named {device_name!r}")
    except DaqError:
        raise
    except Exception as error:
        raise map_daqmx_error(error, f"reading the limits of {device_name}") from error
    return spec_from_device(device, fallback)


class NidaqmxCard:
    """A ``BlockSource`` on a real NI card. Configured (tasks created) on construction, so a
    configuration the driver rejects fails before anything starts; ``card.outputs`` drives the
    AO setpoint and DO enable."""

    def __init__(self, config: AcquisitionConfig, device_name: str, spec: DeviceSpec) -> None:
        self.config = config
        self.device_name = device_name
        self.spec = spec
        self._nidaqmx = import_nidaqmx()
        self.requested_rate_hz = float(config.sample_rate_hz)
        self._rate = self.requested_rate_hz  # until the driver says what it runs at
        self._block = config.samples_per_block
        self.buffer_size = buffer_size_for(self._rate, self._block)
        self._n_analog = len(config.analog_channels)
        self._rows = len(config.channel_names)
        self._total = config.samples_per_channel
        # Blocks wait here for the session thread; about 2 s of data, at least 4 blocks, so a
        # short hiccup of the consumer is absorbed and a long one becomes a reported overflow.
        self._max_queued = max(4, math.ceil(2.0 * self._rate / self._block))
        self._queue: collections.deque[Block] = collections.deque()
        self._ready = threading.Condition()
        self._read_lock = threading.Lock()
        self._failure: DaqError | None = None
        self._failure_raised = False
        self._next_index = 0
        self._done = False
        self._draining = False
        self._finished = False  # a finite run's last block is queued
        self._awaiting_counts: collections.deque[tuple[int, FloatArray]] = collections.deque()
        self._counts: npt.NDArray[np.uint32] = np.empty(0, dtype=np.uint32)
        self._state = "configured"
        self._drained: list[Block] | None = None
        self._ai_task: Any = None
        self._ci_task: Any = None
        try:
            self._configure()
            self.outputs = NidaqmxOutputs(self._nidaqmx, config, device_name)
        except BaseException:
            self._close_tasks()
            raise

    # -- configuration ----------------------------------------------------------------------

    def _configure(self) -> None:
        nidaqmx = self._nidaqmx
        constants = nidaqmx.constants
        terminals = {
            "differential": constants.TerminalConfiguration.DIFF,
            "rse": constants.TerminalConfiguration.RSE,
            "nrse": constants.TerminalConfiguration.NRSE,
        }
        dev = self.device_name
        try:
            # Unnamed tasks: DAQmx names them itself, so a task a lost device left behind never
            # collides with the next run's (-200089, a fixed name taken).
            self._ai_task = nidaqmx.Task()
            for channel in self.config.analog_channels:
                # Pass the range and terminal explicitly: DAQmx defaults to ±5 V and to the
                # device's default terminal configuration.
                self._ai_task.ai_channels.add_ai_voltage_chan(
                    f"{dev}/{channel.physical_channel}",
                    name_to_assign_to_channel=channel.name,
                    terminal_config=terminals[channel.terminal],
                    min_val=-channel.range_v,
                    max_val=channel.range_v,
                    units=constants.VoltageUnits.VOLTS,
                )
            # cfg_samp_clk_timing defaults to FINITE: a finite run here is still continuous
            # and stops after the requested count, so every run reads the same way.
            self._ai_task.timing.cfg_samp_clk_timing(
                self._rate,
                sample_mode=constants.AcquisitionType.CONTINUOUS,
                samps_per_chan=self.buffer_size,
            )
            self._ai_task.in_stream.input_buf_size = self.buffer_size
            self._ai_reader = nidaqmx.stream_readers.AnalogMultiChannelReader(
                self._ai_task.in_stream
            )
            speed = self.config.speed_input
            if speed is not None and speed.kind == "tach":
                self._ci_task = nidaqmx.Task()
                # Buffered edge counting latched on the AI sample clock: the counts share the AI
                # time base and are decoded into a frequency (daq/tach.py explains why not a
                # sample-clocked frequency measurement).
                channel = self._ci_task.ci_channels.add_ci_count_edges_chan(
                    f"{dev}/{speed.counter}",
                    name_to_assign_to_channel=speed.name,
                    edge=constants.Edge.RISING,
                    initial_count=0,
                    count_direction=constants.CountDirection.COUNT_UP,
                )
                if speed.input_terminal is not None:
                    # The tach wired to another PFI than the counter's default source.
                    channel.ci_count_edges_term = f"/{dev}/{speed.input_terminal}"
                if speed.filter_min_pulse_s is not None:
                    # Pulses shorter than this are noise (a relay's bounce, a VFD's spikes).
                    channel.ci_count_edges_dig_fltr_enable = True
                    channel.ci_count_edges_dig_fltr_min_pulse_width = speed.filter_min_pulse_s
                self._ci_task.timing.cfg_samp_clk_timing(
                    self._rate,
                    source=f"/{dev}/ai/SampleClock",
                    sample_mode=constants.AcquisitionType.CONTINUOUS,
                    samps_per_chan=self.buffer_size,
                )
                self._ci_task.in_stream.input_buf_size = self.buffer_size
                self._ci_reader = nidaqmx.stream_readers.CounterReader(self._ci_task.in_stream)
            # Registered before start(), as DAQmx requires. The done event is how a task that
            # DAQmx stopped in the background (an overflow, a USB unplug) says why: without it
            # the every-N events just stop and the error waits unseen in the task.
            self._ai_task.register_every_n_samples_acquired_into_buffer_event(
                self._block, self._on_samples
            )
            for task, role in ((self._ai_task, "analog inputs"), (self._ci_task, "tach counter")):
                if task is not None:
                    task.register_done_event(self._done_callback(role))
            # Committed now, so a route or resource the device refuses (the tach on the AI
            # clock, a channel a test panel holds) fails here, before the drive is enabled.
            commit = constants.TaskMode.TASK_COMMIT
            self._ai_task.control(commit)
            if self._ci_task is not None:
                self._ci_task.control(commit)
            # DAQmx runs the clock at the timebase over a whole divisor, never below the rate
            # asked (20 MHz on M Series: 3000 S/s runs at 20e6 / 6666 = 3000.30 S/s), known
            # for sure once committed; blocks carry the rate really used, or an hour's
            # recording would be 0.4 s off.
            coerced = float(self._ai_task.timing.samp_clk_rate)
            if math.isfinite(coerced) and coerced > 0:
                self._rate = coerced
            if speed is not None and self._ci_task is not None:
                self._tach = TachDecoder(self._rate, speed.min_frequency_hz)
        except DaqError:
            raise
        except Exception as error:
            mapped = map_daqmx_error(error, f"configuring {dev}")
            if type(mapped) is DaqError:
                raise DaqConfigurationError(str(mapped)) from error
            raise mapped from error

    # -- BlockSource ------------------------------------------------------------------------

    @property
    def channel_names(self) -> tuple[str, ...]:
        return self.config.channel_names

    @property
    def sample_rate_hz(self) -> float:
        return self._rate

    @property
    def description(self) -> str:
        spec = self.spec
        rate = ""
        if self._rate != self.requested_rate_hz:
            rate = f", clock {self._rate:.6g} S/s for the {self.requested_rate_hz:g} asked"
        return (
            f"NI {spec.product_type} {self.device_name} (nidaqmx, limits from {spec.source}{rate})"
        )

    @property
    def simulated(self) -> bool:
        return False

    def loopback(self) -> NidaqmxLoopback:
        """Outputs for a loopback self-test on this card (docs/hardware.md: the wiring)."""
        return NidaqmxLoopback(self.device_name)

    @property
    def realtime(self) -> bool:
        return True

    def output_time_s(self) -> float | None:
        """An output acts when written; the card gives no sample-clock time for "now"."""
        return None

    def start(self) -> None:
        if self._state != "configured":
            raise RuntimeError(f"the card cannot start: it is {self._state}")
        try:
            if self._ci_task is not None:
                # The counter waits for the AI sample clock, so it is armed first.
                self._ci_task.start()
            self._ai_task.start()
        except Exception as error:
            raise map_daqmx_error(error, f"starting {self.device_name}") from error
        self._state = "running"

    def read_block(self, timeout_s: float = 1.0) -> Block | None:
        if self._state != "running":
            raise RuntimeError(f"read_block on a card that is {self._state}")
        with self._ready:
            self._ready.wait_for(
                lambda: bool(self._queue) or self._failure is not None or self._finished,
                timeout_s,
            )
            if self._queue:
                return self._queue.popleft()
            if self._failure is not None:
                self._failure_raised = True
                raise self._failure
            if self._finished:
                return None
        self._raise_why_the_tasks_stopped()
        raise DaqTimeoutError(
            f"no block from {self.device_name} within {timeout_s:g} s (next sample "
            f"{self._next_index})"
        )

    def _raise_why_the_tasks_stopped(self) -> None:
        """On a timeout, the real error if DAQmx stopped a task (its code, not "stalled")."""
        for task, role in ((self._ai_task, "analog inputs"), (self._ci_task, "tach counter")):
            if task is None:
                continue
            try:
                done = bool(task.is_task_done())
            except Exception as error:  # DAQmx reports a task stopped by an error this way
                failure = map_daqmx_error(error, f"the {role} of {self.device_name} stopped")
                self._fail(failure)
                self._failure_raised = True
                raise failure from error
            if done:
                failure = DaqError(
                    f"the {role} of {self.device_name} stopped by themselves at sample "
                    f"{self._next_index} (DAQmx gave no error)"
                )
                self._fail(failure)
                self._failure_raised = True
                raise failure

    def drain(self) -> list[Block]:
        """The queued blocks and the samples still in the driver's buffer, read now; once every
        good block is handed over, a failure no ``read_block`` has raised yet (an overflow
        pending when the run was stopped) is raised, once: a gap is never silent. Call it until
        it returns an empty list."""
        if self._drained is not None:
            drained, self._drained = self._drained, []
        else:
            drained = self._drain_now()
        if not drained:
            self._raise_pending_failure()
        return drained

    def _drain_now(self) -> list[Block]:
        """What is queued and what the driver still holds, as blocks; never raises (a failure
        reading it is stored, for ``drain()`` to raise after the good blocks)."""
        if self._state == "running":
            with self._read_lock:
                # The driver's buffer is read once, by the first drain: the task runs on, and a
                # caller asking until empty must reach the end.
                first = not self._draining
                self._draining = True
                if self._failure is None and first:
                    try:
                        available = 0 if self._done else self._ai_task.in_stream.avail_samp_per_chan
                        if int(available) > 0:
                            self._read_ai(int(available))
                        # On the session thread, stopping: the last counts may be waited for.
                        self._collect_counts(wait_s=max(1.0, 2 * self._block / self._rate))
                    except Exception as error:
                        self._fail(map_daqmx_error(error, f"draining {self.device_name}"))
        with self._ready:
            blocks = list(self._queue)
            self._queue.clear()
        return blocks

    def _raise_pending_failure(self) -> None:
        with self._ready:
            failure = self._failure if not self._failure_raised else None
            self._failure_raised = True
        if failure is not None:
            raise failure

    def stop(self) -> None:
        """Outputs to the safe state first (the drive stops whatever the inputs do next), then
        drain (kept for ``drain()``), stop and release the tasks."""
        self.outputs.safe_state()  # never raises
        try:
            if self._state == "running" and self._drained is None:
                self._drained = self._drain_now()
        finally:
            self._state = "stopped"
            self._close_tasks()
            self.outputs.close()

    # -- the driver's thread ----------------------------------------------------------------

    def _on_samples(
        self, task_handle: object, event_type: int, number_of_samples: int, callback_data: object
    ) -> int:
        # Runs on a DAQmx thread: an exception here would be lost (or kill the driver's
        # thread), so every failure becomes the error the next read_block raises.
        try:
            with self._read_lock:
                if not self._draining and self._failure is None:
                    if not self._done:
                        self._read_ai(int(number_of_samples))
                    self._collect_counts(wait_s=0.0)
        except BaseException as error:  # nothing may escape into the driver
            self._fail(map_daqmx_error(error, f"reading {self.device_name}"))
        return 0

    def _done_callback(self, role: str) -> Any:
        def on_done(task_handle: object, status: int, callback_data: object) -> int:
            # On a DAQmx thread, like the every-N callback: nothing may escape.
            try:
                if status < 0:
                    name = daqmx_error_name(status)
                    self._fail(
                        error_for_code(
                            status,
                            f"the {role} of {self.device_name} were stopped by DAQmx at sample "
                            f"{self._next_index}: {name}",
                        )
                    )
            except BaseException as error:
                self._fail(map_daqmx_error(error, f"the {role} of {self.device_name} stopped"))
            return 0

        return on_done

    def _read_ai(self, n: int) -> None:
        # A fresh array per block: it becomes the Block's data and goes to the consumer, so
        # reusing one buffer would overwrite data still being used downstream.
        data: FloatArray = np.empty((self._rows, n), dtype=np.float64)
        self._ai_reader.read_many_sample(
            data[: self._n_analog], number_of_samples_per_channel=n, timeout=0.0
        )
        first = self._next_index
        if self._total is not None and first + n >= self._total:
            data = data[:, : self._total - first]
            self._done = True
        self._next_index = first + data.shape[1]
        if self._ci_task is None:
            self._deliver(first, data)
        else:
            self._awaiting_counts.append((first, data))

    def _collect_counts(self, wait_s: float) -> None:
        """Complete the blocks waiting for their tach counts. The counts are latched on the same
        clock edges as the AI samples but come by their own transfer and may trail a little:
        ``wait_s=0`` (the driver's thread) reads only what has arrived, the rest completes on
        a later event; the drain waits up to ``wait_s`` for the last ones."""
        if self._ci_task is None:
            if self._done:
                self._finish()
            return
        missing = sum(data.shape[1] for _, data in self._awaiting_counts) - self._counts.size
        if missing > 0:
            if wait_s == 0.0:
                missing = min(missing, int(self._ci_task.in_stream.avail_samp_per_chan))
            if missing > 0:
                counts = np.empty(missing, dtype=np.uint32)
                self._ci_reader.read_many_sample_uint32(
                    counts, number_of_samples_per_channel=missing, timeout=wait_s
                )
                self._counts = np.concatenate((self._counts, counts))
        while self._awaiting_counts and self._counts.size >= self._awaiting_counts[0][1].shape[1]:
            first, data = self._awaiting_counts.popleft()
            n = data.shape[1]
            self._tach.frequency(self._counts[:n], first, data[-1])
            self._counts = self._counts[n:]
            self._deliver(first, data)
        behind = sum(data.shape[1] for _, data in self._awaiting_counts)
        if behind > self.buffer_size:
            raise DaqTimeoutError(
                f"the tach counter on {self.device_name} stopped delivering: its counts are "
                f"{behind} samples behind the analog inputs"
            )
        if self._done and not self._awaiting_counts:
            self._finish()

    def _deliver(self, first: int, data: FloatArray) -> None:
        block = Block(first, self._rate, self.channel_names, data)
        with self._ready:
            if len(self._queue) >= self._max_queued:
                self._failure = DaqOverflowError(
                    f"samples lost: the consumer left {len(self._queue)} blocks unread; samples "
                    f"from {first} were dropped",
                    first_lost_index=first,
                )
            elif block.n_samples:
                self._queue.append(block)
            self._ready.notify_all()

    def _finish(self) -> None:
        with self._ready:
            self._finished = True
            self._ready.notify_all()

    def _fail(self, error: DaqError) -> None:
        with self._ready:
            if self._failure is None:
                if isinstance(error, DaqOverflowError) and error.first_lost_index is None:
                    error.first_lost_index = self._next_index
                self._failure = error
            self._ready.notify_all()

    def _close_tasks(self) -> None:
        for task in (self._ai_task, self._ci_task):
            if task is None:
                continue
            for action in (task.stop, task.close):
                # Releasing a lost device fails; the run is over anyway.
                with contextlib.suppress(Exception):
                    action()
        self._ai_task = self._ci_task = None


class NidaqmxOutputs:
    """AO speed setpoint and DO drive enable on the real card, each an on-demand task."""

    def __init__(self, nidaqmx: ModuleType, config: AcquisitionConfig, device_name: str) -> None:
        self._setpoint = config.speed_setpoint
        self._enable_line = config.drive_enable
        self._heartbeat = config.heartbeat
        self._device = device_name
        self._lock = threading.Lock()
        self._ao_task: Any = None
        self._do_task: Any = None
        self._beat_task: Any = None
        self._beat_level = False
        self._closed = False
        constants = nidaqmx.constants
        try:
            if self._setpoint is not None:
                self._ao_task = nidaqmx.Task()
                self._ao_task.ao_channels.add_ao_voltage_chan(
                    f"{device_name}/{self._setpoint.physical_channel}",
                    min_val=0.0,
                    max_val=self._setpoint.max_volts,
                    units=constants.VoltageUnits.VOLTS,
                )
                # Committed (its line reserved) now, so a test panel holding it fails here.
                self._ao_task.control(constants.TaskMode.TASK_COMMIT)
                self._ao_writer = nidaqmx.stream_writers.AnalogSingleChannelWriter(
                    self._ao_task.out_stream, auto_start=True
                )
            if self._enable_line is not None:
                self._do_task = nidaqmx.Task()
                self._do_task.do_channels.add_do_chan(
                    f"{device_name}/{self._enable_line.line}",
                    line_grouping=constants.LineGrouping.CHAN_PER_LINE,
                )
                self._do_task.control(constants.TaskMode.TASK_COMMIT)
                self._do_writer = nidaqmx.stream_writers.DigitalSingleChannelWriter(
                    self._do_task.out_stream, auto_start=True
                )
            if self._heartbeat is not None:
                self._beat_task = nidaqmx.Task()
                self._beat_task.do_channels.add_do_chan(
                    f"{device_name}/{self._heartbeat.line}",
                    line_grouping=constants.LineGrouping.CHAN_PER_LINE,
                )
                self._beat_task.control(constants.TaskMode.TASK_COMMIT)
                self._beat_writer = nidaqmx.stream_writers.DigitalSingleChannelWriter(
                    self._beat_task.out_stream, auto_start=True
                )
        except Exception as error:
            self.close()
            mapped = map_daqmx_error(error, f"configuring the outputs of {device_name}")
            if type(mapped) is DaqError:
                raise DaqConfigurationError(str(mapped)) from error
            raise mapped from error
        self.safe_state()

    def set_speed_setpoint_rpm(self, rpm: float) -> None:
        if self._setpoint is None:
            raise DaqConfigurationError("speed_setpoint: no AO speed setpoint is configured")
        volts = self._setpoint.volts_for(rpm)
        self._write(lambda: self._ao_writer.write_one_sample(volts), "writing the setpoint")

    def set_drive_enable(self, enabled: bool) -> None:
        if self._enable_line is None:
            raise DaqConfigurationError("drive_enable: no DO enable line is configured")
        self._write(
            lambda: self._do_writer.write_one_sample_one_line(bool(enabled)), "writing the enable"
        )

    def heartbeat(self) -> None:
        if self._beat_task is None:
            return
        level = not self._beat_level
        self._write(lambda: self._beat_writer.write_one_sample_one_line(level), "the heartbeat")
        self._beat_level = level

    def safe_state(self) -> None:
        """Enable off first (the drive stops driving), then setpoint 0 V, then the heartbeat
        low (its pulses stop, so the relay opens too); never raises."""
        if self._do_task is not None:
            # A lost card cannot be written, and it does not drop its outputs by itself: a
            # USB-6251 on its own supply keeps its last AO and DO values until it is reset. Only
            # the heartbeat relay stops the drive then (docs/hardware.md).
            with contextlib.suppress(Exception):
                self._write(lambda: self._do_writer.write_one_sample_one_line(False), "")
        if self._ao_task is not None:
            with contextlib.suppress(Exception):
                self._write(lambda: self._ao_writer.write_one_sample(0.0), "")
        if self._beat_task is not None:
            with contextlib.suppress(Exception):
                self._write(lambda: self._beat_writer.write_one_sample_one_line(False), "")
                self._beat_level = False

    def close(self) -> None:
        with self._lock:
            self._closed = True
            for task in (self._ao_task, self._do_task, self._beat_task):
                if task is None:
                    continue
                with contextlib.suppress(Exception):
                    task.close()

    def _write(self, write: Any, what: str) -> None:
        with self._lock:
            if self._closed:
                raise DaqError(f"{self._device} outputs are closed: the card was stopped")
            try:
                write()
            except Exception as error:
                raise map_daqmx_error(error, f"{what} on {self._device}") from error


def nidaqmx_version() -> str:
    """The installed nidaqmx package's version, without asking the driver."""
    from importlib import metadata

    try:
        return metadata.version("nidaqmx")
    except metadata.PackageNotFoundError:
        return "not installed"


def ni_versions() -> tuple[str, str]:
    """(the nidaqmx package's version, the NI-DAQmx driver's "major.minor.update")."""
    nidaqmx = import_nidaqmx()
    try:
        version = nidaqmx.system.System.local().driver_version
        driver = f"{version.major_version}.{version.minor_version}.{version.update_version}"
    except Exception as error:
        mapped = map_daqmx_error(error, "reading the NI-DAQmx driver's version")
        if isinstance(mapped, DriverMissingError):
            raise DriverMissingError(DRIVER_HELP) from error
        raise mapped from error
    return str(getattr(nidaqmx, "__version__", "unknown")), driver


def ni_self_test(device_name: str) -> None:
    """The device's own self-test (as NI MAX's "Self-Test"); raises the typed error it reports."""
    nidaqmx = import_nidaqmx()
    try:
        nidaqmx.system.Device(device_name).self_test_device()
    except Exception as error:
        raise map_daqmx_error(error, f"the self-test of {device_name}") from error


class NidaqmxLoopback:
    """``LoopbackOutputs`` on the real card: a counter's pulse train and an analog output, each
    its own unnamed task, released by ``close`` (the voltage back to 0 V first)."""

    def __init__(self, device_name: str) -> None:
        self._nidaqmx = import_nidaqmx()
        self._device = device_name
        self._pulse_tasks: list[Any] = []
        self._voltage_tasks: list[tuple[Any, Any]] = []

    def start_pulse_train(self, counter: str, frequency_hz: float) -> float:
        constants = self._nidaqmx.constants
        task = self._nidaqmx.Task()
        self._pulse_tasks.append(task)
        try:
            channel = task.co_channels.add_co_pulse_chan_freq(
                f"{self._device}/{counter}",
                units=constants.FrequencyUnits.HZ,
                idle_state=constants.Level.LOW,
                initial_delay=0.0,
                freq=frequency_hz,
                duty_cycle=0.5,
            )
            task.timing.cfg_implicit_timing(sample_mode=constants.AcquisitionType.CONTINUOUS)
            task.control(constants.TaskMode.TASK_COMMIT)
            generated = float(channel.co_pulse_freq)  # whole ticks of the counter's timebase
            task.start()
        except Exception as error:
            raise map_daqmx_error(error, f"starting a pulse train on {counter}") from error
        return generated

    def write_voltage(self, physical_channel: str, volts: float) -> None:
        try:
            task = self._nidaqmx.Task()
            task.ao_channels.add_ao_voltage_chan(
                f"{self._device}/{physical_channel}",
                min_val=-10.0,
                max_val=10.0,
                units=self._nidaqmx.constants.VoltageUnits.VOLTS,
            )
            writer = self._nidaqmx.stream_writers.AnalogSingleChannelWriter(
                task.out_stream, auto_start=True
            )
            self._voltage_tasks.append((task, writer))
            writer.write_one_sample(float(volts))
        except Exception as error:
            raise map_daqmx_error(error, f"writing {volts:g} V on {physical_channel}") from error

    def close(self) -> None:
        for task, writer in self._voltage_tasks:
            with contextlib.suppress(Exception):
                writer.write_one_sample(0.0)
            with contextlib.suppress(Exception):
                task.close()
        for task in self._pulse_tasks:
            for action in (task.stop, task.close):
                with contextlib.suppress(Exception):
                    action()
        self._voltage_tasks.clear()
        self._pulse_tasks.clear()
