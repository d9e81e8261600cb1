"""Autospecced stand-ins for the nidaqmx objects the backend uses, checked against the real
package's signatures (ARCHITECTURE.md): a Task autospec alone accepts anything on its
property-valued collections, so each of those gets its own spec_set autospec."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from typing import Any
from unittest import mock

import nidaqmx
import nidaqmx.constants
import nidaqmx.stream_readers
import nidaqmx.stream_writers
import nidaqmx.system
import nidaqmx.task
import nidaqmx.task.channels
import nidaqmx.types
import numpy as np
import pytest
from nidaqmx.system._collections.physical_channel_collection import PhysicalChannelCollection
from nidaqmx.task.collections import (
    AIChannelCollection,
    AOChannelCollection,
    CIChannelCollection,
    COChannelCollection,
    DIChannelCollection,
    DOChannelCollection,
)

from daq.device_spec import USB_6251
from daq.ni_card import NidaqmxCard
from daq.ni_driver import DRIVER_SWITCH, NiDeviceInfo

# The real class, kept before any test patches ``nidaqmx.Task``.
REAL_TASK = nidaqmx.Task

DEVICE = "_NoSuchDev"
"""The NI device the default tests name: DAQmx reserves names with a leading underscore (its
internal channels, ``_ao0_vs_aognd``), so no device can have it, and a run of these tests that
skips the suite's conftest still cannot reach the rig's card (its "Dev1")."""
IDENTITY = NiDeviceInfo(DEVICE, "USB-6251", 0x1A2B3C, is_simulated=False)


def make_task() -> Any:
    task = mock.create_autospec(REAL_TASK, instance=True)
    task.ai_channels = mock.create_autospec(AIChannelCollection, instance=True, spec_set=True)
    task.ao_channels = mock.create_autospec(AOChannelCollection, instance=True, spec_set=True)
    task.do_channels = mock.create_autospec(DOChannelCollection, instance=True, spec_set=True)
    task.ci_channels = mock.create_autospec(CIChannelCollection, instance=True, spec_set=True)
    task.co_channels = mock.create_autospec(COChannelCollection, instance=True, spec_set=True)
    task.di_channels = mock.create_autospec(DIChannelCollection, instance=True, spec_set=True)
    task.timing = mock.create_autospec(nidaqmx.task.Timing, instance=True, spec_set=True)
    task.in_stream = mock.create_autospec(nidaqmx.task.InStream, instance=True, spec_set=True)
    task.out_stream = mock.create_autospec(nidaqmx.task.OutStream, instance=True, spec_set=True)
    return task


def make_device(
    *,
    product_type: str = "USB-6251",
    ai_channels: list[str] | None = None,
    ai_max_single_chan_rate: float = 1.25e6,
    ai_max_multi_chan_rate: float = 1.0e6,
    ai_voltage_rngs: list[float] | None = None,
    ao_voltage_rngs: list[float] | None = None,
    do_lines: list[str] | None = None,
    ci_max_size: int = 32,
) -> Any:
    """An ``nidaqmx.system.Device`` answering like a USB-6251 (``_NoSuchDev``), spec_set down to its
    physical-channel collections so a misspelt property fails the test."""
    device = mock.create_autospec(nidaqmx.system.Device, instance=True, spec_set=True)

    def channels(names: list[str]) -> Any:
        spec = mock.create_autospec(PhysicalChannelCollection, instance=True, spec_set=True)
        spec.channel_names = names
        return spec

    device.name = DEVICE
    device.product_type = product_type
    device.serial_num = 0x1A2B3C
    device.is_simulated = False
    device.ai_physical_chans = channels(
        ai_channels if ai_channels is not None else [f"_NoSuchDev/ai{i}" for i in range(16)]
    )
    device.ai_max_single_chan_rate = ai_max_single_chan_rate
    device.ai_max_multi_chan_rate = ai_max_multi_chan_rate
    device.ai_min_rate = 20e6 / 2**32  # the 20 MHz timebase over a 32-bit divisor
    # Flat (low, high) pairs, as DAQmx reports them; the 0–5 V pair is not a ± range.
    device.ai_voltage_rngs = (
        ai_voltage_rngs
        if ai_voltage_rngs is not None
        else [-10.0, 10.0, -5.0, 5.0, -0.1, 0.1, 0.0, 5.0]
    )
    device.ao_voltage_rngs = ao_voltage_rngs if ao_voltage_rngs is not None else [-10.0, 10.0]
    device.ao_physical_chans = channels(["_NoSuchDev/ao0", "_NoSuchDev/ao1"])
    device.do_lines = channels(
        do_lines if do_lines is not None else [f"_NoSuchDev/port0/line{i}" for i in range(8)]
    )
    device.ci_physical_chans = channels(["_NoSuchDev/ctr0", "_NoSuchDev/ctr1"])
    device.ci_max_size = ci_max_size
    return device


@dataclass
class FakeDriver:
    """The tasks the backend created, by role ("ai", "tach", "ao", "do": which channel they got,
    as the backend leaves them unnamed), and the reader/writer class mocks."""

    tasks: dict[str, Any] = field(default_factory=dict)
    created: list[Any] = field(default_factory=list)
    ai_reader: Any = None
    counter_reader: Any = None
    analog_writer: Any = None
    digital_writer: Any = None
    manager: mock.Mock = field(default_factory=mock.Mock)
    coerce_rate: Callable[[float], float] = USB_6251.coerced_ai_rate_hz
    channels: dict[str, Any] = field(default_factory=dict)
    """The channel object each role's add_*_chan returned (spec_set: a misspelt property fails)."""
    refuse: dict[str, Exception] = field(default_factory=dict)
    """What the driver raises for a call, by method name ("add_ai_voltage_chan", "control")."""

    def task(self, role: str) -> Any:
        return self.tasks[role]

    def callback(self) -> Callable[[object, int, int, object], int]:
        call = self.task("ai").register_every_n_samples_acquired_into_buffer_event.call_args
        return call.args[1]

    def done_callback(self, role: str) -> Callable[[object, int, object], int]:
        return self.task(role).register_done_event.call_args.args[0]


