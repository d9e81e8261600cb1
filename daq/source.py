"""The one interface every source of blocks implements: the NI card, the simulated card, a
replay."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from daq.block import Block


@runtime_checkable
class BlockSource(Protocol):
    """A stream of blocks on one hardware time base.

    Life cycle: ``start()`` once, ``read_block()`` until it returns None (a finite source is done)
    or the caller stops, then ``stop()``. ``stop()`` drains the samples still buffered (returned by
    ``drain()``) and leaves any outputs in their safe state; it is safe to call twice and after an
    error. Blocks come in order and contiguous: ``block.first_index`` equals the previous block's
    ``end_index`` unless samples were lost, which is reported by raising ``DaqOverflowError``,
    never by silently skipping.
    """

    @property
    def channel_names(self) -> tuple[str, ...]: ...

    @property
    def sample_rate_hz(self) -> float: ...

    @property
    def description(self) -> str:
        """Which card or file this is, for the recording's provenance."""
        ...

    @property
    def simulated(self) -> bool: ...

    @property
    def realtime(self) -> bool:
        """Paced by its own clock (a card acquiring): samples keep coming while the consumer
        works, so nothing may wait on a slow consumer. False: blocks come as fast as they are
        read (the simulated card as fast as possible, a replay), and waiting loses nothing."""
        ...

    def output_time_s(self) -> float | None:
        """When an output written now acts, in seconds from sample 0 on this source's sample
        clock; None when the source cannot say (the consumer then uses its own clock since
        ``start``)."""
        ...

    def start(self) -> None: ...

    def read_block(self, timeout_s: float = 1.0) -> Block | None:
        """The next block; None once a finite source has delivered everything.

        Raises DaqOverflowError, DeviceLostError or DaqTimeoutError."""
        ...

    def drain(self) -> list[Block]:
        """The blocks still buffered after the last read, taken before stopping. Asked until it
        returns an empty list: once the good blocks are out, a failure no ``read_block`` raised
        yet (samples lost as the run was stopped) is raised, so a gap is never silent."""
        ...

    def stop(self) -> None: ...


class RigOutputs(Protocol):
    """The rig's outputs: motor-drive speed setpoint (AO) and drive enable (DO)."""

    def set_speed_setpoint_rpm(self, rpm: float) -> None: ...

    def set_drive_enable(self, enabled: bool) -> None: ...

    def safe_state(self) -> None:
        """Setpoint 0 V and enable off. Must never raise: it runs on every fault path."""
        ...

    def heartbeat(self) -> None:
        """Toggle the heartbeat line, once per block the session has processed (nothing when
        none is configured): its pulses stopping lets a relay cut the drive's enable."""
        ...


# The one default block length of the project (the cards, a replay, the session), 1/20 s: a
# block must be complete before it is processed, so its length bounds how late a revolution's
# figure (target 200 ms after its first sample) and an interlock trip (target 100 ms after the
# sample that crossed) can be. With the usual ~10 reads a second (0.1 s blocks) the session
# missed both (bench/bench_session.py: figure max 203 ms, trip 101 ms); 20 reads a second keep
# the per-read overhead small for the card's driver and the session alike.
READS_PER_SECOND = 20.0
# The longest block (samples per channel): 10 000, as the NI examples read; at the USB-6251's
# 1 MS/s aggregate (7 × 142 857 S/s) a 1/20 s block is 7 143 samples, under it.
MAX_BLOCK_SIZE = 10_000


def default_block_size(sample_rate_hz: float) -> int:
    """1/20 s of samples (``READS_PER_SECOND``), at least 1, at most ``MAX_BLOCK_SIZE``."""
    return max(1, min(MAX_BLOCK_SIZE, round(sample_rate_hz / READS_PER_SECOND)))
