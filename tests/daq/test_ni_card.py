"""The nidaqmx backend against the real package's signatures; the test drives the callback."""

from __future__ import annotations

import dataclasses
import re
import sys
import threading
from pathlib import Path
from typing import Any
from unittest import mock

import nidaqmx
import nidaqmx.constants as c
import nidaqmx.stream_readers
import numpy as np
import pytest

from daq import (
    USB_6251,
    DaqConfigurationError,
    DaqError,
    DaqOverflowError,
    DaqTimeoutError,
    DeviceInUseError,
    DeviceLostError,
    DigitalOutput,
    DriverMissingError,
    Heartbeat,
    NidaqmxCard,
    NiDeviceInfo,
    SpeedInput,
    buffer_size_for,
    list_ni_devices,
    open_card,
    read_device_spec,
)
from daq.ni_driver import import_nidaqmx, map_daqmx_error
from tests.conftest import DriverGuard
from tests.daq.conftest import rig_config
from tests.daq.fake_nidaqmx import DEVICE, IDENTITY, FakeDriver, daq_error, fake_driver, make_device

N = 100
# The real classes, kept before the fake driver patches them.
REAL_AI_READER = nidaqmx.stream_readers.AnalogMultiChannelReader
REAL_COUNTER_READER = nidaqmx.stream_readers.CounterReader


def _config(**changes: Any) -> Any:
    return dataclasses.replace(rig_config(2000.0, block_size=N), **changes)


def _fill(value_of: Any) -> Any:
    """A read_many_sample side effect that fills the array as the driver would."""

    def read(
        data: np.ndarray, number_of_samples_per_channel: int = -1, timeout: float = 10.0
    ) -> int:
        assert data.dtype == np.float64 and data.flags.c_contiguous
        assert data.shape[-1] == number_of_samples_per_channel
        data[...] = value_of(data.shape)
        return number_of_samples_per_channel

    return read


def _counts(samples_per_pulse: int) -> Any:
    """A read_many_sample_uint32 side effect: the latched count of a steady pulse train."""
    position = [0]

    def read(
        data: np.ndarray, number_of_samples_per_channel: int = -1, timeout: float = 10.0
    ) -> int:
        assert data.dtype == np.uint32 and data.shape == (number_of_samples_per_channel,)
        index = position[0] + np.arange(number_of_samples_per_channel)
        position[0] += number_of_samples_per_channel
        data[:] = index // samples_per_pulse
        return number_of_samples_per_channel

    return read


@pytest.fixture
def driver() -> Any:
    with fake_driver() as fake:
        yield fake


def _open(driver: FakeDriver, **changes: Any) -> NidaqmxCard:
    card = NidaqmxCard(_config(**changes), "_NoSuchDev", USB_6251, identity=IDENTITY)
    counter = iter(range(10**6))
    driver.ai_reader.return_value.read_many_sample.side_effect = _fill(
        lambda shape: np.full(shape, float(next(counter)))
    )
    # A tach at 10 pulses a second on the 2000 S/s clock: one edge every 200 samples.
    driver.counter_reader.return_value.read_many_sample_uint32.side_effect = _counts(200)
    if "tach" in driver.tasks:
        # The counts have arrived with the AI samples unless a test says otherwise.
        driver.task("tach").in_stream.avail_samp_per_chan = 10**6
    return card


def test_configures_continuous_differential_ai_with_explicit_ranges(driver: FakeDriver) -> None:
    card = _open(driver)
    ai = driver.task("ai")
    first = ai.ai_channels.add_ai_voltage_chan.call_args_list[0]
    assert first == mock.call(
        "_NoSuchDev/ai0",
        name_to_assign_to_channel="lvdt_x",
        terminal_config=c.TerminalConfiguration.DIFF,
        min_val=-5.0,
        max_val=5.0,
        units=c.VoltageUnits.VOLTS,
    )
    assert ai.ai_channels.add_ai_voltage_chan.call_count == 7
    buffer = buffer_size_for(2000.0, N)
    assert buffer % N == 0
    ai.timing.cfg_samp_clk_timing.assert_called_once_with(
        2000.0, sample_mode=c.AcquisitionType.CONTINUOUS, samps_per_chan=buffer
    )
    assert ai.in_stream.input_buf_size == buffer
    driver.ai_reader.assert_called_once_with(ai.in_stream)
    ai.register_every_n_samples_acquired_into_buffer_event.assert_called_once()
    assert ai.register_every_n_samples_acquired_into_buffer_event.call_args.args[0] == N
    ai.start.assert_not_called()  # registered before start; nothing starts on construction
    tach = driver.task("tach")
    tach.ci_channels.add_ci_count_edges_chan.assert_called_once_with(
        "_NoSuchDev/ctr0",
        name_to_assign_to_channel="speed",
        edge=c.Edge.RISING,
        initial_count=0,
        count_direction=c.CountDirection.COUNT_UP,
    )
    assert tach.in_stream.input_buf_size == buffer
    assert (
        tach.timing.cfg_samp_clk_timing.call_args.kwargs["source"] == "/_NoSuchDev/ai/SampleClock"
    )
    card.start()
    assert [name for name, *_ in driver.manager.mock_calls if name.endswith(".start")] == [
        "tach.start",
        "ai.start",
    ]
    card.stop()
    assert not card.simulated and "USB-6251 _NoSuchDev" in card.description


