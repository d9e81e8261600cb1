"""The loopback checks of ``hwm selftest --loopback`` (wiring in docs/hardware.md): ctr1's pulse
train read on the tach counter, the rig's own outputs read back (the setpoint on a spare analog
input, the drive enable and the heartbeat on spare digital lines), and an overflow provoked on
purpose. The enable is only ever read back low: the self-test never drives it high."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from daq import (
    SIMULATED_DEVICE,
    USB_6251,
    AcquisitionConfig,
    AnalogInputChannel,
    DaqError,
    DaqOverflowError,
    DeviceSpec,
    ManualClock,
    SpeedInput,
    open_card,
)
from daq.clock import Clock, SystemClock
from daq.loopback import LoopbackOutputs
from rig.checks.selftest_run import SelftestRun, WatchedOutputs, acquire_blocks
from rig.config import simulated_rig

PULSE_COUNTER = "ctr1"
TACH_COUNTER = "ctr0"
LOOPBACK_VOLTS = 2.5  # on the drive's setpoint output, with the enable held low
# The spare digital lines the enable and the heartbeat are wired back to (docs/hardware.md).
ENABLE_READBACK = "port0/line2"
HEARTBEAT_READBACK = "port0/line3"
HEARTBEAT_TOGGLES = 4
TACH_TOLERANCE = 1e-3  # 0.1 %
AO_TOLERANCE_V = 10e-3
SAMPLES_PER_PULSE = 100  # the pulse period a whole number of samples: an exact reading


def spare_input(config: AcquisitionConfig, spec: DeviceSpec, wanted: str | None) -> str:
    used: set[str] = set()
    for channel in config.analog_channels:
        used.add(channel.physical_channel)
        partner = spec.differential_partner(channel.physical_channel)
        if channel.terminal == "differential" and partner is not None:
            used.add(partner)
    if wanted is not None:
        if wanted in used:
            raise DaqError(f"loopback: the spare input {wanted} is one the rig file uses")
        return wanted
    for name in spec.ai_physical_channels[: spec.n_differential]:
        partner = spec.differential_partner(name)
        if name not in used and partner not in used:
            return name
    raise DaqError("loopback: the rig file uses every analog input: name a spare one")


def loopback_checks(run: SelftestRun, spare: str | None) -> bool:
    if run.no_hardware == "DAQmx-simulated device":
        return run.skip("loopback", "a simulated device has no wires to loop back")
    base = run.config.acquisition(run.device)
    try:
        spare_ai = spare_input(base, USB_6251, spare)
        lines = _spare_lines(base)
    except DaqError as error:
        return run.add("loopback wiring", False, "no spare input", "a spare AI", str(error))
    acquisition = dataclasses.replace(
        base,
        channels=(
            *base.channels,
            AnalogInputChannel("loopback_ao", spare_ai, "differential", 5.0),
        ),
        speed_input=SpeedInput(kind="tach", counter=TACH_COUNTER, min_frequency_hz=1.0),
        samples_per_channel=None,
    )
    setpoint = base.speed_setpoint
    wiring = {TACH_COUNTER: PULSE_COUNTER, **{back: line for line, back in lines.items()}}
    if setpoint is not None:
        wiring[spare_ai] = setpoint.physical_channel
    try:
        with run.card(acquisition, wiring=wiring) as (source, outputs):
            make_loopback: Callable[[], LoopbackOutputs] | None = getattr(source, "loopback", None)
            if make_loopback is None:
                raise DaqError(f"{source.description} has no loopback outputs")
            loop = make_loopback()
            try:
                rate = source.sample_rate_hz
                generated = loop.start_pulse_train(PULSE_COUNTER, rate / SAMPLES_PER_PULSE)
                if setpoint is not None:
                    # The drive's own setpoint output, with its enable held low.
                    outputs.set_speed_setpoint_rpm(LOOPBACK_VOLTS / setpoint.volts_per_rpm)
                blocks, gap = acquire_blocks(run, source, min(run.seconds, 2.0))
                levels = _read_lines(loop, outputs, lines, base)
            finally:
                loop.close()
    except DaqError as error:
        return run.add("loopback", False, "failed", "wired as docs/hardware.md", str(error))
    if gap is not None or not blocks:
        return run.add("loopback", False, "no contiguous blocks", "2 s", gap or "no block")
    data = np.hstack([b.volts for b in blocks])
    names = blocks[0].channel_names
    # The first pulses have no period yet, and the AO settles: judge the second half.
    half = data[:, data.shape[1] // 2 :]
    tach = half[names.index(acquisition.speed_input.name)]  # type: ignore[union-attr]
    measured = float(np.median(tach)) if tach.size else 0.0
    error_rel = abs(measured - generated) / generated
    ok = run.add(
        "tach loopback",
        error_rel <= TACH_TOLERANCE,
        f"{measured:.6g} Hz read for {generated:.6g} Hz generated on {PULSE_COUNTER}",
        f"within {TACH_TOLERANCE:.1%}",
        f"off by {error_rel:.3%}",
    )
    if setpoint is None:
        run.skip("setpoint loopback", "", "the rig file has no [speed_setpoint]")
    else:
        volts = float(np.mean(half[names.index("loopback_ao")]))
        ok &= run.add(
            "setpoint loopback",
            abs(volts - LOOPBACK_VOLTS) <= AO_TOLERANCE_V,
            f"{volts:.4f} V read on {spare_ai} for {LOOPBACK_VOLTS:g} V on "
            f"{setpoint.physical_channel}",
            f"within {AO_TOLERANCE_V * 1e3:g} mV",
            f"off by {abs(volts - LOOPBACK_VOLTS) * 1e3:.2f} mV",
        )
    return _line_checks(run, base, lines, levels) and ok


def _spare_lines(config: AcquisitionConfig) -> dict[str, str]:
    """The rig's output lines → the spare line each is wired back to."""
    lines = {}
    if config.drive_enable is not None:
        lines[config.drive_enable.line] = ENABLE_READBACK
    if config.heartbeat is not None:
        lines[config.heartbeat.line] = HEARTBEAT_READBACK
    taken = set(lines) & {ENABLE_READBACK, HEARTBEAT_READBACK}
    if taken:
        raise DaqError(
            f"loopback: {', '.join(sorted(taken))} is an output of the rig file; the loopback "
            f"reads the outputs back on {ENABLE_READBACK} and {HEARTBEAT_READBACK}"
        )
    return lines