_ROLES = {
    "ai_channels": ("add_ai_voltage_chan", "ai", nidaqmx.task.channels.AIChannel),
    "ci_channels": ("add_ci_count_edges_chan", "tach", nidaqmx.task.channels.CIChannel),
    "ao_channels": ("add_ao_voltage_chan", "ao", nidaqmx.task.channels.AOChannel),
    "do_channels": ("add_do_chan", "do", nidaqmx.task.channels.DOChannel),
    "co_channels": ("add_co_pulse_chan_freq", "co", nidaqmx.task.channels.COChannel),
    "di_channels": ("add_di_chan", "di", nidaqmx.task.channels.DIChannel),
}


@contextmanager
def fake_driver() -> Iterator[FakeDriver]:
    driver = FakeDriver()

    def label(task: Any, role: str) -> None:
        if role in driver.tasks:
            return
        driver.tasks[role] = task
        # One manager records the order of calls across tasks (counter armed before AI, the
        # callback registered before start, the drain read before stop).
        for action in (
            "start",
            "stop",
            "close",
            "control",
            "register_every_n_samples_acquired_into_buffer_event",
            "register_done_event",
        ):
            driver.manager.attach_mock(getattr(task, action), f"{role}.{action}")

    def new_task(new_task_name: str = "", **_: object) -> Any:
        task = make_task()
        task.is_task_done.return_value = False
        # A line read back (an output task's, or a loopback input's) reads low unless a test
        # says otherwise: the safe state.
        task.read.return_value = False
        driver.created.append((new_task_name, task))
        for collection, (method, role, channel_class) in _ROLES.items():
            channel = mock.create_autospec(channel_class, instance=True, spec_set=True)

            def add(
                *args: object,
                _role: str = role,
                _channel: Any = channel,
                _method: str = method,
                **kw: object,
            ) -> Any:
                if (refusal := driver.refuse.get(_method)) is not None:
                    raise refusal
                label(task, _role)
                driver.channels.setdefault(_role, _channel)
                if _role == "co":  # DAQmx reads back the frequency whole timebase ticks give
                    _channel.co_pulse_freq = USB_6251.coerced_pulse_frequency_hz(float(kw["freq"]))
                return _channel

            getattr(getattr(task, collection), method).side_effect = add
        timing = task.timing

        def configure_clock(rate: float, **__: object) -> None:
            timing.samp_clk_rate = rate

        def control(action: object) -> None:
            # DAQmx settles the clock's divisor when the task is verified or committed: only
            # then does samp_clk_rate give the rate the card really runs at.
            if (refusal := driver.refuse.get("control")) is not None:
                raise refusal
            if (
                action == nidaqmx.constants.TaskMode.TASK_COMMIT
                and timing.cfg_samp_clk_timing.called
            ):
                timing.samp_clk_rate = driver.coerce_rate(
                    timing.cfg_samp_clk_timing.call_args.args[0]
                )

        timing.cfg_samp_clk_timing.side_effect = configure_clock
        task.control.side_effect = control
        return task

    task_class = mock.create_autospec(REAL_TASK, side_effect=new_task)
    with ExitStack() as stack:
        # The project's switch is off so the backend runs; the suite's guard on nidaqmx's
        # interpreter still stops anything this fake does not stand in for.
        stack.enter_context(mock.patch.dict(os.environ))
        os.environ.pop(DRIVER_SWITCH, None)
        stack.enter_context(mock.patch.object(nidaqmx, "Task", task_class))
        readers = nidaqmx.stream_readers
        writers = nidaqmx.stream_writers
        driver.ai_reader = stack.enter_context(
            mock.patch.object(readers, "AnalogMultiChannelReader", autospec=True)
        )
        driver.counter_reader = stack.enter_context(
            mock.patch.object(readers, "CounterReader", autospec=True)
        )
        driver.analog_writer = stack.enter_context(
            mock.patch.object(writers, "AnalogSingleChannelWriter", autospec=True)
        )
        driver.digital_writer = stack.enter_context(
            mock.patch.object(writers, "DigitalSingleChannelWriter", autospec=True)
        )
        manager = driver.manager
        manager.attach_mock(driver.ai_reader.return_value.read_many_sample, "ai.read_many_sample")
        manager.attach_mock(driver.analog_writer.return_value.write_one_sample, "ao.write")
        manager.attach_mock(
            driver.digital_writer.return_value.write_one_sample_one_line, "do.write"
        )
        yield driver