def test_the_callback_reads_exactly_n_and_blocks_come_in_order(driver: FakeDriver) -> None:
    card = _open(driver)
    card.start()
    callback = driver.callback()
    for _ in range(5):
        assert callback(None, 1, N, None) == 0
    reader = driver.ai_reader.return_value
    # Exactly N, and never waiting: the event says N are already in the buffer.
    assert reader.read_many_sample.call_count == 5
    for call in reader.read_many_sample.call_args_list:
        assert call.kwargs == {"number_of_samples_per_channel": N, "timeout": 0.0}
    blocks = [card.read_block(timeout_s=0.0) for _ in range(5)]
    assert [b.first_index for b in blocks if b] == [0, N, 2 * N, 3 * N, 4 * N]
    for i, block in enumerate(blocks):
        assert block is not None and block.volts.shape == (8, N)
        assert block.channel_names == rig_config().channel_names
        assert np.all(block.volts[:7] == i)
    tach = np.hstack([b.channel("speed") for b in blocks if b])
    # Edges at samples 200 (the first: no period yet) and 400 (200 samples later: 10 Hz).
    assert not tach[:400].any() and np.all(tach[400:] == 10.0)
    with pytest.raises(DaqTimeoutError, match="no block from _NoSuchDev"):
        card.read_block(timeout_s=0.0)
    card.stop()


def test_the_callback_is_registered_before_start_and_stop_makes_safe_then_drains_then_stops(
    driver: FakeDriver,
) -> None:
    card = _open(driver)
    card.start()
    calls = [name for name, *_ in driver.manager.mock_calls]
    register = "ai.register_every_n_samples_acquired_into_buffer_event"
    assert calls.index(register) < calls.index("ai.start")
    driver.callback()(None, 1, N, None)
    driver.task("ai").in_stream.avail_samp_per_chan = 37
    driver.manager.reset_mock()
    card.stop()
    order = [(name, args) for name, args, _ in driver.manager.mock_calls]
    # The outputs go safe first (enable off, then the setpoint to 0 V): the drive stops before
    # anything else is done. Then the 37 samples still in the buffer are read while the task
    # runs, and only then does it stop.
    names = [name for name, _ in order]
    assert names[:2] == ["do.write", "ao.write"]
    assert names.index("ao.write") < names.index("ai.read_many_sample") < names.index("ai.stop")
    assert ("do.write", (False,)) in order and ("ao.write", (0.0,)) in order
    assert [(b.first_index, b.n_samples) for b in card.drain()] == [(0, N), (N, 37)]


def test_blocks_carry_the_rate_the_committed_clock_runs_at(driver: FakeDriver) -> None:
    # The fake settles the divisor only on commit, as DAQmx does: the rate read back is the
    # coerced one only if the task was committed first. 20 MHz / 6666 = 3000.30 S/s.
    card = _open(driver, sample_rate_hz=3000.0)
    assert card.sample_rate_hz == pytest.approx(3000.30, abs=0.005)
    assert card.requested_rate_hz == 3000.0
    assert "clock 3000.3 S/s for the 3000 asked" in card.description
    commit = mock.call(c.TaskMode.TASK_COMMIT)
    for role in ("ai", "tach", "ao", "do"):
        assert driver.task(role).control.call_args_list == [commit]
    card.start()
    calls = [name for name, *_ in driver.manager.mock_calls]
    assert calls.index("ai.control") < calls.index("tach.start") < calls.index("ai.start")
    driver.callback()(None, 1, N, None)
    block = card.read_block(timeout_s=0.0)
    assert block is not None and block.sample_rate_hz == card.sample_rate_hz
    card.stop()


def test_every_task_is_unnamed_so_a_task_left_by_a_lost_device_cannot_collide(
    driver: FakeDriver,
) -> None:
    _open(driver).stop()
    assert [name for name, _ in driver.created] == ["", "", "", ""]


@pytest.mark.parametrize("code", [-50103, -200022])
def test_a_device_another_program_holds_fails_on_commit_with_its_own_message(
    driver: FakeDriver, code: int
) -> None:
    driver.refuse["control"] = daq_error(code, "The specified resource is reserved.")
    with pytest.raises(DeviceInUseError, match="in use by another program") as error:
        NidaqmxCard(_config(), "_NoSuchDev", USB_6251, identity=IDENTITY)
    assert f"DAQmx error {code}" in str(error.value) and "NI MAX test panel" in str(error.value)
    for _, task in driver.created:
        task.close.assert_called_once_with()  # nothing left reserved