def _read_lines(
    loop: LoopbackOutputs,
    outputs: WatchedOutputs,
    lines: dict[str, str],
    config: AcquisitionConfig,
) -> dict[str, list[bool]]:
    """The enable line read back (low: the self-test never raises it), and the heartbeat line
    read back after each of a few toggles."""
    levels: dict[str, list[bool]] = {}
    if config.drive_enable is not None:
        levels["enable"] = [loop.read_line(lines[config.drive_enable.line])]
    if config.heartbeat is not None:
        back = lines[config.heartbeat.line]
        levels["heartbeat"] = [loop.read_line(back)]
        for _ in range(HEARTBEAT_TOGGLES):
            outputs.heartbeat()
            levels["heartbeat"].append(loop.read_line(back))
    return levels


def _line_checks(
    run: SelftestRun,
    config: AcquisitionConfig,
    lines: dict[str, str],
    levels: dict[str, list[bool]],
) -> bool:
    ok = True
    if config.drive_enable is None:
        run.skip("enable loopback", "", "the rig file has no [drive_enable]")
    else:
        line = config.drive_enable.line
        (level,) = levels["enable"]
        ok &= run.add(
            "enable loopback",
            not level,
            f"{'high' if level else 'low'} on {lines[line]} from {line}",
            "low: the self-test never drives it high",
            "the enable line is high, or the loopback wire is on another line" if level else "",
        )
    if config.heartbeat is None:
        run.skip("heartbeat loopback", "", "the rig file has no [heartbeat]")
    else:
        line = config.heartbeat.line
        seen = levels["heartbeat"]
        expected = [i % 2 == 1 for i in range(len(seen))]
        text = "".join("1" if level else "0" for level in seen)
        ok &= run.add(
            "heartbeat loopback",
            seen == expected,
            f"{text} on {lines[line]} from {line}",
            "".join("1" if level else "0" for level in expected),
            "" if seen == expected else "the heartbeat does not reach its line",
        )
    return ok


def overflow_check(run: SelftestRun) -> bool:
    """Leave the card unread longer than it can hold: the loss must be reported as one."""
    acquisition = dataclasses.replace(run.config.acquisition(run.device), samples_per_channel=None)
    try:
        # In real time (the simulated card on the manual clock, moved on at once).
        clock: Clock = run.clock if run.clock is not None else SystemClock()
        if run.simulated:
            rig = simulated_rig(run.config)
            source, outputs = open_card(acquisition, SIMULATED_DEVICE, clock=clock, rig=rig)
        else:
            source, outputs = open_card(acquisition, run.device)

        def wait(seconds: float) -> None:
            if isinstance(clock, ManualClock):
                clock.advance(seconds)
            else:
                clock.sleep_until(clock.now() + seconds)

        with run.watching(source, outputs):
            buffer = getattr(source, "buffer_size", 0)
            held_s = max(buffer / source.sample_rate_hz, 2.0)
            source.start()
            wait(held_s + 1.0)
            try:
                while source.read_block(timeout_s=2.0) is not None:
                    pass
            except DaqOverflowError as error:
                lost = error.first_lost_index
                return run.add(
                    "overflow",
                    True,
                    f"reported from sample {lost}" if lost is not None else "reported",
                    "an unread card reports its loss",
                    str(error).splitlines()[0],
                )
            return run.add("overflow", False, "not reported", "an unread card reports its loss")
    except DaqError as error:
        return run.add("overflow", False, "other error", "an overflow", str(error))
