"""``--rpm N --seconds S``: the hold never shrinks as the run grows (no cliff where the gentle
shape takes over); the drive note says when the drum cannot reach the speed within the run."""

from __future__ import annotations

import numpy as np
import pytest

from rig.profiles import STEADY_WINDOW_S, drive_follows, for_run_length, hold_s


@pytest.mark.parametrize("rpm", [90.0, 300.0, 500.0, 600.0, 1000.0, 1400.0])
def test_the_hold_never_shrinks_as_the_run_grows(rpm: float) -> None:
    holds = [hold_s(for_run_length(rpm, s)) for s in np.arange(0.5, 40.0, 0.05)]
    steps = np.diff(holds)
    assert np.all(steps >= -1e-9), f"the hold shrinks at {rpm} rpm: {min(steps)}"
    assert holds[-1] > holds[0]


def test_the_reviewer_s_cliff_at_600_rpm_is_gone() -> None:
    at_9_5 = for_run_length(600, 9.5)
    at_10 = for_run_length(600, 10)
    assert hold_s(at_10) >= hold_s(at_9_5) >= STEADY_WINDOW_S
    assert hold_s(at_10) >= 5.0  # steady window + the 3 s ramp-down, not "hold 1 s"
    assert at_10.rpm[-1] == 600.0  # the short shape: hold to the end, the stop brings it to 0


def test_the_gentle_shape_only_with_room_for_the_steady_window_and_ramp_down() -> None:
    # 600 rpm: ramp up 6 s, down 3 s; the gentle shape needs a hold of 2 + 3 s.
    assert for_run_length(600, 13.9).rpm[-1] == 600.0
    gentle = for_run_length(600, 14.0)
    assert gentle.rpm[-1] == 0.0 and gentle.name == "ramp to 600 rpm, hold 5 s"
    assert hold_s(for_run_length(600, 20)) == pytest.approx(11.0)
    short = for_run_length(600, 3)
    assert short.times_s == (0.0, pytest.approx(1.2), 3.0)  # ramp over 40 % of a short run


def test_the_note_never_names_a_time_after_the_run() -> None:
    short = for_run_length(600, 3)
    note = drive_follows(short, 150, 300, 3)
    assert note.endswith("the drive does not reach 600 rpm within the 3 s run (it gets to 450 rpm)")
    assert "reached at" not in note
    five = drive_follows(for_run_length(600, 5), 150, 300, 5)
    assert five.endswith("600 rpm is reached at 4.0 s, not 2 s")