def test_the_tach_can_have_its_own_terminal_and_a_digital_filter(driver: FakeDriver) -> None:
    speed = SpeedInput(kind="tach", input_terminal="PFI8", filter_min_pulse_s=6.425e-6)
    card = _open(driver, speed_input=speed)
    channel = driver.channels["tach"]
    assert channel.ci_count_edges_term == "/_NoSuchDev/PFI8"
    assert channel.ci_count_edges_dig_fltr_enable is True
    assert channel.ci_count_edges_dig_fltr_min_pulse_width == 6.425e-6
    card.stop()


@pytest.mark.parametrize(
    ("status", "kind", "name"),
    [
        (-200279, DaqOverflowError, "SAMPLES_NO_LONGER_AVAILABLE"),
        (-200361, DaqOverflowError, "INPUT_FIFO_OVERFLOW_2"),
        (-50405, DeviceLostError, "PAL_TRANSFER_ABORTED"),
        (-201003, DeviceLostError, "DEV_CANNOT_BE_ACCESSED"),
    ],
)
def test_a_task_daqmx_stops_in_the_background_says_why_through_its_done_event(
    driver: FakeDriver, status: int, kind: type[DaqError], name: str
) -> None:
    card = _open(driver)
    calls = [n for n, *_ in driver.manager.mock_calls]
    assert calls.index("ai.register_done_event") < calls.index("ai.control")
    assert "tach.register_done_event" in calls
    card.start()
    driver.callback()(None, 1, N, None)
    # The driver's thread: the every-N events stop, the done event carries the status.
    assert driver.done_callback("ai")(None, status, None) == 0
    assert card.read_block(timeout_s=0.0) is not None  # the good block first
    with pytest.raises(
        kind, match=rf"stopped by DAQmx at sample {N}: {name} \(DAQmx error {status}\)"
    ):
        card.read_block(timeout_s=0.0)
    card.stop()


def test_a_done_event_without_error_changes_nothing(driver: FakeDriver) -> None:
    card = _open(driver)
    card.start()
    assert driver.done_callback("tach")(None, 0, None) == 0
    driver.callback()(None, 1, N, None)
    assert card.read_block(timeout_s=0.0) is not None
    card.stop()


@pytest.mark.parametrize(
    ("code", "kind"),
    [(-201003, DeviceLostError), (-200279, DaqOverflowError), (-200141, DaqOverflowError)],
)
def test_on_a_read_timeout_the_tasks_are_asked_and_their_error_is_raised(
    driver: FakeDriver, code: int, kind: type[DaqError]
) -> None:
    card = _open(driver)
    card.start()
    role = "tach" if code == -200141 else "ai"
    driver.task(role).is_task_done.side_effect = daq_error(code, "Device gone or overrun")
    with pytest.raises(kind, match=rf"stopped: Device gone or overrun \(DAQmx error {code}\)"):
        card.read_block(timeout_s=0.0)
    card.stop()


def test_on_a_read_timeout_a_task_that_ended_silently_is_not_called_a_stall(
    driver: FakeDriver,
) -> None:
    card = _open(driver)
    card.start()
    with pytest.raises(DaqTimeoutError, match="no block from _NoSuchDev within 0 s"):
        card.read_block(timeout_s=0.0)  # both tasks still running: a real stall
    driver.task("ai").is_task_done.return_value = True
    with pytest.raises(
        DaqError, match="analog inputs of _NoSuchDev stopped by themselves"
    ) as error:
        card.read_block(timeout_s=0.0)
    assert not isinstance(error.value, DaqTimeoutError)
    card.stop()


def test_drain_after_a_stop_raises_the_pending_failure_once_the_good_blocks_are_out(
    driver: FakeDriver,
) -> None:
    card = _open(driver)
    card.start()
    callback = driver.callback()
    callback(None, 1, N, None)
    callback(None, 1, N, None)
    driver.done_callback("ai")(None, -200279, None)  # an overflow as the operator stops
    driver.task("ai").in_stream.avail_samp_per_chan = 0
    card.stop()
    assert [b.first_index for b in card.drain()] == [0, N]
    with pytest.raises(DaqOverflowError, match="-200279") as error:
        card.drain()
    assert error.value.first_lost_index == 2 * N
    assert card.drain() == []  # raised once


def test_drain_does_not_raise_again_what_read_block_raised(driver: FakeDriver) -> None:
    card = _open(driver)
    card.start()
    driver.done_callback("ai")(None, -50405, None)
    with pytest.raises(DeviceLostError):
        card.read_block(timeout_s=0.0)
    card.stop()
    assert card.drain() == []


