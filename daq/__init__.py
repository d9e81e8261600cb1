"""Data acquisition: the NI USB-6251 through nidaqmx, and a simulated card built on the rig
model, behind one interface.

The session builds an ``AcquisitionConfig`` (channels, rate, block size, speed input, outputs,
optional finite length) and calls ``open_card(config, "sim" | "Dev1", ...)``, which validates it
against the card's limits (``validate``, ``USB_6251`` or the limits the real device reports) and
returns a ``BlockSource`` and its ``RigOutputs``. Blocks are (channels × samples) volts with the
index of their first sample; the speed input is the last row (tach: Hz; monitor: volts). Errors
are typed: DaqConfigurationError, DaqOverflowError, DeviceLostError, DaqTimeoutError,
DriverMissingError.

Modules, one role each: config (what to acquire), device_spec (what a card can do), validation,
buffering (buffer size rule), simulated/ (the card: pacing, faults, ADC, on its virtual rig: sim/
model, drive, sensors, wiring; its loopback outputs), drive, sensors, tach (counts → Hz, shared
by both cards), faults, loopback (the self-test's outputs), ni_card (the only module that imports
nidaqmx, lazily), cards (open_card, list_devices).

The simulated card and its virtual rig are imported on first use (``daq.SimulatedCard``, or
``open_card(config, "sim")``): importing daq for the NI card loads neither them nor the model.
"""

import importlib
from typing import TYPE_CHECKING, Any

from daq.block import Block, FloatArray
from daq.buffering import buffer_size_for, daqmx_default_buffer_size
from daq.cards import SIMULATED_DEVICE, DeviceListing, list_devices, open_card
from daq.clock import Clock, ManualClock, SystemClock
from daq.config import (
    AcquisitionConfig,
    AnalogInputChannel,
    AnalogOutput,
    DigitalOutput,
    Heartbeat,
    SpeedInput,
)
from daq.device_spec import USB_6251, DeviceSpec, spec_from_device
from daq.drive import DriveFollower, DriveModel, DriveParameters, DriveRamp
from daq.errors import (
    DaqConfigurationError,
    DaqError,
    DaqOverflowError,
    DaqTimeoutError,
    DeviceInUseError,
    DeviceLostError,
    DriverMissingError,
)
from daq.faults import FaultPlan
from daq.ni_card import NidaqmxCard, NidaqmxOutputs, NiDeviceInfo, list_ni_devices, read_device_spec
from daq.sensors import SimulatedSensors, quantise
from daq.source import (
    MAX_BLOCK_SIZE,
    READS_PER_SECOND,
    BlockSource,
    RigOutputs,
    default_block_size,
)
from daq.validation import validate

if TYPE_CHECKING:
    from daq.simulated.card import SimulatedCard, SimulatedOutputs
    from daq.simulated.virtual_rig import DEFAULT_WIRING, VirtualRig, default_true_parameters

# The simulated card runs the model (sim/, numba: most of a second to load): loaded on first
# use, so the NI path and every module that only needs a Block or a config stay light.
_SIMULATED = {
    "SimulatedCard": "daq.simulated.card",
    "SimulatedOutputs": "daq.simulated.card",
    "VirtualRig": "daq.simulated.virtual_rig",
    "DEFAULT_WIRING": "daq.simulated.virtual_rig",
    "default_true_parameters": "daq.simulated.virtual_rig",
}


def __getattr__(name: str) -> Any:
    module = _SIMULATED.get(name)
    if module is None:
        raise AttributeError(f"module 'daq' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


__all__ = [
    "DEFAULT_WIRING",
    "MAX_BLOCK_SIZE",
    "READS_PER_SECOND",
    "SIMULATED_DEVICE",
    "USB_6251",
    "AcquisitionConfig",
    "AnalogInputChannel",
    "AnalogOutput",
    "Block",
    "BlockSource",
    "Clock",
    "DaqConfigurationError",
    "DaqError",
    "DaqOverflowError",
    "DaqTimeoutError",
    "DeviceInUseError",
    "DeviceListing",
    "DeviceLostError",
    "DeviceSpec",
    "DigitalOutput",
    "DriveFollower",
    "DriveModel",
    "DriveParameters",
    "DriveRamp",
    "DriverMissingError",
    "FaultPlan",
    "FloatArray",
    "Heartbeat",
    "ManualClock",
    "NiDeviceInfo",
    "NidaqmxCard",
    "NidaqmxOutputs",
    "RigOutputs",
    "SimulatedCard",
    "SimulatedOutputs",
    "SimulatedSensors",
    "SpeedInput",
    "SystemClock",
    "VirtualRig",
    "buffer_size_for",
    "daqmx_default_buffer_size",
    "default_block_size",
    "default_true_parameters",
    "list_devices",
    "list_ni_devices",
    "open_card",
    "quantise",
    "read_device_spec",
    "spec_from_device",
    "validate",
]
