"""Typed acquisition errors the session can act on, the same for every card."""

from __future__ import annotations


class DaqError(Exception):
    """Base of every acquisition error."""


class DaqConfigurationError(DaqError, ValueError):
    """The requested configuration cannot run on this card; the message names the field, the
    value and the limit. Raised before anything starts."""


class DaqOverflowError(DaqError):
    """Samples were lost: the consumer or the USB transfer did not keep up (DAQmx -200279,
    -200361, -200010, -200141, -200714, -50410)."""

    def __init__(self, message: str, first_lost_index: int | None = None) -> None:
        super().__init__(message)
        self.first_lost_index = first_lost_index


class DeviceLostError(DaqError):
    """The card went away during the run (USB unplugged, power lost)."""


class DeviceInUseError(DaqError):
    """Another program holds the device's resources (DAQmx -50103, -200022): an NI MAX test
    panel, LabVIEW, another hwm. Raised when the tasks are committed, before anything starts."""


class DaqTimeoutError(DaqError):
    """No block arrived within the allowed time (a stalled card or a missing clock)."""


class DriverMissingError(DaqError):
    """The NI-DAQmx driver is not installed on this machine; the message says how to get it."""