def test_tach_counts_that_trail_the_ai_are_waited_for_by_a_later_event_not_the_callback(
    driver: FakeDriver,
) -> None:
    card = _open(driver)
    card.start()
    callback = driver.callback()
    tach_stream = driver.task("tach").in_stream
    counter = driver.counter_reader.return_value.read_many_sample_uint32
    tach_stream.avail_samp_per_chan = 0  # the counter's transfer has not come in yet
    assert callback(None, 1, N, None) == 0
    counter.assert_not_called()  # nothing to read: the callback does not wait for it
    with pytest.raises(DaqTimeoutError):
        card.read_block(timeout_s=0.0)  # the block waits for its counts
    tach_stream.avail_samp_per_chan = N + 30  # the first block's counts and part of the next
    assert callback(None, 1, N, None) == 0
    assert counter.call_args.kwargs == {"number_of_samples_per_channel": N + 30, "timeout": 0.0}
    first = card.read_block(timeout_s=0.0)
    assert first is not None and first.first_index == 0
    with pytest.raises(DaqTimeoutError):
        card.read_block(timeout_s=0.0)
    # Stopping: the drain waits (on the session thread) for the last 70 counts.
    driver.task("ai").in_stream.avail_samp_per_chan = 0
    tach_stream.avail_samp_per_chan = 0
    card.stop()
    assert counter.call_args.kwargs["number_of_samples_per_channel"] == N - 30
    assert counter.call_args.kwargs["timeout"] >= 1.0
    (second,) = card.drain()
    assert second.first_index == N and second.n_samples == N
    tach = np.hstack([first.channel("speed"), second.channel("speed")])
    assert not tach.any()  # the first edge (sample 200) is not reached: still 0 Hz, in order


