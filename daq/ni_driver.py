"""The NI-DAQmx driver through nidaqmx: the one module of the project that imports ``nidaqmx``.

The import is lazy (inside functions), so the project runs on a machine without the NI-DAQmx
driver; anything that needs the driver raises DriverMissingError saying how to get it. Here too:
what DAQmx's status codes mean for a run (the typed errors), and what the driver says about a
device (its identity, its limits, its versions, its own self-test). The card (daq/ni_card.py) and
its outputs (daq/ni_outputs.py) reach nidaqmx only through ``import_nidaqmx``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from types import ModuleType
from typing import Any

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
    """Who a device is, as DAQmx says: its product type, its serial number (None where the
    driver cannot tell) and whether it is a device NI MAX simulates (no hardware behind it)."""

    name: str
    product_type: str
    serial_number: int | None
    is_simulated: bool

    @property
    def serial_text(self) -> str:
        """The serial as NI MAX shows it (hexadecimal, "1A2B3C"), or "unknown"."""
        return f"{self.serial_number:X}" if self.serial_number is not None else "unknown"

    def describe(self) -> str:
        """``USB-6251 Dev1, serial 1A2B3C`` (``, DAQmx-simulated`` for a simulated device)."""
        simulated = ", DAQmx-simulated" if self.is_simulated else ""
        return f"{self.product_type} {self.name}, serial {self.serial_text}{simulated}"


def _identity(device: Any) -> NiDeviceInfo:
    try:
        serial: int | None = int(device.serial_num)
    except Exception:  # a network device, or an older driver, may not tell its serial
        serial = None
    return NiDeviceInfo(
        name=str(device.name),
        product_type=str(device.product_type),
        serial_number=serial,
        is_simulated=bool(device.is_simulated),
    )


def list_ni_devices() -> list[NiDeviceInfo]:
    """The NI devices the driver knows; DriverMissingError when there is no driver."""
    nidaqmx = import_nidaqmx()
    try:
        return [_identity(device) for device in nidaqmx.system.System.local().devices]
    except Exception as error:
        mapped = map_daqmx_error(error, "listing NI devices")
        if isinstance(mapped, DriverMissingError):
            raise DriverMissingError(DRIVER_HELP) from error  # the whole message, no context
        raise mapped from error


def _device(nidaqmx: ModuleType, device_name: str) -> Any:
    """The nidaqmx ``Device`` named so; DaqConfigurationError when the driver has none (a
    ``Device`` of any name can be made: only the list says whether it exists)."""
    device = nidaqmx.system.Device(device_name)
    if device_name not in nidaqmx.system.System.local().devices.device_names:
        raise DaqConfigurationError(f"device: no NI device named {device_name!r}")
    return device


def read_device_identity(device_name: str) -> NiDeviceInfo:
    """Which device ``device_name`` is: product type, serial number, whether it is simulated."""
    nidaqmx = import_nidaqmx()
    try:
        return _identity(_device(nidaqmx, device_name))
    except DaqError:
        raise
    except Exception as error:
        raise map_daqmx_error(error, f"reading which device {device_name} is") from error


def read_device_spec(device_name: str, fallback: DeviceSpec = USB_6251) -> DeviceSpec:
    """The limits the real device reports (``ai_max_multi_chan_rate``, ``ai_voltage_rngs``, …),
    each field the driver cannot tell taken from ``fallback``."""
    nidaqmx = import_nidaqmx()
    try:
        device = _device(nidaqmx, device_name)
    except DaqError:
        raise
    except Exception as error:
        raise map_daqmx_error(error, f"reading the limits of {device_name}") from error
    return spec_from_device(device, fallback)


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
