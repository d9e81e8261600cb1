"""The holds `hwm plot` draws are the holds the run's table quotes (one hold detector).

The recordings are the runs on which the figures' old rule (a block's mean speed within 1 % or
2 rpm of the stretch's first block, at 30 rpm or more) and the table's
(``rig.analysis.holds.find_holds``: revolutions within 1.5 % of their median, 60 rpm or more,
no slow ramp) found different holds: a slow ramp (the old rule drew holds of several seconds
in it), a hold at 40 rpm (drawn, not quoted), and a hold followed by a drift (the old rule
drew two 2 s "holds" in the drift)."""

from __future__ import annotations

from pathlib import Path

import pytest

from recordings import Recording
from rig.cli.main import main
from rig.replay.capture import ReplayedRun, replay_run
from rig.replay.stored_run import read_run

PROFILES = {
    # 0 -> 300 rpm in 2 s, then 300 -> 309 rpm over 15 s: a ramp of 0.6 rpm/s.
    "slow_ramp": ([0.0, 2.0, 17.0], [0.0, 300.0, 309.0]),
    # 40 rpm for 8 s: the drum turns, but too slowly for a hold the table compares.
    "hold_40_rpm": ([0.0, 1.0, 9.0], [0.0, 40.0, 40.0]),
    # 500 rpm held 5 s, then drifting up by 4 rpm/s for 6 s.
    "hold_then_drift": ([0.0, 4.0, 9.0, 15.0], [0.0, 500.0, 500.0, 524.0]),
}


def _record(folder: Path, name: str) -> Path:
    times, rpm = PROFILES[name]
    profile = folder / f"{name}.csv"
    profile.write_text(
        "time_s,rpm\n" + "".join(f"{t:g},{v:g}\n" for t, v in zip(times, rpm, strict=True)),
        encoding="utf-8",
    )
    out = folder / f"{name}.h5"
    args = ["acquire", "--device", "sim", "--fast", "--profile", str(profile)]
    args += ["--rate", "2000", "--seed", "4", "--out", str(out), "--json"]
    assert main(args) == 0
    return out


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("holds")
    return {name: _record(folder, name) for name in PROFILES}


def _drawn(run: ReplayedRun) -> list[tuple[float, float, float]]:
    return [(h.start_s, h.end_s, h.rpm) for h in run.holds]


def _stored_table(path: Path) -> list[tuple[float, float, float]]:
    with Recording.open(path) as rec:
        columns = rec.holds
    assert columns is not None
    return [
        (float(a), float(b), float(v))
        for a, b, v in zip(
            columns["start_time_s"], columns["end_time_s"], columns["speed_rpm"], strict=True
        )
    ]


@pytest.mark.parametrize("name", list(PROFILES))
def test_the_figures_draw_the_holds_the_table_quotes(
    recordings: dict[str, Path], name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = recordings[name]
    replayed = replay_run(path)
    assert replayed.result is not None
    table = [(h.start_time_s, h.end_time_s, h.speed_rpm) for h in replayed.result.holds]
    assert _drawn(replayed) == table
    # Read from the recording: the live run's table, kept in the file, and the replay's are
    # the same holds.
    read = read_run(path)
    assert read.origin == "recording"
    assert _drawn(read) == _stored_table(path)
    assert [(a, b) for a, b, _ in _drawn(read)] == [(a, b) for a, b, _ in table]
    for (_, _, v), (_, _, w) in zip(_drawn(read), table, strict=True):
        assert v == pytest.approx(w, rel=1e-6)


def test_a_slow_ramp_a_slow_hold_and_a_drift_are_no_holds(recordings: dict[str, Path]) -> None:
    """What the table's rule says on these runs (and the figures now with it): a ramp of
    0.6 rpm/s is no hold (the old rule drew three, 2-9 s long, in it), 40 rpm is under the
    60 rpm of a hold (the old rule drew 1-9 s), and of the 500 rpm hold and the drift of 4 rpm/s
    after it only the hold is one, ending within a second of the drift's start at 9 s (the old
    rule drew two more at 508 and 516 rpm, 2 s each, in the drift)."""
    assert read_run(recordings["slow_ramp"]).holds == ()
    assert read_run(recordings["hold_40_rpm"]).holds == ()
    (hold,) = read_run(recordings["hold_then_drift"]).holds
    assert hold.rpm == pytest.approx(500.0, rel=0.01)
    assert 3.5 <= hold.start_s <= 5.0
    assert 9.0 <= hold.end_s <= 10.5
