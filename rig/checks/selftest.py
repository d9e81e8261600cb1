"""The lab PC's check before a test day (``hwm selftest``): driver and package versions, the
device's own self-test, which device it is (product, serial, whether NI MAX simulates it) and its
limits against the USB-6251 the project expects, the rig file's channels committed, seconds of
contiguous blocks at the rig's rate, whether the drum is at rest, what each sensor says then with
the drive disabled (railed, flat, floating, a load cell off its static load:
rig/checks/selftest_sensors.py), the recorder writing and reading back, and with ``loopback``
(wiring in docs/hardware.md) a counter's pulse train read back on the tach input, the rig's
outputs read back (the setpoint on a spare analog input, the enable and heartbeat lines on spare
digital lines) and an overflow provoked on purpose. The drive is never enabled, and the enable
line is read back from the card to show it; every card and loopback output is released at the
end.

On the simulated card every check that applies runs on it: its virtual rig is wired as the
loopback asks, ``[simulated.wiring]`` puts a railed, flat or floating sensor on a channel, and a
manual clock makes the run and the provoked overflow take no real time. A check that cannot run
there, or would only compare the simulated card with itself (the versions, which device it is,
its limits, the device's own self-test) says "skipped (simulated card)", as do the checks
a device NI MAX simulates cannot answer ("skipped (DAQmx-simulated device)"); a skipped check
never counts as passed.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from daq import (
    SIMULATED_DEVICE,
    USB_6251,
    AcquisitionConfig,
    Block,
    DaqError,
    DeviceSpec,
    ManualClock,
    read_device_spec,
)
from recordings import ChannelInfo, Recording, RecordingMetadata, RecordingWriter
from rig.calibration.history import Calibration
from rig.checks.selftest_loopback import TACH_COUNTER, loopback_checks, overflow_check
from rig.checks.selftest_run import Check, SelftestReport, SelftestRun, acquire_blocks
from rig.checks.selftest_sensors import drum_at_rest, judge
from rig.config import RigConfig

__all__ = ["Check", "SelftestReport", "limits_shortfall", "run_selftest"]


def run_selftest(
    config: RigConfig,
    device: str,
    *,
    loopback: bool = False,
    seconds: float = 10.0,
    spare_input: str | None = None,
    workdir: Path | None = None,
    calibration: Calibration | None = None,
) -> SelftestReport:
    """Every check in order; a check whose prerequisite failed (no driver, no device) ends the
    test there, with the failure as its last line. ``calibration``: the one in force, for the
    load cells' static loads (default: the rig file's datasheet values)."""
    with tempfile.TemporaryDirectory(prefix="hwm-selftest-", dir=workdir) as folder:
        clock = ManualClock() if device == SIMULATED_DEVICE else None
        cal = calibration if calibration is not None else Calibration.datasheet(config)
        run = SelftestRun(config, device, seconds, clock, Path(folder), cal)
        steps: list[Callable[[SelftestRun], bool]] = [_versions, _identity, _self_test, _limits]
        steps += [lambda r: _acquisition(r)]
        if loopback:
            # A wire that fails its loopback is no reason not to provoke the overflow.
            steps += [lambda r: loopback_checks(r, spare_input) or True, overflow_check]
        try:
            for step in steps:
                if not step(run):
                    break
        finally:
            _drive_check(run)
        return SelftestReport(device, tuple(run.checks))


# -- the checks ----------------------------------------------------------------------------------


def _versions(run: SelftestRun) -> bool:
    from daq.ni_driver import DriverMissingError, ni_versions, nidaqmx_version

    package = nidaqmx_version()
    if run.simulated:
        return run.skip(
            "versions", f"nidaqmx {package} installed; the simulated card needs no driver"
        )
    try:
        package, driver = ni_versions()
    except DriverMissingError as error:
        return run.add("versions", False, f"nidaqmx {package}; no driver", "a driver", str(error))
    except DaqError as error:
        return run.add("versions", False, f"nidaqmx {package}", "a driver", str(error))
    return run.add("versions", True, f"nidaqmx {package}; NI-DAQmx {driver}", "any")


def _identity(run: SelftestRun) -> bool:
    """Which device it is: the rig file's product (and pinned serial), and whether NI MAX
    simulates it (its data would be generated waveforms, recorded as SIMULATED)."""
    product = run.config.product
    if run.simulated:
        # Nothing to compare: the simulated card is the rig file's product by construction.
        return run.skip(
            "device", f"the simulated {product} on the virtual rig; its recordings say SIMULATED"
        )
    from daq import check_device_identity
    from daq.ni_driver import read_device_identity

    expected = product + (f", serial {run.config.serial:X}" if run.config.serial else "")
    try:
        run.identity = read_device_identity(run.device)
        check_device_identity(run.config.acquisition(run.device), run.identity)
    except DaqError as error:
        seen = run.identity.describe() if run.identity is not None else "unknown"
        return run.add("device", False, seen, expected, str(error))
    note = ""
    if run.identity.is_simulated:
        note = "NI MAX simulates it: its inputs are generated waveforms, recorded as SIMULATED"
    return run.add("device", True, run.identity.describe(), expected, note)


def _self_test(run: SelftestRun) -> bool:
    if run.no_hardware is not None:
        return run.skip("device self-test", "no hardware of its own to test")
    from daq.ni_driver import ni_self_test

    try:
        ni_self_test(run.device)
    except DaqError as error:
        return run.add("device self-test", False, "failed", "passes", str(error))
    return run.add("device self-test", True, "passed", "passes")


def _limits(run: SelftestRun) -> bool:
    if run.simulated:
        return run.skip(
            "product and limits", "the simulated card has the USB-6251's datasheet limits"
        )
    try:
        spec = read_device_spec(run.device)
    except DaqError as error:
        return run.add("product and limits", False, "unknown", USB_6251.product_type, str(error))
    short = limits_shortfall(spec, USB_6251)
    value = f"{spec.product_type}, limits from {spec.source}"
    return run.add(
        "product and limits",
        not short,
        value,
        f"{USB_6251.product_type} or better",
        "; ".join(short),
    )


def limits_shortfall(spec: DeviceSpec, expected: DeviceSpec) -> list[str]:
    """What ``spec`` lacks against ``expected``, one phrase each (empty: it has everything)."""
    short: list[str] = []
    if spec.product_type != expected.product_type:
        short.append(f"product {spec.product_type}, expected {expected.product_type}")
    for field, label in (
        ("ai_max_multi_channel_rate_hz", "aggregate AI rate"),
        ("ai_max_single_channel_rate_hz", "single-channel AI rate"),
        ("ao_max_volts", "AO span"),
        ("counter_bits", "counter size"),
    ):
        have, want = getattr(spec, field), getattr(expected, field)
        if have < want:
            short.append(f"{label} {have:g} < {want:g}")
    for field, label in (
        ("ai_physical_channels", "analog inputs"),
        ("ai_voltage_ranges_v", "input ranges"),
        ("ao_physical_channels", "analog outputs"),
        ("do_lines", "digital lines"),
        ("counters", "counters"),
    ):
        missing = [str(x) for x in getattr(expected, field) if x not in getattr(spec, field)]
        if missing:
            short.append(f"{label} missing: {', '.join(missing)}")
    return short


def _acquisition(run: SelftestRun) -> bool:
    acquisition = run.config.acquisition(run.device)
    try:
        with run.card(acquisition) as (source, _):
            names = ", ".join(acquisition.channel_names)
            run.add("channels committed", True, names, "the rig file's channels")
            blocks, gap = acquire_blocks(run, source, run.seconds)
    except DaqError as error:
        return run.add(
            "channels committed", False, "refused", "the rig file's channels", str(error)
        )
    asked = acquisition.sample_rate_hz
    rate = source.sample_rate_hz
    n = sum(b.n_samples for b in blocks)
    wanted = math.ceil(run.seconds * rate)
    ok = gap is None and n >= wanted and all(b.sample_rate_hz == rate for b in blocks)
    run.add(
        "acquisition",
        ok,
        f"{n} samples in {len(blocks)} blocks, clock {rate:.8g} S/s for the {asked:g} asked",
        f"{run.seconds:g} s contiguous",
        gap or "",
    )
    if not ok:
        return False
    # A faulty sensor or file is no reason not to go on: the loopback needs neither.
    _sensors(run, blocks)
    _recorder(run, acquisition, blocks, rate)
    return True


def _sensors(run: SelftestRun, blocks: list[Block]) -> bool:
    """Whether the drum is at rest, then each sensor with the drive disabled (the self-test
    never enables it): one check per channel, by its name (rig/checks/selftest_sensors.py has
    the rules and their thresholds). While the drum turns every sensor swings: they are not
    judged then, and the test says to wait."""
    names = blocks[0].channel_names
    data = np.hstack([b.volts for b in blocks])
    channels = run.config.channels
    if run.no_hardware == "DAQmx-simulated device":
        run.skip("drum at rest", "its inputs are generated waveforms, not the sensors")
        for channel in channels:
            run.skip(f"sensor {channel.name}", "its input is a generated waveform, not the sensor")
        return True
    speed = run.config.speed_input
    rest = drum_at_rest(
        {c.name: (data[names.index(c.name)], c.range_v) for c in channels},
        speed,
        data[names.index(speed.name)] if speed is not None and speed.name in names else None,
        USB_6251.ai_resolution_bits,
    )
    if rest.cannot_tell:
        run.skip("drum at rest", rest.message, because="too few live sensors")
    elif not run.add("drum at rest", rest.ok, rest.value, rest.limit, rest.message):
        for channel in channels:
            run.skip(f"sensor {channel.name}", "judged only at rest", because="drum not at rest")
        return False
    ok = True
    for channel in channels:
        verdict = judge(
            channel.name,
            data[names.index(channel.name)],
            channel.range_v,
            run.config,
            run.calibration,
            USB_6251.ai_resolution_bits,
        )
        ok &= run.add(
            f"sensor {channel.name}", verdict.ok, verdict.value, verdict.limit, verdict.message
        )
    return ok


def _recorder(
    run: SelftestRun, acquisition: AcquisitionConfig, blocks: list[Block], rate: float
) -> bool:
    path = run.workdir / "selftest.h5"
    infos = [
        ChannelInfo(c.name, c.physical_channel, "V", c.range_v) for c in acquisition.analog_channels
    ]
    if acquisition.has_tach and acquisition.speed_input is not None:
        infos.append(ChannelInfo(acquisition.speed_input.name, TACH_COUNTER, "Hz", math.nan))
    # The file keeps float32 (docs/recording-format.md): what must come back is the volts so
    # rounded, which a real card's scaled float64 readings are not already.
    expected = np.hstack([b.volts for b in blocks]).astype(np.float32)
    try:
        with RecordingWriter(path, infos, rate, RecordingMetadata(source=run.device)) as writer:
            for block in blocks:
                writer.submit(block, timeout_s=10.0)
        if writer.error is not None:
            raise writer.error
        with Recording.open(path) as recording:
            back = recording.read().data
    except Exception as error:
        return run.add("recorder", False, "failed", "written and read back", str(error))
    same = back.shape == expected.shape and bool(np.array_equal(back, expected, equal_nan=True))
    size = f"{path.stat().st_size / 1e6:.1f} MB"
    return run.add(
        "recorder",
        same,
        f"{back.shape[1]} samples × {back.shape[0]} channels, {size}",
        "read back equal",
        "" if same else "the file does not read back what was written",
    )


def _drive_check(run: SelftestRun) -> None:
    """Never enabled: nothing asked for it (the self-test refuses it), and every card's enable
    line read back low from the card itself before its last safe state."""
    requests = sum(w.enable_requests for w in run.watched)
    seen = [level for w in run.watched for level in w.enable_seen]
    errors = [error for w in run.watched for error in w.read_errors]
    high = sum(1 for level in seen if level)
    unknown = sum(1 for level in seen if level is None)
    ok = requests == 0 and high == 0 and not errors
    if ok:
        read = len(seen) - unknown
        value = f"enable read back low on {read} of {len(seen)} card(s)" if seen else "no card"
        if unknown:
            value += f" ({unknown} cannot read it back)"
    else:
        value = f"{requests} enable request(s) refused, read back high {high} time(s)"
    run.add("drive disabled", ok, value, "never enabled", "; ".join(errors))
