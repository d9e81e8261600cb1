"""Opening the card a run reads: the rig file's acquisition validated for the device named
(``sim`` or an NI device), the card opened with the simulated rig the file describes, every
refusal one ``CommandError`` naming the limit. The CLI, the live-run request and the live
process's safe-state path open a card the same way through this."""

from __future__ import annotations

from daq import BlockSource, Clock, DaqError, FaultPlan, RigOutputs, open_card
from rig.config import ConfigError, RigConfig, simulated_rig
from rig.user_input import CommandError


def open_device(
    config: RigConfig,
    device: str,
    samples: int | None,
    *,
    realtime: bool = True,
    clock: Clock | None = None,
    seed: int | None = None,
    faults: FaultPlan | None = None,
) -> tuple[BlockSource, RigOutputs]:
    """Validate for the card and open it; every refusal is a CommandError naming the limit."""
    try:
        acquisition = config.acquisition(device, samples)
        return open_card(
            acquisition,
            device,
            clock=clock,
            realtime=realtime,
            seed=config.simulated.seed if seed is None else seed,
            true_parameters=config.simulated.true_parameters,
            rig=simulated_rig(config),
            **({"faults": faults} if faults is not None else {}),
        )
    except (ConfigError, DaqError) as error:
        raise CommandError(str(error)) from None
