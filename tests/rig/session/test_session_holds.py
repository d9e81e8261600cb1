"""Every steady hold compared: holds found in a run's revolutions (an outlier revolution does not
split one, a ramp is none), one table per hold in the text, ``holds`` and ``run_up`` in --json of
acquire and replay, the summary the hold with the most revolutions; a hold too short for the
steady window is named as not compared (``short_holds``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from rig.analysis.comparison import Comparison
from rig.analysis.holds import (
    Hold,
    ShortHold,
    find_holds,
    find_short_holds,
    longest_hold,
    steady_stretches,
)
from rig.analysis.revolution import RevolutionFigures
from rig.analysis.run_up import run_up
from rig.analysis.summary import Summary
from rig.cli.commands.run_support import result_text
from rig.cli.main import main
from rig.config.profiles import ramp_hold
from rig.session import RunResult
from sim import simulate
from tests.rig.revolution_support import revolution
from tests.rig.session_helpers import config_with, sim_session

STEPS = "time_s,rpm\n0,0\n2,300\n8,300\n9.5,500\n15.5,500\n17,0\n"


def _rev(number: int, start_s: float, rpm: float, amplitude: float = 1.0) -> RevolutionFigures:
    rate = 10_000.0
    duration = 60.0 / rpm
    start = round(start_s * rate)
    end = start + round(duration * rate)
    return revolution(
        number,
        start,
        end,
        rate_hz=rate,
        speed_rpm=rpm,
        amplitude_x_mm=(amplitude, amplitude * 1.1),
        amplitude_y_mm=(amplitude, amplitude),
        phase_lag_x_deg=(10.0, 10.0),
        phase_lag_y_deg=(10.0, 10.0),
        energy_per_rev_j=(2.0 * amplitude, 2.0 * amplitude),
        errors_pct=(10.0, 0.0, 0.0),
        orbit=(0.0, 1.0),
    )


def _run_of(speeds: list[float], amplitudes: list[float] | None = None) -> list[RevolutionFigures]:
    revs: list[RevolutionFigures] = []
    t = 0.0
    for i, rpm in enumerate(speeds):
        rev = _rev(i, t, rpm, amplitudes[i] if amplitudes else 1.0)
        if revs:  # contiguous: each starts where the last ended
            rev = _rev(i, revs[-1].end_index / 10_000.0, rpm, amplitudes[i] if amplitudes else 1.0)
        revs.append(rev)
        t = rev.end_time_s
    return revs


def test_two_holds_are_found_with_their_speeds_and_times() -> None:
    ramp = [100.0 + 10 * i for i in range(20)]  # 100 → 290 rpm, 3.4 %/rev down to 3.5 %
    revs = _run_of([*ramp, *[300.0] * 20, *[320 + 20 * i for i in range(9)], *[500.0] * 30])
    holds = find_holds(revs, 2.0)
    assert [round(h.speed_rpm) for h in holds] == [300, 500]
    first = holds[0]
    assert first.revolutions == 20 and first.duration_s == pytest.approx(4.0, abs=0.01)
    assert first.start_time_s == pytest.approx(revs[20].end_time_s - revs[20].duration_s)
    assert first.end_time_s == pytest.approx(revs[39].end_time_s)
    # Compared over its last 2 s: ten revolutions of 0.2 s.
    assert first.figures.revolutions == 10 and first.figures.steady
    assert holds[1].figures.revolutions == 16  # 2 s at 0.12 s a revolution


def test_an_outlier_revolution_does_not_split_a_hold() -> None:
    speeds = [300.0] * 15 + [294.0] + [300.0] * 15  # one revolution 2 % slow
    holds = find_holds(_run_of(speeds), 2.0)
    assert len(holds) == 1 and holds[0].revolutions == 31


@pytest.mark.parametrize(("rpm", "seed"), [(300.0, 0), (300.0, 4), (450.0, 2)])
def test_one_held_speed_is_one_hold_and_its_revolutions_are_steady(rpm: float, seed: int) -> None:
    """The free vibration the ramp excites beats with the forced orbit for seconds after it: a
    speed that followed the orbit turn by turn wandered ±2 % and split a 300 rpm hold in two."""
    session, _, _ = sim_session(
        config_with(), 12.0, None, profile=ramp_hold(rpm, hold_s=7), seed=seed
    )
    session.run()
    (hold,) = session.holds()
    assert hold.speed_rpm == pytest.approx(rpm, rel=0.005)
    # within the hold, away from the ramps' ends (a hold's last turn may straddle the ramp down)
    held = [r for r in session.revolutions() if hold.start_time_s + 0.5 <= r.end_time_s]
    held = [r for r in held if r.end_time_s <= hold.end_time_s - 0.3]
    assert len(held) >= 15
    assert max(abs(r.speed_rpm - rpm) for r in held) < 0.01 * rpm


def test_a_ramp_a_crawl_and_a_short_hold_are_no_holds() -> None:
    slow_ramp = [300.0 * (1.004**i) for i in range(60)]  # 0.4 %/rev, 27 % in all
    assert find_holds(_run_of(slow_ramp), 2.0) == []
    assert find_holds(_run_of([50.0] * 10), 2.0) == []  # below 60 rpm
    assert find_holds(_run_of([600.0] * 15), 2.0) == []  # 1.5 s


def test_a_ramp_slower_than_the_steady_tolerance_is_no_train_of_holds() -> None:
    """A stretch ends once a revolution strays 1.5 % from the median of the last 20, so a ramp
    at 0.2 %/rev (5 rpm/s at 400 rpm) is cut into stretches of about 3 % and 2 s each: none of
    them is a hold."""
    ramp = [380.0 * (1.002**i) for i in range(200)]  # 380 → 566 rpm over 26 s
    assert find_holds(_run_of(ramp), 2.0) == []
    # A hold at either end of that ramp is still one.
    held = [380.0] * 30 + ramp + [ramp[-1]] * 40
    assert [round(h.speed_rpm) for h in find_holds(_run_of(held), 2.0)] == [380, round(ramp[-1])]


def test_without_a_hold_the_summary_is_not_steady_and_the_text_says_there_is_no_hold() -> None:
    """A slow ramp's stretch lasts the steady window and is still no hold: the summary that
    falls back on it is not steady-state figures, and the result says so."""
    comparison = Comparison(10_000.0, steady_window_s=2.0)
    comparison.revolutions.extend(_run_of([380.0 * (1.002**i) for i in range(200)]))
    summary = comparison.final_summary()
    assert summary is not None and summary.revolutions >= 10
    assert comparison.holds() == [] and not summary.steady
    text = result_text(_result(summary, ()))
    assert "no steady hold" in text and f"not steady at {summary.speed_rpm:.0f} rpm" in text


def test_the_summary_line_names_its_hold_by_number() -> None:
    """Two holds at one speed: the line says which of them the summary is."""
    revs = _run_of([*[400.0] * 20, *[300.0] * 15, *[400.0] * 25])
    holds = find_holds(revs, 2.0)
    assert [round(h.speed_rpm) for h in holds] == [400, 300, 400]
    summary = longest_hold(holds)
    assert summary is not None
    text = result_text(_result(summary.figures, tuple(holds)))
    assert "summary: the hold at 400 rpm (hold 3, " in text


def _result(
    summary: Summary | None, holds: tuple[Hold, ...], short_holds: tuple[ShortHold, ...] = ()
) -> RunResult:
    return RunResult(
        state="finished",
        error=None,
        samples_per_channel=1,
        samples_expected=1,
        samples_lost=0,
        gaps=(),
        revolutions=200,
        summary=summary,
        events=(),
        recordings=(),
        interlock_reason="",
        speed_sources=("orbit",),
        holds=holds,
        short_holds=short_holds,
    )


def test_the_run_up_curve_bins_the_rising_revolutions_by_speed() -> None:
    rising = [100.0 + 5 * i for i in range(40)]  # 100 → 295 rpm
    amplitudes = [s / 100.0 for s in rising]
    down = [250.0, 200.0, 150.0]
    points = run_up(_run_of([*rising, 295.0, *down], [*amplitudes, 2.95, 1.0, 1.0, 1.0]))
    speeds = [p.speed_rpm for p in points]
    assert speeds == sorted(speeds) and len(points) == len({round(s / 20) for s in rising})
    assert sum(p.revolutions for p in points) == 40  # up to the first at the top, not after
    for p in points:  # the mean of its bin: amplitude = speed / 100 here
        assert p.amplitude_x_measured_mm == pytest.approx(p.speed_rpm / 100.0)
        assert p.amplitude_x_model_mm == pytest.approx(1.1 * p.speed_rpm / 100.0)


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    code = main(list(argv))
    text, _ = capsys.readouterr()
    assert code in (0, 3)
    return json.loads(text)


def test_acquire_and_replay_compare_every_hold(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    profile = tmp_path / "steps.csv"
    profile.write_text(STEPS)
    out = tmp_path / "steps.h5"
    live = _json(
        capsys, "acquire", "--fast", "--profile", str(profile), "--json", "--out", str(out)
    )
    holds = live["holds"]
    assert [round(h["speed_rpm"] / 10) * 10 for h in holds] == [300, 500]
    # Each hold from where the drive reaches the speed to where the next ramp starts.
    assert holds[0]["start_time_s"] == pytest.approx(2.0, abs=0.3)
    assert holds[0]["end_time_s"] == pytest.approx(8.0, abs=0.3)
    assert holds[1]["start_time_s"] == pytest.approx(9.5, abs=0.4)
    assert holds[1]["end_time_s"] == pytest.approx(15.5, abs=0.3)
    for h in holds:
        assert {"speed_rpm", "start_time_s", "end_time_s", "revolutions"} <= h.keys()
        assert {"amplitude_x_measured_mm", "amplitude_y_model_mm", "forces"} <= h.keys()
        assert h["revolutions"] >= h["window_revolutions"] > 0
    # The summary is the longer hold's comparison.
    summary = live["summary"]
    assert summary["speed_rpm"] == holds[1]["window_speed_rpm"]
    assert summary["amplitude_x_measured_mm"] == holds[1]["amplitude_x_measured_mm"]
    # The model's amplitude in each hold is the model's own steady state at that speed.
    for h in holds:
        steady = simulate(speed=h["window_speed_rpm"], duration_s=8.0).steady
        assert h["amplitude_x_model_mm"] == pytest.approx(steady.amplitude_x_m * 1e3, rel=0.03)
        assert h["amplitude_y_model_mm"] == pytest.approx(steady.amplitude_y_m * 1e3, rel=0.03)
    run_up_points = live["run_up"]
    speeds = [p["speed_rpm"] for p in run_up_points]
    assert speeds == sorted(speeds) and speeds[-1] >= 480
    replayed = _json(capsys, "replay", str(out), "--json")
    assert replayed["holds"] == holds and replayed["run_up"] == run_up_points


def test_the_text_result_has_a_table_per_hold(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    profile = tmp_path / "steps.csv"
    profile.write_text(STEPS)
    code = main(["acquire", "--fast", "--profile", str(profile), "--out", str(tmp_path / "t.h5")])
    text, _ = capsys.readouterr()
    assert code in (0, 3)
    assert "hold 1 of 2: hold at 300 rpm" in text and "hold 2 of 2: hold at 500 rpm" in text
    assert text.count("amplitude x (mm)") == 2 and text.count("energy per rev (J)") == 2
    assert "summary: the hold at 500 rpm" in text
    assert "run-up: " in text


def _ramp(from_rpm: float, to_rpm: float) -> list[float]:
    """A ramp of 5 % a revolution between two speeds, each revolution a stretch of its own and
    none within 3 % of either end (so none joins a hold)."""
    count = math.ceil(math.log(to_rpm / from_rpm) / math.log(1.05))
    speeds = [from_rpm * (to_rpm / from_rpm) ** (i / count) for i in range(1, count)]
    return [v for v in speeds if min(abs(v / from_rpm - 1), abs(v / to_rpm - 1)) > 0.03]


def test_a_short_hold_after_a_long_one_is_named_with_its_speed_times_and_reason() -> None:
    revs = _run_of([*[300.0] * 20, *_ramp(300.0, 600.0), *[600.0] * 15])  # 4 s, then 1.5 s
    assert [round(h.speed_rpm) for h in find_holds(revs, 2.0)] == [300]
    (short,) = find_short_holds(revs, 2.0)
    first = revs[-15]
    assert short == ShortHold(
        600.0,
        first.end_time_s - first.duration_s,
        revs[-1].end_time_s,
        15,
        "shorter than the 2.0 s steady window",
    )
    assert short.duration_s == pytest.approx(1.5)
    assert short.as_dict() == {
        "speed_rpm": 600.0,
        "start_time_s": short.start_time_s,
        "end_time_s": short.end_time_s,
        "revolutions": 15,
        "reason": "shorter than the 2.0 s steady window",
    }


def test_a_short_hold_between_two_long_ones_is_named_in_time_order() -> None:
    speeds = [
        *[300.0] * 20,
        *_ramp(300.0, 500.0),
        *[500.0] * 10,  # 1.2 s
        *_ramp(500.0, 700.0),
        *[700.0] * 30,
    ]
    revs = _run_of(speeds)
    holds = find_holds(revs, 2.0)
    assert [round(h.speed_rpm) for h in holds] == [300, 700]
    (short,) = find_short_holds(revs, 2.0)
    assert short.speed_rpm == 500.0 and short.revolutions == 10
    assert holds[0].end_time_s < short.start_time_s < short.end_time_s < holds[1].start_time_s
    # Its line in the text, between the two holds' tables.
    text = result_text(_result(holds[1].figures, tuple(holds), (short,)))
    line = (
        f"hold at 500 rpm, 1.2 s (t {short.start_time_s:.1f}–{short.end_time_s:.1f} s): "
        "not compared, shorter than the 2.0 s steady window"
    )
    assert text.index("hold 1 of 2: ") < text.index(line) < text.index("hold 2 of 2: ")


@pytest.mark.parametrize(
    "ramp",
    [
        [300.0 * (1.004**i) for i in range(60)],  # 0.4 %/rev: stretches of 1.4 s
        [600.0 * (1.002**i) for i in range(150)],  # 0.2 %/rev at 600 rpm: 1.1-1.5 s
    ],
)
def test_a_ramp_gives_no_short_holds(ramp: list[float]) -> None:
    revs = _run_of(ramp)
    # Its stretches are steady, fast enough and as long as a short hold: only the ramp's
    # trend tells them from one.
    lengths = [s[-1].end_time_s - s[0].end_time_s + s[0].duration_s for s in steady_stretches(revs)]
    assert any(1.0 <= length < 1.9 for length in lengths)
    assert find_short_holds(revs, 2.0) == []


def test_a_hold_just_under_the_window_is_short_and_just_over_is_compared() -> None:
    under = _run_of([600.0] * 18)  # 1.8 s
    assert find_holds(under, 2.0) == [] and len(find_short_holds(under, 2.0)) == 1
    over = _run_of([600.0] * 21)  # 2.1 s
    assert len(find_holds(over, 2.0)) == 1 and find_short_holds(over, 2.0) == []


def test_a_hold_shorter_than_half_the_window_or_three_revolutions_is_not_named() -> None:
    assert find_short_holds(_run_of([600.0] * 9), 2.0) == []  # 0.9 s
    assert len(find_short_holds(_run_of([600.0] * 11), 2.0)) == 1  # 1.1 s
    assert find_short_holds(_run_of([80.0] * 2), 2.0) == []  # 1.5 s in two revolutions
    assert len(find_short_holds(_run_of([110.0] * 3), 2.0)) == 1  # 1.6 s in three


def test_a_short_hold_below_the_slowest_hold_speed_is_not_named() -> None:
    # A 5 s window: three revolutions last half of it at 50 and at 70 rpm alike.
    assert find_short_holds(_run_of([50.0] * 3), 5.0) == []  # below 60 rpm: a crawl
    (short,) = find_short_holds(_run_of([70.0] * 3), 5.0)
    assert short.reason == "shorter than the 5.0 s steady window"


SHORT_AFTER_LONG = "time_s,rpm\n0,0\n2.7,400\n6.7,400\n9.7,800\n11.2,800\n12,0\n"


def test_acquire_and_replay_name_the_hold_too_short_to_compare(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """400 rpm for 4 s, then 800 rpm for 1.5 s (the ramps within the drive's 150 rpm/s): the
    first is compared, the second named as not compared, live and in the replay alike."""
    profile = tmp_path / "short.csv"
    profile.write_text(SHORT_AFTER_LONG)
    out = tmp_path / "short.h5"
    live = _json(
        capsys, "acquire", "--fast", "--profile", str(profile), "--json", "--out", str(out)
    )
    assert [round(h["speed_rpm"]) for h in live["holds"]] == [400]
    (short,) = live["short_holds"]
    assert short.keys() == {"speed_rpm", "start_time_s", "end_time_s", "revolutions", "reason"}
    assert short["speed_rpm"] == pytest.approx(800.0, rel=0.005)
    assert short["start_time_s"] == pytest.approx(9.7, abs=0.2)
    assert short["end_time_s"] == pytest.approx(11.2, abs=0.1)
    assert short["revolutions"] >= 18  # 1.5 s at 0.075 s a revolution
    assert short["reason"] == "shorter than the 2.0 s steady window"
    replayed = _json(capsys, "replay", str(out), "--json")
    assert replayed["short_holds"] == live["short_holds"]
    assert replayed["holds"] == live["holds"]
    code = main(["replay", str(out)])
    text, _ = capsys.readouterr()
    assert code in (0, 3)
    duration = short["end_time_s"] - short["start_time_s"]
    line = (
        f"hold at 800 rpm, {duration:.1f} s (t {short['start_time_s']:.1f}–"
        f"{short['end_time_s']:.1f} s): not compared, shorter than the 2.0 s steady window"
    )
    assert text.index("hold 1 of 1: hold at 400 rpm") < text.index(line)
    assert text.index(line) < text.index("summary: the hold at 400 rpm")


def _up_and_down(rpm_per_rev: float, top_revolutions: int = 0) -> list[RevolutionFigures]:
    """400 rpm up to 1000 rpm and straight down again at ``rpm_per_rev``, held at the top for
    ``top_revolutions``."""
    up = [400.0 + rpm_per_rev * i for i in range(round(600 / rpm_per_rev) + 1)]
    return _run_of([*up, *[1000.0] * top_revolutions, *reversed(up[:-1])])


@pytest.mark.parametrize("rpm_per_rev", [1.0, 2.0, 4.0])  # 17-67 rpm/s at the top
def test_the_top_of_a_slow_ramp_up_and_down_is_no_hold(rpm_per_rev: float) -> None:
    """The ramp is slow enough that a stretch follows it (each revolution within the
    tolerance of the last 20's median) over the top and down again: the stretch has no trend
    between its thirds, as it rises and falls as much, but its speed spans several times the
    tolerance, which no hold's does. Cut against anchored medians, its pieces are the ramp's."""
    revs = _up_and_down(rpm_per_rev)
    assert find_holds(revs, 2.0) == []
    assert find_short_holds(revs, 2.0) == []


@pytest.mark.parametrize("rpm_per_rev", [0.5, 1.0, 2.0, 4.0])
def test_a_hold_a_slow_ramp_leads_into_is_one(rpm_per_rev: float) -> None:
    (hold,) = find_holds(_up_and_down(rpm_per_rev, top_revolutions=40), 2.0)
    assert hold.speed_rpm == pytest.approx(1000.0, rel=0.002)
    # and at most the ramp's revolutions within the tolerance of 1000 rpm on either side
    assert 40 <= hold.revolutions <= 40 + 2 * 15.0 / rpm_per_rev + 2
