"""The lab PC's check before a test day (``hwm selftest``): driver and package versions, the
device's own self-test, its limits against the USB-6251 the project expects, the rig file's
channels committed, seconds of contiguous blocks at the rig's rate, the recorder writing and
reading back, and with ``loopback`` (wiring in docs/hardware.md) a counter's pulse train read
back on the tach input, an analog output read back on a spare input and an overflow provoked on
purpose. The drive is never enabled; every card and loopback output is released at the end.

On the simulated card every check that applies runs on it: its virtual rig is wired as the
loopback asks (the pulse output into the tach counter, AO1 into the spare input), and a manual
clock makes the run and the provoked overflow take no real time.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from daq import (
    SIMULATED_DEVICE,
    USB_6251,
    AcquisitionConfig,
    AnalogInputChannel,
    Block,
    BlockSource,
    DaqError,
    DaqOverflowError,
    DeviceSpec,
    ManualClock,
    RigOutputs,
    SpeedInput,
    open_card,
    read_device_spec,
)
from daq.clock import Clock, SystemClock
from daq.loopback import LoopbackOutputs
from recordings import ChannelInfo, Recording, RecordingMetadata, RecordingWriter
from rig.config import RigConfig, simulated_rig

PULSE_COUNTER = "ctr1"
TACH_COUNTER = "ctr0"
LOOPBACK_AO = "ao1"
LOOPBACK_VOLTS = 2.5
TACH_TOLERANCE = 1e-3  # 0.1 %
AO_TOLERANCE_V = 10e-3
SAMPLES_PER_PULSE = 100  # the pulse period a whole number of samples: an exact reading


@dataclass(frozen=True, slots=True)
class Check:
    name: str
    ok: bool
    value: str
    limit: str
    message: str

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def line(self) -> str:
        verdict = "ok  " if self.ok else "FAIL"
        return f"{verdict} {self.name}: {self.value} (limit: {self.limit}) {self.message}".rstrip()


@dataclass(frozen=True, slots=True)
class SelftestReport:
    device: str
    checks: tuple[Check, ...]

    @property
    def ok(self) -> bool:
        return bool(self.checks) and all(check.ok for check in self.checks)

    def as_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "device": self.device,
            "checks": [check.as_dict() for check in self.checks],
        }


class _WatchedOutputs:
    """The rig outputs as the self-test sees them: it only ever makes them safe, and anything
    that would enable the drive is recorded (and refused) so the drive check can say so."""

    def __init__(self, outputs: RigOutputs) -> None:
        self.outputs = outputs
        self.enable_requests = 0

    def set_drive_enable(self, enabled: bool) -> None:
        if enabled:
            self.enable_requests += 1
            raise DaqError("the self-test never enables the drive")
        self.outputs.set_drive_enable(False)

    def safe_state(self) -> None:
        self.outputs.safe_state()


@dataclass
class _Run:
    """One self-test: the cards it opened, released whatever happens."""

    config: RigConfig
    device: str
    seconds: float
    clock: ManualClock | None
    workdir: Path
    checks: list[Check] = dataclasses.field(default_factory=list)
    watched: list[_WatchedOutputs] = dataclasses.field(default_factory=list)

    @property
    def simulated(self) -> bool:
        return self.device == SIMULATED_DEVICE

    def add(self, name: str, ok: bool, value: str, limit: str, message: str = "") -> bool:
        self.checks.append(Check(name, ok, value, limit, message))
        return ok

    @contextlib.contextmanager
    def card(
        self, acquisition: AcquisitionConfig, *, wiring: dict[str, str] | None = None
    ) -> Iterator[tuple[BlockSource, _WatchedOutputs]]:
        if self.simulated:
            rig = simulated_rig(self.config)
            if wiring is not None:
                rig = dataclasses.replace(rig, wiring={**rig.wiring, **wiring})
            source, outputs = open_card(
                acquisition,
                SIMULATED_DEVICE,
                clock=self.clock,
                realtime=False,
                rig=rig,
            )
        else:
            source, outputs = open_card(acquisition, self.device)
        watched = _WatchedOutputs(outputs)
        self.watched.append(watched)
        try:
            watched.safe_state()
            yield source, watched
        finally:
            with contextlib.suppress(Exception):
                watched.safe_state()
            with contextlib.suppress(Exception):
                source.stop()


def run_selftest(
    config: RigConfig,
    device: str,
    *,
    loopback: bool = False,
    seconds: float = 10.0,
    spare_input: str | None = None,
    workdir: Path | None = None,
) -> SelftestReport:
    """Every check in order; a check whose prerequisite failed (no driver, no device) ends the
    test there, with the failure as its last line."""
    with tempfile.TemporaryDirectory(prefix="hwm-selftest-", dir=workdir) as folder:
        clock = ManualClock() if device == SIMULATED_DEVICE else None
        run = _Run(config, device, seconds, clock, Path(folder))
        steps: list[Callable[[_Run], bool]] = [_versions, _self_test, _limits]
        steps += [lambda r: _acquisition(r)]
        if loopback:
            steps += [lambda r: _loopback(r, spare_input), _overflow]
        try:
            for step in steps:
                if not step(run):
                    break
        finally:
            _drive_check(run)
        return SelftestReport(device, tuple(run.checks))


# -- the checks ----------------------------------------------------------------------------------


def _versions(run: _Run) -> bool:
    from daq.ni_card import DriverMissingError, ni_versions, nidaqmx_version

    package = nidaqmx_version()
    if run.simulated:
        return run.add(
            "versions",
            True,
            f"nidaqmx {package}; NI-DAQmx driver not needed",
            "any",
            "the simulated card needs no driver",
        )
    try:
        package, driver = ni_versions()
    except DriverMissingError as error:
        return run.add("versions", False, f"nidaqmx {package}; no driver", "a driver", str(error))
    except DaqError as error:
        return run.add("versions", False, f"nidaqmx {package}", "a driver", str(error))
    return run.add("versions", True, f"nidaqmx {package}; NI-DAQmx {driver}", "any")


def _self_test(run: _Run) -> bool:
    if run.simulated:
        return run.add(
            "device self-test",
            True,
            "not applicable",
            "passes",
            "the simulated card has no hardware of its own to test",
        )
    from daq.ni_card import ni_self_test

    try:
        ni_self_test(run.device)
    except DaqError as error:
        return run.add("device self-test", False, "failed", "passes", str(error))
    return run.add("device self-test", True, "passed", "passes")


def _limits(run: _Run) -> bool:
    try:
        spec = USB_6251 if run.simulated else read_device_spec(run.device)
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


def _acquisition(run: _Run) -> bool:
    acquisition = run.config.acquisition(run.device)
    try:
        with run.card(acquisition) as (source, _):
            names = ", ".join(acquisition.channel_names)
            run.add("channels committed", True, names, "the rig file's channels")
            blocks, gap = _acquire(run, source, run.seconds)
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
    return _recorder(run, acquisition, blocks, rate)


def _acquire(run: _Run, source: BlockSource, seconds: float) -> tuple[list[Block], str | None]:
    source.start()
    blocks: list[Block] = []
    expected = 0
    wanted = math.ceil(seconds * source.sample_rate_hz)
    try:
        while expected < wanted:
            block = source.read_block(timeout_s=2.0)
            if block is None:
                break
            if block.first_index != expected:
                return blocks, f"gap: block at {block.first_index}, expected {expected}"
            blocks.append(block)
            expected = block.end_index
    except DaqError as error:
        return blocks, str(error)
    return blocks, None


def _recorder(run: _Run, acquisition: AcquisitionConfig, blocks: list[Block], rate: float) -> bool:
    path = run.workdir / "selftest.h5"
    infos = [
        ChannelInfo(c.name, c.physical_channel, "V", c.range_v) for c in acquisition.analog_channels
    ]
    if acquisition.has_tach and acquisition.speed_input is not None:
        infos.append(ChannelInfo(acquisition.speed_input.name, TACH_COUNTER, "Hz", math.nan))
    expected = np.hstack([b.volts for b in blocks])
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


def _spare_input(config: AcquisitionConfig, spec: DeviceSpec, wanted: str | None) -> str:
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


def _loopback(run: _Run, spare: str | None) -> bool:
    base = run.config.acquisition(run.device)
    try:
        spare_input = _spare_input(base, USB_6251, spare)
    except DaqError as error:
        return run.add("loopback wiring", False, "no spare input", "a spare AI", str(error))
    acquisition = dataclasses.replace(
        base,
        channels=(
            *base.channels,
            AnalogInputChannel("loopback_ao", spare_input, "differential", 5.0),
        ),
        speed_input=SpeedInput(kind="tach", counter=TACH_COUNTER, min_frequency_hz=1.0),
        samples_per_channel=None,
    )
    wiring = {spare_input: LOOPBACK_AO, TACH_COUNTER: PULSE_COUNTER}
    try:
        with run.card(acquisition, wiring=wiring) as (source, _):
            make_loopback: Callable[[], LoopbackOutputs] | None = getattr(source, "loopback", None)
            if make_loopback is None:
                raise DaqError(f"{source.description} has no loopback outputs")
            loop = make_loopback()
            try:
                rate = source.sample_rate_hz
                generated = loop.start_pulse_train(PULSE_COUNTER, rate / SAMPLES_PER_PULSE)
                loop.write_voltage(LOOPBACK_AO, LOOPBACK_VOLTS)
                blocks, gap = _acquire(run, source, min(run.seconds, 2.0))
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
    run.add(
        "tach loopback",
        error_rel <= TACH_TOLERANCE,
        f"{measured:.6g} Hz read for {generated:.6g} Hz generated on {PULSE_COUNTER}",
        f"within {TACH_TOLERANCE:.1%}",
        f"off by {error_rel:.3%}",
    )
    volts = float(np.mean(half[names.index("loopback_ao")]))
    return run.add(
        "AO loopback",
        abs(volts - LOOPBACK_VOLTS) <= AO_TOLERANCE_V,
        f"{volts:.4f} V read on {spare_input} for {LOOPBACK_VOLTS:g} V on {LOOPBACK_AO}",
        f"within {AO_TOLERANCE_V * 1e3:g} mV",
        f"off by {abs(volts - LOOPBACK_VOLTS) * 1e3:.2f} mV",
    )


def _overflow(run: _Run) -> bool:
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
        run.watched.append(_WatchedOutputs(outputs))

        def wait(seconds: float) -> None:
            if isinstance(clock, ManualClock):
                clock.advance(seconds)
            else:
                clock.sleep_until(clock.now() + seconds)

        try:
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
        finally:
            with contextlib.suppress(Exception):
                outputs.safe_state()
            with contextlib.suppress(Exception):
                source.stop()
    except DaqError as error:
        return run.add("overflow", False, "other error", "an overflow", str(error))


def _drive_check(run: _Run) -> None:
    requests = sum(w.enable_requests for w in run.watched)
    # A card that can tell (the simulated one) is asked for its enable line too.
    high = [w for w in run.watched if getattr(w.outputs, "enabled", False)]
    ok = requests == 0 and not high
    run.add(
        "drive disabled",
        ok,
        "enable held low" if ok else f"{requests} enable request(s) refused, {len(high)} high",
        "never enabled",
    )
