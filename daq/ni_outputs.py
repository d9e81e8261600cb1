"""The real card's outputs through nidaqmx (reached through daq/ni_driver.py): the rig's AO
speed setpoint, DO drive enable and heartbeat (``NidaqmxOutputs``, ``card.outputs``), and the
loopback self-test's pulse train and analog output (``NidaqmxLoopback``)."""

from __future__ import annotations

import contextlib
import threading
from types import ModuleType
from typing import Any

from daq.config import AcquisitionConfig
from daq.errors import DaqConfigurationError, DaqError
from daq.ni_driver import import_nidaqmx, map_daqmx_error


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

    def drive_enabled(self) -> bool:
        """The drive-enable line as the card drives it, read back from its DO task (DAQmx reads
        an output task's lines as they are driven), not what was last asked: False without an
        enable line; raises the mapped DaqError when the card cannot be read."""
        if self._do_task is None:
            return False
        with self._lock:
            if self._closed:
                raise DaqError(f"{self._device} outputs are closed: the card was stopped")
            try:
                return bool(self._do_task.read())
            except Exception as error:
                raise map_daqmx_error(error, f"reading the enable on {self._device}") from error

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


class NidaqmxLoopback:
    """``LoopbackOutputs`` on the real card: a counter's pulse train and an analog output, each
    its own unnamed task, released by ``close`` (the voltage back to 0 V first)."""

    def __init__(self, device_name: str) -> None:
        self._nidaqmx = import_nidaqmx()
        self._device = device_name
        self._pulse_tasks: list[Any] = []
        self._voltage_tasks: list[tuple[Any, Any]] = []
        self._line_tasks: dict[str, Any] = {}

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

    def read_line(self, line: str) -> bool:
        try:
            task = self._line_tasks.get(line)
            if task is None:  # one input task per line, kept for the next read
                task = self._nidaqmx.Task()
                try:
                    task.di_channels.add_di_chan(
                        f"{self._device}/{line}",
                        line_grouping=self._nidaqmx.constants.LineGrouping.CHAN_PER_LINE,
                    )
                except Exception:
                    with contextlib.suppress(Exception):
                        task.close()
                    raise
                self._line_tasks[line] = task
            return bool(task.read())
        except Exception as error:
            raise map_daqmx_error(error, f"reading {line}") from error

    def close(self) -> None:
        for task in self._line_tasks.values():
            with contextlib.suppress(Exception):
                task.close()
        self._line_tasks.clear()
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
