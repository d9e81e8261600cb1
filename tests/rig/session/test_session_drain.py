"""The session takes a card's drain until it is empty, so a failure the card raises once its good
blocks are out (an overflow pending as the run was stopped) ends the run as a recorded gap."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from daq import Block, DaqOverflowError
from recordings import Recording
from tests.rig.session_helpers import config_with, sim_session


class _OverflowAtTheEnd:
    """A card whose reads end after ``blocks_read`` blocks; its drain then hands over the next
    two good blocks, and the next drain raises the overflow that followed them."""

    def __init__(self, card: Any, blocks_read: int) -> None:
        self.card = card
        self.left = blocks_read
        self.drains = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.card, name)

    def read_block(self, timeout_s: float = 1.0) -> Block | None:
        if self.left == 0:
            return None
        self.left -= 1
        return self.card.read_block(timeout_s)

    def drain(self) -> list[Block]:
        self.drains += 1
        if self.drains == 1:
            return [self.card.read_block(), self.card.read_block()]
        raise DaqOverflowError("samples lost as the run stopped (DAQmx error -200279)", 6_000)


def test_an_overflow_pending_at_the_stop_ends_the_run_with_a_gap_after_the_drained_blocks(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run.h5"
    session, card, _ = sim_session(config_with(), 2.0, out)
    source = _OverflowAtTheEnd(card, blocks_read=10)  # 10 blocks of 500: samples 0-4999
    session.source = source
    result = session.run()
    assert source.drains == 2
    assert result.state == "failed" and "samples lost (overflow)" in (result.error or "")
    with Recording.open(out) as rec:
        assert rec.n_samples == 6_000  # the two drained blocks are kept
        assert [g.first_index for g in rec.gaps] == [6_000]
