"""Suite-wide policies: no test may leak a thread, Qt runs offscreen, and no test outside the
``hardware`` tier can reach the NI-DAQmx driver (on the rig's PC it would drive the real card)."""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field

import nidaqmx.errors
import nidaqmx.utils
import pytest
from hypothesis import settings

from daq.ni_driver import DRIVER_SWITCH

pytest_plugins = ["pytester"]  # the suite's own policies are tested on inner test runs

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
# Windows has one start method, spawn: a process a test starts through multiprocessing starts as
# it would on the lab's PC here too (the run's process asks for spawn itself; this is for the
# default context, which is fork on Linux).
multiprocessing.set_start_method("spawn", force=True)
# Inherited by every program a test starts, before any fixture runs: the project's code sees no
# driver (daq/ni_driver.py honours it). The hardware tier's fixture takes it away per test.
os.environ[DRIVER_SWITCH] = "absent"

# Property tests explore the same examples on every run and machine: a failure is reproducible,
# and no timing deadline makes a shared, noisy machine fail a correct test.
settings.register_profile("hwm", derandomize=True, database=None, deadline=None)
settings.load_profile("hwm")


_SIGNALS = tuple(
    getattr(signal, name)
    for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGBREAK")
    if hasattr(signal, name)
)


@pytest.fixture(autouse=True)
def signal_handlers_restored() -> Iterator[None]:
    """Each test leaves the process's signal handlers as it found them. A command that a signal
    ended ignores further ones as it exits (rig/system/stop_signals.py): run in the test process,
    it would leave SIGINT ignored, and every child a later test starts inherits that (a Ctrl-C
    sent to a real `hwm acquire` then did nothing)."""
    before = {sig: signal.getsignal(sig) for sig in _SIGNALS}
    yield
    if threading.current_thread() is threading.main_thread():
        for sig, handler in before.items():
            if handler is not None and signal.getsignal(sig) is not handler:
                signal.signal(sig, handler)


@pytest.fixture(autouse=True)
def no_leaked_threads() -> Iterator[None]:
    """Fail a test that leaves a thread running: a leaked acquisition or writer thread is a bug
    that would keep a real card or a file open."""
    before = set(threading.enumerate())
    yield
    leaked = [
        t
        for t in threading.enumerate()
        if t not in before and t.is_alive() and not t.name.startswith(("pydevd", "asyncio"))
    ]
    for thread in leaked:
        thread.join(timeout=2.0)
    still = [t.name for t in leaked if t.is_alive()]
    assert not still, f"test leaked threads: {still}"


class DriverReachedError(nidaqmx.errors.DaqNotFoundError):
    """What nidaqmx raises in a default test where it would load the NI-DAQmx library. A
    ``DaqNotFoundError``, so the code under test sees exactly the missing driver of a machine
    without it; and the test fails at teardown unless it asked for that (``missing_driver``)."""


@dataclass
class DriverGuard:
    """Stands in for ``nidaqmx.utils._select_interpreter``, the one call through which every
    nidaqmx ``Task``, ``System``, ``Device``, ``Scale`` and persisted task reaches the driver."""

    attempts: list[str] = field(default_factory=list)
    expected: bool = False

    def __call__(self, grpc_options: object = None, interpreter: object = None) -> object:
        if interpreter is not None:  # nidaqmx's own contract: a given interpreter is used
            return interpreter
        self.attempts.append("the NI-DAQmx driver (library or gRPC interpreter)")
        raise DriverReachedError(
            "a test outside the hardware tier tried to reach the NI-DAQmx driver; mark it "
            "@pytest.mark.hardware or give it a fake driver"
        )


@pytest.fixture(autouse=True)
def no_ni_driver(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Outside the hardware tier the driver is absent, whatever is installed: the project is told
    so (``HWM_NI_DRIVER=absent``) and nidaqmx itself cannot load the library."""
    if request.node.get_closest_marker("hardware") is not None:
        monkeypatch.delenv(DRIVER_SWITCH, raising=False)
        yield
        return
    guard = DriverGuard()
    monkeypatch.setenv(DRIVER_SWITCH, "absent")
    monkeypatch.setattr(nidaqmx.utils, "_select_interpreter", guard)
    request.node.stash[_GUARD] = guard
    yield
    if guard.attempts and not guard.expected:
        pytest.fail(
            f"reached the NI-DAQmx driver {len(guard.attempts)} time(s) outside the hardware "
            "tier: on the rig's PC this test would drive the real card"
        )


_GUARD = pytest.StashKey[DriverGuard]()


@pytest.fixture
def missing_driver(
    no_ni_driver: None, request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch
) -> DriverGuard:
    """The real nidaqmx package down to a driver that is not there, as on a machine without it:
    the project's switch is off, and nidaqmx's attempts end in ``DaqNotFoundError``."""
    guard = request.node.stash[_GUARD]
    guard.expected = True
    monkeypatch.delenv(DRIVER_SWITCH, raising=False)
    return guard


@pytest.fixture
def windows_rules() -> Iterator[None]:
    """Windows' rules for files (tests/windows_rules.py) for the whole test; on Windows itself
    they are the system's own."""
    if sys.platform == "win32":
        yield
        return
    from tests.windows_rules import windows_rules as rules

    with rules():
        yield


@pytest.fixture
def hardware_device() -> str:
    """The NI device the hardware tier runs on, named by ``HWM_TEST_DEVICE`` (e.g. a simulated
    USB-6251 imported from tests/daq/hardware/, or the rig's card with the drive disconnected)."""
    name = os.environ.get("HWM_TEST_DEVICE", "").strip()
    if not name:
        pytest.skip("the hardware tier needs HWM_TEST_DEVICE=<NI device name> (docs/hardware.md)")
    return name


def _hardware_tier_asked(config: pytest.Config) -> bool:
    expression = " ".join(str(config.getoption("markexpr", "") or "").split())
    return "hardware" in expression and "not hardware" not in expression


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The hardware tier runs only when ``-m`` names it: pyproject's ``-m 'not hardware'`` keeps
    it out of the default run, and this keeps it out of ``-m ''`` or any other selection too."""
    if _hardware_tier_asked(config):
        return
    hardware = [item for item in items if item.get_closest_marker("hardware") is not None]
    if hardware:
        config.hook.pytest_deselected(items=hardware)
        items[:] = [item for item in items if item.get_closest_marker("hardware") is None]


@pytest.fixture
def driver_guard(no_ni_driver: None, request: pytest.FixtureRequest) -> DriverGuard:
    """This test's guard on nidaqmx's interpreter, to look at its attempts."""
    return request.node.stash[_GUARD]
