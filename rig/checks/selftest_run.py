"""One ``hwm selftest`` run: its checks as they are recorded (passed, failed, or skipped where
they cannot run), the cards it opens (released whatever happens, their enable line read back
before the last safe state), and the contiguous read every check that acquires shares."""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from daq import (
    SIMULATED_DEVICE,
    AcquisitionConfig,
    Block,
    BlockSource,
    DaqError,
    ManualClock,
    RigOutputs,
    open_card,
)
from daq.ni_driver import NiDeviceInfo
from rig.calibration.history import Calibration
from rig.config import RigConfig, simulated_rig

Status = Literal["ok", "fail", "skipped"]


@dataclass(frozen=True, slots=True)
class Check:
    name: str
    status: Status
    value: str
    limit: str
    message: str

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def as_dict(self) -> dict[str, Any]:
        # "ok" is null for a skipped check: it neither passed nor failed.
        ok = None if self.status == "skipped" else self.ok
        return {
            "name": self.name,
            "ok": ok,
            "status": self.status,
            "value": self.value,
            "limit": self.limit,
            "message": self.message,
        }

    def line(self) -> str:
        verdict = {"ok": "ok  ", "fail": "FAIL", "skipped": "skip"}[self.status]
        if self.status == "skipped":
            detail = f": {self.message}" if self.message else ""
            return f"{verdict} {self.name}: {self.value}{detail}"
        return f"{verdict} {self.name}: {self.value} (limit: {self.limit}) {self.message}".rstrip()


@dataclass(frozen=True, slots=True)
class SelftestReport:
    device: str
    checks: tuple[Check, ...]

    @property
    def ok(self) -> bool:
        """Every check that ran passed (a skipped one proves nothing, and fails nothing)."""
        ran = [check for check in self.checks if check.status != "skipped"]
        return bool(ran) and all(check.ok for check in ran)

    @property
    def skipped(self) -> tuple[Check, ...]:
        return tuple(check for check in self.checks if check.status == "skipped")

    def as_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "device": self.device,
            "checks": [check.as_dict() for check in self.checks],
        }


class WatchedOutputs:
    """The rig outputs as the self-test sees them: it only ever makes them safe, and anything
    that would enable the drive is recorded (and refused) so the drive check can say so."""

    def __init__(self, outputs: RigOutputs) -> None:
        self.outputs = outputs
        self.enable_requests = 0
        self.enable_seen: list[bool | None] = []
        """The enable line as each read back found it (None: the card could not tell)."""
        self.read_errors: list[str] = []

    def set_speed_setpoint_rpm(self, rpm: float) -> None:
        """Only for the setpoint loopback, with the enable held low."""
        self.outputs.set_speed_setpoint_rpm(rpm)

    def heartbeat(self) -> None:
        self.outputs.heartbeat()

    def set_drive_enable(self, enabled: bool) -> None:
        if enabled:
            self.enable_requests += 1
            raise DaqError("the self-test never enables the drive")
        self.outputs.set_drive_enable(False)

    def safe_state(self) -> None:
        self.outputs.safe_state()

    def read_enable(self) -> None:
        """Ask the card what its enable line is driven to now (before the final safe state,
        which would hide a line left high)."""
        read = getattr(self.outputs, "drive_enabled", None)
        if read is None:
            self.enable_seen.append(None)
            return
        try:
            self.enable_seen.append(bool(read()))
        except DaqError as error:
            self.read_errors.append(str(error).splitlines()[0])


@dataclass
class SelftestRun:
    """One self-test: the cards it opened, released whatever happens."""

    config: RigConfig
    device: str
    seconds: float
    clock: ManualClock | None
    workdir: Path
    calibration: Calibration
    checks: list[Check] = dataclasses.field(default_factory=list)
    watched: list[WatchedOutputs] = dataclasses.field(default_factory=list)
    identity: NiDeviceInfo | None = None

    @property
    def simulated(self) -> bool:
        return self.device == SIMULATED_DEVICE

    @property
    def no_hardware(self) -> str | None:
        """Why checks of the hardware itself cannot run (None: they can)."""
        if self.simulated:
            return "simulated card"
        if self.identity is not None and self.identity.is_simulated:
            return "DAQmx-simulated device"
        return None

    def add(self, name: str, ok: bool, value: str, limit: str, message: str = "") -> bool:
        self.checks.append(Check(name, "ok" if ok else "fail", value, limit, message))
        return ok

    def skip(self, name: str, detail: str, because: str | None = None) -> bool:
        """A check that cannot run here (``because``, default: no hardware): said so, never
        passed; the test goes on."""
        reason = because if because is not None else self.no_hardware
        self.checks.append(Check(name, "skipped", f"skipped ({reason})", "", detail))
        return True

    def open(
        self, acquisition: AcquisitionConfig, *, wiring: dict[str, str] | None = None
    ) -> tuple[BlockSource, RigOutputs]:
        if not self.simulated:
            return open_card(acquisition, self.device)
        rig = simulated_rig(self.config)
        if wiring is not None:
            rig = dataclasses.replace(rig, wiring={**rig.wiring, **wiring})
        return open_card(acquisition, SIMULATED_DEVICE, clock=self.clock, realtime=False, rig=rig)

    @contextlib.contextmanager
    def card(
        self, acquisition: AcquisitionConfig, *, wiring: dict[str, str] | None = None
    ) -> Iterator[tuple[BlockSource, WatchedOutputs]]:
        source, outputs = self.open(acquisition, wiring=wiring)
        with self.watching(source, outputs) as watched:
            yield source, watched

    @contextlib.contextmanager
    def watching(self, source: BlockSource, outputs: RigOutputs) -> Iterator[WatchedOutputs]:
        watched = WatchedOutputs(outputs)
        self.watched.append(watched)
        try:
            watched.safe_state()
            yield watched
        finally:
            with contextlib.suppress(Exception):
                watched.read_enable()
            with contextlib.suppress(Exception):
                watched.safe_state()
            with contextlib.suppress(Exception):
                source.stop()


def acquire_blocks(
    run: SelftestRun, source: BlockSource, seconds: float
) -> tuple[list[Block], str | None]:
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