def daq_error(code: int, message: str = "DAQmx says no") -> nidaqmx.errors.DaqError:
    return nidaqmx.errors.DaqError(message, code)


@contextmanager
def device_at_rest(
    monkeypatch: pytest.MonkeyPatch, **answers: Any
) -> Iterator[tuple[FakeDriver, Any]]:
    """DEVICE through the fake driver (autospecced nidaqmx), answering ``answers`` on top of a
    USB-6251's; the driver's every-N event fires before each read, as it would while the card
    acquires, and the inputs read what the bundled rig's sensors give at rest: each its mean
    and a few mV of noise (seeded), the spring cells their share of the tub's weight."""
    real_read = NidaqmxCard.read_block

    def read_after_the_event(self: NidaqmxCard, timeout_s: float = 1.0) -> object:
        if not self._queue:
            self._on_samples(None, 1, self.config.samples_per_block, None)
        return real_read(self, timeout_s)

    monkeypatch.setattr(NidaqmxCard, "read_block", read_after_the_event)
    system = mock.create_autospec(nidaqmx.system.System, instance=True, spec_set=True)
    system.driver_version = nidaqmx.types.DriverVersion(2024, 1, 0)
    system.devices = mock.create_autospec(
        nidaqmx.system._collections.device_collection.DeviceCollection,
        instance=True,
        spec_set=True,
    )
    system.devices.device_names = [DEVICE]
    device = make_device(
        product_type=answers.pop("product_type", "USB-6251"),
        do_lines=[f"{DEVICE}/port{p}/line{i}" for p in range(3) for i in range(8)],
        ai_voltage_rngs=[v for r in USB_6251.ai_voltage_ranges_v for v in (-r, r)],
    )
    for name, value in answers.items():
        setattr(device, name, value)
    rng = np.random.default_rng(7)
    means = np.array([0.0, 0.0, 1.62, 1.62, 0.0, 0.0, 0.0])[:, None]  # V: 162 N at 100 N/V
    with (
        fake_driver() as driver,
        mock.patch.object(nidaqmx.system.System, "local", return_value=system),
        mock.patch.object(nidaqmx.system, "Device", autospec=True, return_value=device),
    ):

        def fill(data: np.ndarray, number_of_samples_per_channel: int, timeout: float) -> int:
            data[...] = means + rng.normal(0.0, 3e-3, data.shape)
            return number_of_samples_per_channel

        driver.ai_reader.return_value.read_many_sample.side_effect = fill
        yield driver, device