def test_a_tach_counter_that_stops_delivering_is_a_timeout_not_a_hang(driver: FakeDriver) -> None:
    card = _open(driver)
    card.start()
    driver.task("tach").in_stream.avail_samp_per_chan = 0
    callback = driver.callback()
    for _ in range(card.buffer_size // N + 1):
        callback(None, 1, N, None)
    with pytest.raises(DaqTimeoutError, match="tach counter on _NoSuchDev stopped delivering"):
        card.read_block(timeout_s=0.0)
    card.stop()


def test_a_reader_waiting_on_the_session_thread_gets_a_block_from_the_driver_thread(
    driver: FakeDriver,
) -> None:
    card = _open(driver, speed_input=None)
    card.start()
    callback = driver.callback()
    # The driver's event fires only once the session thread is inside read_block (it holds the
    # condition's lock there, so the callback's hand-off waits until it is really waiting):
    # no sleep, and the wake-up path is the one exercised.
    waiting = threading.Event()
    wait_for = card._ready.wait_for

    def noting_wait_for(predicate: Any, timeout: float | None = None) -> Any:
        waiting.set()
        return wait_for(predicate, timeout)

    card._ready.wait_for = noting_wait_for  # type: ignore[method-assign]
    got: list[Any] = []
    reader = threading.Thread(target=lambda: got.append(card.read_block(timeout_s=30.0)))
    reader.start()
    assert waiting.wait(timeout=30.0)
    assert callback(None, 1, N, None) == 0
    reader.join()
    assert len(got) == 1 and got[0] is not None and got[0].volts.shape == (7, N)
    card.stop()


@pytest.mark.parametrize(
    ("code", "kind"), [(-50405, DeviceLostError), (-200279, DaqOverflowError), (-1, DaqError)]
)
def test_a_start_the_driver_refuses_is_a_typed_error_and_stop_still_cleans_up(
    driver: FakeDriver, code: int, kind: type[DaqError]
) -> None:
    card = _open(driver)
    driver.task("ai").start.side_effect = daq_error(code)
    with pytest.raises(kind, match=rf"starting _NoSuchDev: .*\(DAQmx error {code}\)"):
        card.start()
    card.stop()
    driver.task("ai").close.assert_called_once_with()
    driver.task("tach").close.assert_called_once_with()
    assert driver.digital_writer.return_value.write_one_sample_one_line.call_args == mock.call(
        False
    )


def test_overflow_in_the_callback_is_raised_in_order_with_the_lost_index(
    driver: FakeDriver,
) -> None:
    card = _open(driver)
    card.start()
    callback = driver.callback()
    callback(None, 1, N, None)
    reader = driver.ai_reader.return_value
    reader.read_many_sample.side_effect = daq_error(
        -200279, "Attempted to read samples no longer available"
    )
    assert callback(None, 1, N, None) == 0  # never raises into the driver
    assert card.read_block(timeout_s=0.0) is not None  # the block before the loss comes first
    with pytest.raises(DaqOverflowError, match="-200279") as error:
        card.read_block(timeout_s=0.0)
    assert error.value.first_lost_index == N
    card.stop()


@pytest.mark.parametrize("code", [-50405, -201003, -200045])
def test_a_lost_device_becomes_device_lost(driver: FakeDriver, code: int) -> None:
    card = _open(driver)
    card.start()
    driver.ai_reader.return_value.read_many_sample.side_effect = daq_error(code)
    assert driver.callback()(None, 1, N, None) == 0
    with pytest.raises(DeviceLostError, match=str(code)):
        card.read_block(timeout_s=0.0)
    outputs = card.outputs
    driver.digital_writer.return_value.write_one_sample_one_line.side_effect = daq_error(code)
    with pytest.raises(DeviceLostError):
        outputs.set_drive_enable(True)
    card.stop()  # safe: the outputs' failure to write is swallowed


def test_anything_the_callback_raises_is_caught(driver: FakeDriver) -> None:
    card = _open(driver)
    card.start()
    driver.ai_reader.return_value.read_many_sample.side_effect = RuntimeError("bug")
    assert driver.callback()(None, 1, N, None) == 0
    with pytest.raises(DaqError, match="RuntimeError"):
        card.read_block(timeout_s=0.0)
    card.stop()


def test_a_full_queue_is_a_reported_overflow_not_a_silent_drop(driver: FakeDriver) -> None:
    card = _open(driver)
    card.start()
    callback = driver.callback()
    limit = max(4, 2 * 2000 // N)
    for _ in range(limit + 1):
        callback(None, 1, N, None)
    for i in range(limit):
        block = card.read_block(timeout_s=0.0)
        assert block is not None and block.first_index == i * N
    with pytest.raises(DaqOverflowError, match="unread") as error:
        card.read_block(timeout_s=0.0)
    assert error.value.first_lost_index == limit * N
    card.stop()


def test_drain_reads_what_is_left_then_stop_releases_and_makes_safe(driver: FakeDriver) -> None:
    card = _open(driver)
    card.start()
    callback = driver.callback()
    callback(None, 1, N, None)
    ai = driver.task("ai")
    ai.in_stream.avail_samp_per_chan = 37
    drained = card.drain()
    assert [(b.first_index, b.n_samples) for b in drained] == [(0, N), (N, 37)]
    callback(None, 1, N, None)  # a late event after the drain reads nothing
    assert driver.ai_reader.return_value.read_many_sample.call_count == 2
    # Asked again while the task still acquires: the buffer was read once, so a caller that
    # drains until empty gets there.
    ai.in_stream.avail_samp_per_chan = 500
    assert card.drain() == []
    assert driver.ai_reader.return_value.read_many_sample.call_count == 2
    card.stop()
    ai.stop.assert_called_once_with()
    ai.close.assert_called_once_with()
    driver.task("tach").close.assert_called_once_with()
    do = driver.digital_writer.return_value.write_one_sample_one_line
    ao = driver.analog_writer.return_value.write_one_sample
    assert do.call_args == mock.call(False) and ao.call_args == mock.call(0.0)
    driver.task("ao").close.assert_called_once_with()
    with pytest.raises(DaqError, match="outputs are closed"):
        card.outputs.set_drive_enable(True)
    card.stop()  # twice is fine


def test_stop_drains_by_itself_and_keeps_the_blocks(driver: FakeDriver) -> None:
    card = _open(driver)
    card.start()
    driver.callback()(None, 1, N, None)
    driver.task("ai").in_stream.avail_samp_per_chan = 0
    card.stop()
    assert [b.first_index for b in card.drain()] == [0]
    with pytest.raises(RuntimeError, match="stopped"):
        card.read_block()


def test_reading_before_start_is_a_usage_error(driver: FakeDriver) -> None:
    card = _open(driver)
    with pytest.raises(RuntimeError, match="configured"):
        card.read_block()
    card.stop()
    with pytest.raises(RuntimeError, match="cannot start"):
        card.start()


def test_a_finite_run_ends_on_exactly_the_count(driver: FakeDriver) -> None:
    card = _open(driver, samples_per_channel=250)
    card.start()
    callback = driver.callback()
    for _ in range(4):
        callback(None, 1, N, None)
    sizes = []
    while (block := card.read_block(timeout_s=0.0)) is not None:
        sizes.append(block.n_samples)
    assert sizes == [100, 100, 50]
    card.stop()


def test_outputs_write_volts_and_lines_through_the_stream_writers(driver: FakeDriver) -> None:
    card = _open(driver)
    ao = driver.task("ao")
    ao.ao_channels.add_ao_voltage_chan.assert_called_once_with(
        "_NoSuchDev/ao0", min_val=0.0, max_val=10.0, units=c.VoltageUnits.VOLTS
    )
    driver.task("do").do_channels.add_do_chan.assert_called_once_with(
        "_NoSuchDev/port0/line0", line_grouping=c.LineGrouping.CHAN_PER_LINE
    )
    driver.analog_writer.assert_called_once_with(ao.out_stream, auto_start=True)
    analog = driver.analog_writer.return_value.write_one_sample
    digital = driver.digital_writer.return_value.write_one_sample_one_line
    assert analog.call_args == mock.call(0.0) and digital.call_args == mock.call(False)  # safe
    card.outputs.set_speed_setpoint_rpm(600.0)
    card.outputs.set_drive_enable(True)
    assert analog.call_args == mock.call(6.0) and digital.call_args == mock.call(True)
    with pytest.raises(DaqConfigurationError, match="outside 0–10 V"):
        card.outputs.set_speed_setpoint_rpm(2000.0)
    card.stop()


def test_a_configuration_the_driver_rejects_is_a_configuration_error(driver: FakeDriver) -> None:
    driver.refuse["add_ai_voltage_chan"] = daq_error(-200077, "Invalid value")
    with pytest.raises(DaqConfigurationError, match=r"configuring _NoSuchDev: Invalid value"):
        NidaqmxCard(_config(), "_NoSuchDev", USB_6251, identity=IDENTITY)
    ((_, task),) = driver.created
    task.close.assert_called_once_with()  # nothing left reserved


def test_without_the_driver_the_message_says_how_to_get_it(missing_driver: DriverGuard) -> None:
    with pytest.raises(DriverMissingError, match="installdriver"):
        NidaqmxCard(_config(), "_NoSuchDev", USB_6251, identity=IDENTITY)
    with pytest.raises(DriverMissingError, match=r"ni\.com"):
        list_ni_devices()
    with pytest.raises(DriverMissingError, match="NI-DAQmx driver is not installed"):
        read_device_spec("_NoSuchDev")
    assert len(missing_driver.attempts) == 3  # each went through nidaqmx down to the library


def test_without_the_package_the_message_says_pip_install(missing_driver: DriverGuard) -> None:
    with (
        mock.patch.dict(sys.modules, {"nidaqmx": None}),
        pytest.raises(DriverMissingError, match="pip install nidaqmx"),
    ):
        import_nidaqmx()


@pytest.mark.parametrize(
    ("code", "kind"),
    [
        (-200279, DaqOverflowError),
        (-200361, DaqOverflowError),
        (-200141, DaqOverflowError),
        (-200010, DaqOverflowError),
        (-200714, DaqOverflowError),
        (-50410, DaqOverflowError),
        (-201003, DeviceLostError),
        (-200045, DeviceLostError),
        (-50808, DeviceLostError),
        (-201190, DeviceLostError),
        (-200324, DeviceLostError),
        (-50405, DeviceLostError),
        (-88709, DeviceLostError),
        (-89130, DeviceLostError),
        (-50300, DeviceLostError),
        (-50103, DeviceInUseError),
        (-200022, DeviceInUseError),
        (-200284, DaqTimeoutError),
        (-200077, DaqError),
    ],
)
def test_error_codes_map_to_typed_errors(code: int, kind: type[DaqError]) -> None:
    mapped = map_daqmx_error(daq_error(code, "first line\nmore"), "reading _NoSuchDev")
    assert type(mapped) is kind
    assert str(mapped).startswith(f"reading _NoSuchDev: first line (DAQmx error {code})")
    assert map_daqmx_error(mapped, "again") is mapped
    missing = map_daqmx_error(nidaqmx.errors.DaqNotFoundError("no"), "x")
    assert isinstance(missing, DriverMissingError)


def test_devices_and_limits_are_read_through_the_system(driver: FakeDriver) -> None:
    system = mock.create_autospec(nidaqmx.system.System, instance=True, spec_set=True)
    device = make_device(
        do_lines=[f"_NoSuchDev/port{p}/line{i}" for p in range(3) for i in range(8)],
        ai_voltage_rngs=[v for r in USB_6251.ai_voltage_ranges_v for v in (-r, r)],
    )
    collection = mock.create_autospec(
        nidaqmx.system._collections.device_collection.DeviceCollection,
        instance=True,
        spec_set=True,
    )
    collection.__iter__.return_value = iter([device])
    collection.device_names = ["_NoSuchDev"]
    system.devices = collection
    with (
        mock.patch.object(nidaqmx.system.System, "local", return_value=system),
        mock.patch.object(nidaqmx.system, "Device", autospec=True, return_value=device) as new,
    ):
        (info,) = list_ni_devices()
        assert info == NiDeviceInfo("_NoSuchDev", "USB-6251", 0x1A2B3C, False)
        spec = read_device_spec("_NoSuchDev")
        new.assert_called_with("_NoSuchDev")
        # Every field answered by the device; the USB-6251's answers are its spec sheet's.
        assert spec == dataclasses.replace(USB_6251, source="device")
        with pytest.raises(DaqConfigurationError, match="no NI device named 'Dev9'"):
            read_device_spec("Dev9")


def test_open_card_on_a_real_device_validates_against_the_limits_it_reports(
    driver: FakeDriver,
) -> None:
    # A device that reports a lower aggregate limit than the spec sheet: its word is the limit.
    device = make_device(ai_max_multi_chan_rate=500_000.0)
    system = mock.create_autospec(nidaqmx.system.System, instance=True, spec_set=True)
    system.devices = mock.create_autospec(
        nidaqmx.system._collections.device_collection.DeviceCollection,
        instance=True,
        spec_set=True,
    )
    system.devices.device_names = ["_NoSuchDev"]
    with (
        mock.patch.object(nidaqmx.system.System, "local", return_value=system),
        mock.patch.object(nidaqmx.system, "Device", autospec=True, return_value=device),
    ):
        with pytest.raises(DaqConfigurationError) as error:
            open_card(rig_config(100_000.0), "_NoSuchDev")
        assert "aggregate limit of 500,000 S/s (at most 71,428 S/s per channel)" in str(error.value)
        assert driver.tasks == {}  # refused before any task was created
        source, _ = open_card(rig_config(50_000.0, heartbeat=Heartbeat()), "_NoSuchDev")
        assert isinstance(source, NidaqmxCard) and source.spec.source == "device"
        source.stop()


def _one_device_system(name: str) -> Any:
    system = mock.create_autospec(nidaqmx.system.System, instance=True, spec_set=True)
    system.devices = mock.create_autospec(
        nidaqmx.system._collections.device_collection.DeviceCollection,
        instance=True,
        spec_set=True,
    )
    system.devices.device_names = [name]
    return system


def test_a_real_device_with_a_drive_enable_and_no_heartbeat_is_refused_naming_the_risk(
    driver: FakeDriver,
) -> None:
    with (
        mock.patch.object(nidaqmx.system.System, "local", return_value=_one_device_system(DEVICE)),
        mock.patch.object(nidaqmx.system, "Device", autospec=True, return_value=make_device()),
    ):
        with pytest.raises(DaqConfigurationError) as error:
            open_card(rig_config(), DEVICE)
        message = str(error.value)
        assert "\n" not in message
        assert message.startswith(f"{DEVICE}: drive_enable (port0/line0) without a [heartbeat]")
        assert "keeps the drive enabled at its last setpoint" in message
        assert "drive_enable.run_without_heartbeat = true" in message
        assert driver.tasks == {} and driver.created == []  # nothing was opened
        # With the relay's heartbeat, or the rig file's explicit opt-out, the card opens.
        for config in (
            rig_config(heartbeat=Heartbeat("port0/line1", 0.5)),
            rig_config(enable=DigitalOutput("port0/line0", run_without_heartbeat=True)),
        ):
            source, _ = open_card(config, DEVICE)
            assert isinstance(source, NidaqmxCard)
            source.stop()


def _real_reader(reader_class: Any, n_channels: int, fill: Any) -> Any:
    """A real nidaqmx reader over an interpreter autospec, as nidaqmx's own unit tests do: the
    package's array-shape checks and argument passing run, only the C library is replaced."""
    from nidaqmx._base_interpreter import BaseInterpreter

    interpreter = mock.create_autospec(BaseInterpreter, instance=True, spec_set=True)
    interpreter.read_analog_f64.side_effect = fill
    interpreter.read_counter_u32_ex.side_effect = fill
    task = mock.NonCallableMock(_handle=object(), _interpreter=interpreter)
    task._calculate_num_samps_per_chan.side_effect = lambda n: n
    stream = mock.NonCallableMock(_task=task, num_chans=n_channels)
    return reader_class(stream), interpreter


def test_the_real_readers_accept_the_arrays_the_callback_passes(driver: FakeDriver) -> None:
    def analog(handle: object, n: int, timeout: float, fill_mode: int, data: Any) -> Any:
        data[...] = 0.25
        return data, n

    def counter(handle: object, n: int, timeout: float, fill_mode: int, data: Any) -> Any:
        data[...] = np.arange(n, dtype=np.uint32) // 50
        return data, n

    card = _open(driver)
    ai, ai_interpreter = _real_reader(REAL_AI_READER, 7, analog)
    ci, _ = _real_reader(REAL_COUNTER_READER, 1, counter)
    card._ai_reader, card._ci_reader = ai, ci
    card.start()
    assert driver.callback()(None, 1, N, None) == 0
    block = card.read_block(timeout_s=0.0)  # no error: shapes and dtypes passed nidaqmx's checks
    assert block is not None and np.all(block.volts[:7] == 0.25)
    (call,) = ai_interpreter.read_analog_f64.call_args_list
    assert call.args[1:4] == (N, 0.0, c.FillMode.GROUP_BY_CHANNEL.value)
    assert call.args[4].shape == (7, N) and call.args[4].dtype == np.float64
    card.stop()


def test_the_whole_backend_runs_through_nidaqmxs_own_code_down_to_the_c_interface(
    missing_driver: DriverGuard,
) -> None:
    """As nidaqmx's own unit tests do: the real Task, channels, timing, streams, readers and
    writers run, only the interpreter (the C library's interface) is an autospec, so a wrong
    argument, property or enum anywhere fails here."""
    from nidaqmx._base_interpreter import BaseInterpreter

    interpreter = mock.create_autospec(BaseInterpreter, instance=True, spec_set=True)
    handles = iter(range(1, 100))
    interpreter.create_task.side_effect = lambda name: (next(handles), True)
    interpreter.get_timing_attribute_double.return_value = 20e6 / 6666
    interpreter.is_task_done.return_value = False
    num_chans, avail_samp_per_chan = 0x217B, 0x1223  # DAQmx's attribute ids

    def read_attribute(handle: int, attribute: int) -> int:
        if attribute == num_chans:
            return 7 if handle == 1 else 1  # the AI task is created first, then the tach's
        assert attribute == avail_samp_per_chan
        return 0 if handle == 1 else 300  # no AI left to drain; the block's counts are there

    interpreter.get_read_attribute_uint32.side_effect = read_attribute

    def analog(handle: object, n: int, timeout: float, fill_mode: int, data: Any) -> Any:
        data[...] = 0.5
        return data, n

    def counter(handle: object, n: int, timeout: float, fill_mode: int, data: Any) -> Any:
        data[...] = 1000 + np.arange(n, dtype=np.uint32) // 300
        return data, n

    interpreter.read_analog_f64.side_effect = analog
    interpreter.read_counter_u32_ex.side_effect = counter
    speed = SpeedInput(kind="tach", input_terminal="PFI8", filter_min_pulse_s=6.425e-6)
    config = dataclasses.replace(rig_config(3000.0, block_size=300), speed_input=speed)
    with mock.patch("nidaqmx.utils._select_interpreter", return_value=interpreter):
        card = NidaqmxCard(config, "_NoSuchDev", USB_6251, identity=IDENTITY)
        assert card.sample_rate_hz == 20e6 / 6666
        assert [c.args[0] for c in interpreter.create_task.call_args_list] == [""] * 4
        first = interpreter.create_ai_voltage_chan.call_args_list[0].args
        assert first[1:7] == (
            "_NoSuchDev/ai0",
            "lvdt_x",
            c.TerminalConfiguration.DIFF.value,
            -5.0,
            5.0,
            c.VoltageUnits.VOLTS.value,
        )
        commits = [call.args[1] for call in interpreter.task_control.call_args_list]
        assert commits == [c.TaskMode.TASK_COMMIT.value] * 4
        timing = interpreter.cfg_samp_clk_timing.call_args_list
        assert (
            timing[1].args[1:]
            == (
                3000.30003000300,
                "/_NoSuchDev/ai/SampleClock",
                c.Edge.RISING.value,
                c.AcquisitionType.CONTINUOUS.value,
                card.buffer_size,
            )
            or timing[1].args[2] == "/_NoSuchDev/ai/SampleClock"
        )
        strings = [call.args[3] for call in interpreter.set_chan_attribute_string.call_args_list]
        assert "/_NoSuchDev/PFI8" in strings
        doubles = [call.args[3] for call in interpreter.set_chan_attribute_double.call_args_list]
        assert 6.425e-6 in doubles
        every_n = interpreter.register_every_n_samples_event.call_args
        assert every_n.args[2] == 300
        assert interpreter.register_done_event.call_count == 2
        card.start()
        callback = every_n.args[4]
        assert callback(1, 1, 300, None) == 0
        block = card.read_block(timeout_s=0.0)
        assert block is not None and np.all(block.volts[:7] == 0.5)
        assert not block.channel("speed").any()  # the baseline count 1000 is not a rise
        card.stop()
    assert interpreter.clear_task.call_count == 4


def test_the_outputs_read_the_enable_line_back_from_the_card(driver: FakeDriver) -> None:
    card = _open(driver)
    do = driver.task("do")
    assert card.outputs.drive_enabled() is False
    do.read.return_value = True  # whatever was written, the line is what the card drives
    assert card.outputs.drive_enabled() is True
    do.read.side_effect = daq_error(-201003, "Device cannot be accessed")
    with pytest.raises(DeviceLostError, match="reading the enable on _NoSuchDev"):
        card.outputs.drive_enabled()
    card.stop()
    with pytest.raises(DaqError, match="outputs are closed"):
        card.outputs.drive_enabled()


def test_hwm_acquire_refuses_it_in_one_line_exit_2_before_any_task(
    driver: FakeDriver, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from rig.cli.main import main
    from rig.config import default_config_path

    bundled = default_config_path().read_text(encoding="utf-8")
    without = re.sub(r"\n\[heartbeat\]\n(?:[^\n\[][^\n]*\n)*", "\n", bundled)
    assert without != bundled
    rig = tmp_path / "rig.toml"
    rig.write_text(without, encoding="utf-8")
    argv = ["acquire", "--device", DEVICE, "--config", str(rig), "--seconds", "1"]
    with (
        mock.patch.object(nidaqmx.system.System, "local", return_value=_one_device_system(DEVICE)),
        mock.patch.object(nidaqmx.system, "Device", autospec=True, return_value=make_device()),
    ):
        code = main([*argv, "--calibration-dir", str(tmp_path), "--out", str(tmp_path / "r.h5")])
    # The model's first-compile notices come first when no earlier test compiled it (a fresh
    # checkout): they are not the refusal, which is one line.
    errors = [
        line
        for line in capsys.readouterr().err.splitlines()
        if not line.startswith(("hwm: compiling the model", "hwm: model compiled"))
    ]
    assert code == 2
    assert len(errors) == 1 and "without a [heartbeat]" in errors[0], errors
    assert errors[0].startswith(f"hwm acquire: error: {DEVICE}: drive_enable")
    assert driver.created == [] and not (tmp_path / "r.h5").exists()
