"""Outside the hardware tier no test reaches the NI-DAQmx driver, whatever is installed: the
project honours ``HWM_NI_DRIVER=absent`` (daq/ni_driver.py), the suite sets it for itself and for
every program a test starts, and nidaqmx's one way to the library is guarded (tests/conftest.py)."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import nidaqmx
import nidaqmx.errors
import nidaqmx.system
import pytest

from daq import DriverMissingError, list_devices, open_card
from daq.ni_driver import DRIVER_SWITCH, import_nidaqmx
from tests.conftest import DriverGuard, DriverReachedError
from tests.daq.conftest import rig_config

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_the_project_sees_no_driver_and_never_asks_nidaqmx_for_it(
    driver_guard: DriverGuard,
) -> None:
    assert os.environ[DRIVER_SWITCH] == "absent"
    with pytest.raises(DriverMissingError, match=r"switched off .*HWM_NI_DRIVER=absent"):
        open_card(rig_config(), "_NoSuchDev")
    with pytest.raises(DriverMissingError, match="simulated card"):
        import_nidaqmx()
    listing = list_devices()
    assert listing.ni_devices == () and "switched off" in (listing.driver_message or "")
    assert driver_guard.attempts == []  # stopped before nidaqmx was even asked


def test_every_way_into_the_driver_fails_loudly(missing_driver: DriverGuard) -> None:
    for reach in (
        lambda: nidaqmx.Task(),
        lambda: nidaqmx.system.System.local().driver_version,
        lambda: nidaqmx.system.Device("_NoSuchDev").product_type,
    ):
        with pytest.raises(DriverReachedError, match="outside the hardware tier"):
            reach()
    assert len(missing_driver.attempts) == 3
    # To the code under test it is the missing driver of a machine without one.
    assert issubclass(DriverReachedError, nidaqmx.errors.DaqNotFoundError)


def test_a_program_a_test_starts_sees_no_driver_either() -> None:
    probe = (
        "from daq import open_card, DriverMissingError\n"
        "from tests.daq.conftest import rig_config\n"
        "try:\n    open_card(rig_config(), '_NoSuchDev')\n"
        "except DriverMissingError as e:\n    print('missing:', e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.startswith("missing: the NI-DAQmx driver is switched off in this process")


INNER_TESTS = """
import nidaqmx
import os
import pytest


def test_reaches_the_driver_without_saying_so():
    with pytest.raises(nidaqmx.errors.DaqNotFoundError):
        nidaqmx.Task()


@pytest.mark.hardware
def test_hardware(hardware_device):
    assert hardware_device == "Dev9"
    assert "HWM_NI_DRIVER" not in os.environ
"""


def _inner_run(pytester: pytest.Pytester, *args: str) -> pytest.RunResult:
    pytester.makeconftest((ROOT / "tests" / "conftest.py").read_text(encoding="utf-8"))
    pytester.makeini(
        "[pytest]\nmarkers =\n    hardware: needs the driver\nfilterwarnings = error\n"
    )
    pytester.makepyfile(test_inner=INNER_TESTS)
    return pytester.runpytest_subprocess("-p", "no:cacheprovider", *args)


def test_a_test_that_reaches_the_driver_unasked_fails(
    pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    monkeypatch.delenv("HWM_TEST_DEVICE", raising=False)
    result = _inner_run(pytester, "-m", "")
    # The body passed (nidaqmx said "no driver"), the teardown failed it; the hardware test was
    # not selected although -m '' selects everything else.
    result.assert_outcomes(passed=1, errors=1, deselected=1)
    result.stdout.fnmatch_lines(["*reached the NI-DAQmx driver 1 time(s) outside the hardware*"])


def test_the_hardware_tier_runs_only_when_asked_and_on_the_named_device(
    pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    monkeypatch.delenv("HWM_TEST_DEVICE", raising=False)
    _inner_run(pytester, "-m", "hardware", "-rs").assert_outcomes(skipped=1, deselected=1)
    monkeypatch.setenv("HWM_TEST_DEVICE", "Dev9")
    _inner_run(pytester, "-m", "hardware").assert_outcomes(passed=1, deselected=1)
