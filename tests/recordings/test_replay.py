"""Replay: the same blocks as recorded, paced by the injected clock, gaps kept, seek."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from daq.block import Block
from daq.clock import ManualClock
from daq.errors import DaqConfigurationError, DaqOverflowError, DaqTimeoutError
from daq.source import BlockSource
from recordings import Recording, ReplaySource

from .support import RATE, blocks, expected, write


def _all(source: ReplaySource) -> list[Block]:
    out = []
    while (b := source.read_block(timeout_s=10.0)) is not None:
        out.append(b)
    return out


@pytest.fixture
def path(tmp_path: Path) -> Path:
    p = tmp_path / "r.h5"
    write(p, blocks([300, 300, 400]))
    return p


def test_replay_is_a_block_source_with_the_recorded_samples(path: Path) -> None:
    clock = ManualClock()
    source = ReplaySource(path, clock=clock, block_size=128)
    assert isinstance(source, BlockSource)
    assert source.simulated is True  # the recording came from the simulated card
    assert (
        "replay of recording" in source.description and "simulated USB-6251" in source.description
    )
    source.start()
    got = _all(source)
    assert [b.first_index for b in got] == list(range(0, 1000, 128))
    assert all(b.end_index == n.first_index for b, n in itertools.pairwise(got))
    np.testing.assert_array_equal(np.hstack([b.volts for b in got]), expected(blocks([1000]), 1000))
    assert got[0].channel_names == source.channel_names and got[0].sample_rate_hz == RATE
    assert source.read_block() is None
    assert source.drain() == []
    source.stop()
    source.stop()


@pytest.mark.parametrize(("speed", "expected_end_s"), [(1.0, 1.0), (4.0, 0.25), (None, 0.0)])
def test_pacing_follows_the_clock(path: Path, speed: float | None, expected_end_s: float) -> None:
    clock = ManualClock(start=100.0)
    source = ReplaySource(path, speed=speed, clock=clock, block_size=250)
    source.start()
    first = source.read_block(timeout_s=10.0)
    assert first is not None
    # A block is due when its last sample "was acquired".
    assert clock.now() - 100.0 == pytest.approx(expected_end_s / 4)
    _all(source)
    assert clock.now() - 100.0 == pytest.approx(expected_end_s)
    source.stop()


def test_a_late_block_times_out_like_a_card(path: Path) -> None:
    clock = ManualClock()
    source = ReplaySource(path, clock=clock, block_size=500)
    source.start()
    with pytest.raises(DaqTimeoutError, match="due in"):
        source.read_block(timeout_s=0.1)
    assert clock.now() == pytest.approx(0.1)
    block = source.read_block(timeout_s=1.0)
    assert block is not None and block.first_index == 0
    source.stop()


def test_seek_moves_the_position_and_restarts_pacing(path: Path) -> None:
    clock = ManualClock()
    source = ReplaySource(path, clock=clock, block_size=100)
    source.start()
    source.seek(0.75)
    assert source.position_s == pytest.approx(0.75)
    block = source.read_block(timeout_s=10.0)
    assert block is not None and block.first_index == 750
    assert clock.now() == pytest.approx(0.1)
    source.seek(-5.0)
    assert source.position_s == 0.0
    source.seek(99.0)
    assert source.read_block() is None
    with pytest.raises(ValueError, match="finite"):
        source.seek(float("nan"))
    source.stop()


def test_a_recorded_gap_replays_as_a_jump(tmp_path: Path) -> None:
    p = tmp_path / "gap.h5"
    bl = blocks([300, 300], skip={1: 50})
    write(p, bl)
    source = ReplaySource(p, speed=None, block_size=200)
    source.start()
    got = _all(source)
    source.stop()
    expected_blocks = [(0, 200), (200, 100), (350, 200), (550, 100)]
    assert [(b.first_index, b.n_samples) for b in got] == expected_blocks
    assert [(g.first_index, g.count) for g in source.gaps] == [(300, 50)]
    assert not any(np.isnan(b.volts).any() for b in got)


def test_a_recorded_gap_can_raise_like_a_card_overflow(tmp_path: Path) -> None:
    p = tmp_path / "gap.h5"
    write(p, blocks([300, 300], skip={1: 50}))
    source = ReplaySource(p, speed=None, block_size=1000, on_gap="raise")
    source.start()
    first = source.read_block()
    assert first is not None and first.end_index == 300
    with pytest.raises(DaqOverflowError) as lost:
        source.read_block()
    assert lost.value.first_lost_index == 300
    after = source.read_block()
    assert after is not None and after.first_index == 350
    assert source.read_block() is None
    source.stop()


def test_replay_of_an_open_recording_leaves_it_open(path: Path) -> None:
    with Recording.open(path) as rec:
        source = ReplaySource(rec, speed=None)
        source.start()
        assert len(_all(source)) == 20  # default block: a twentieth of a second
        source.stop()
        assert rec.n_samples == 1000  # still open
        assert source.recording is rec and source.duration_s == 1.0


def test_bad_replay_arguments(path: Path) -> None:
    with pytest.raises(DaqConfigurationError, match="speed"):
        ReplaySource(path, speed=0.0)
    with pytest.raises(DaqConfigurationError, match="block_size"):
        ReplaySource(path, block_size=0)
    with pytest.raises(DaqConfigurationError, match="on_gap"):
        ReplaySource(path, on_gap="ignore")  # type: ignore[arg-type]
    source = ReplaySource(path)
    with pytest.raises(RuntimeError, match="start it first"):
        source.read_block()
    source.start()
    with pytest.raises(RuntimeError, match="already started"):
        source.start()
    source.stop()
    with pytest.raises(RuntimeError, match="not running"):
        source.read_block()
