"""One entry point for every card: the session asks for a configuration on a device and gets a
block source and its outputs, without knowing whether the card is real or simulated."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

from daq.clock import Clock
from daq.config import AcquisitionConfig
from daq.device_spec import USB_6251, DeviceSpec
from daq.errors import DaqError
from daq.faults import FaultPlan
from daq.ni_card import NidaqmxCard, list_ni_devices, read_device_spec
from daq.source import BlockSource, RigOutputs
from daq.validation import refuse_unguarded_drive, validate

if TYPE_CHECKING:
    from daq.simulated.virtual_rig import VirtualRig
    from sim import RigParameters

SIMULATED_DEVICE = "sim"


def open_card(
    config: AcquisitionConfig,
    device: str | None = None,
    *,
    clock: Clock | None = None,
    realtime: bool = True,
    seed: int = 0,
    true_parameters: RigParameters | None = None,
    faults: FaultPlan | None = None,
    rig: VirtualRig | None = None,
) -> tuple[BlockSource, RigOutputs]:
    """Validate ``config`` for the card and configure it; nothing is started.

    ``device``: "sim" for the simulated USB-6251, an NI device name ("Dev1") for the real card,
    None for ``config.device``. The keyword arguments after ``device`` only concern the simulated
    card (``rig`` sets its sensors, drive and wiring; ``true_parameters`` overrides the rig's
    physics). Raises DaqConfigurationError, DriverMissingError (real card without the driver).
    """
    name = device if device is not None else config.device
    if name == SIMULATED_DEVICE:
        # Imported here: the simulated card runs the model (numba), which the NI path never needs.
        from daq.simulated.card import SimulatedCard
        from daq.simulated.virtual_rig import VirtualRig

        virtual = rig if rig is not None else VirtualRig()
        if true_parameters is not None:
            virtual = dataclasses.replace(virtual, true_parameters=true_parameters)
        card = SimulatedCard(
            config, rig=virtual, clock=clock, realtime=realtime, seed=seed, faults=faults
        )
        return card, card.outputs
    spec = read_device_spec(name)
    validate(config, spec)
    refuse_unguarded_drive(config, name)
    real = NidaqmxCard(config, name, spec)
    return real, real.outputs


@dataclass(frozen=True, slots=True)
class DeviceListing:
    """What ``hwm devices`` shows: the NI devices (or why there are none) and the simulated card."""

    ni_devices: tuple[tuple[str, str, int | None, bool], ...]
    driver_message: str | None
    simulated: tuple[str, DeviceSpec]
    ni_limits: tuple[DeviceSpec | None, ...] = ()
    """Per NI device, the limits it reports (None where the driver could not say)."""


def list_devices() -> DeviceListing:
    """Every card ``open_card`` can open; never raises for a missing driver, it says so."""
    try:
        found = list_ni_devices()
        message = None if found else "the NI-DAQmx driver is installed but reports no devices"
        devices = tuple((d.name, d.product_type, d.serial_number, d.is_simulated) for d in found)
    except DaqError as error:  # no driver, or a driver that fails: say so, list the sim
        return DeviceListing((), str(error), (SIMULATED_DEVICE, USB_6251))
    limits: list[DeviceSpec | None] = []
    for name, *_ in devices:
        try:
            limits.append(read_device_spec(name))
        except DaqError:  # a device that will not tell is still listed
            limits.append(None)
    return DeviceListing(devices, message, (SIMULATED_DEVICE, USB_6251), tuple(limits))
