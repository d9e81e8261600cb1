"""Spin profiles: the default washing spin-up, --rpm, CSV and TOML files, and their errors."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rig.config import default_config_path, load_config
from rig.config.profiles import (
    STEADY_WINDOW_S,
    ProfileError,
    SpinProfile,
    drive_follows,
    for_run_length,
    from_table,
    hold_s,
    load_csv,
    load_profile_file,
    ramp_hold,
    washing_spin_up,
)


def test_washing_spin_up() -> None:
    p = washing_spin_up()
    assert p.duration_s == 20.0 and p.max_rpm == 600.0
    assert p.rpm_at(3.0) == 90.0 and p.rpm_at(12.0) == 600.0 and p.rpm_at(25.0) == 0.0
    assert p.rpm_at(7.5) == pytest.approx(345.0)


def test_ramp_hold_and_run_length() -> None:
    p = ramp_hold(800, ramp_s=5, hold_s=10, ramp_down_s=4)
    assert p.times_s == (0.0, 5.0, 15.0, 19.0) and p.rpm == (0.0, 800.0, 800.0, 0.0)
    q = for_run_length(600, 20)
    assert q.duration_s == pytest.approx(20.0) and q.max_rpm == 600
    short = for_run_length(600, 5)
    # Too short for the gentle ramp and ramp down: reach speed in 40 % of the run, then hold.
    assert short.times_s == (0.0, 2.0, 5.0) and short.rpm == (0.0, 600.0, 600.0)
    rest = for_run_length(0, 3)
    assert rest.max_rpm == 0.0 and rest.duration_s == 3.0
    with pytest.raises(ProfileError, match="--rpm -5"):
        for_run_length(-5, 10)
    with pytest.raises(ProfileError, match="rpm = -1"):
        ramp_hold(-1)


# ``--rpm N --seconds S``: the hold never shrinks as the run grows (no cliff where the gentle
# shape takes over); the drive note says when the drum cannot reach the speed within the run.


@pytest.mark.parametrize("rpm", [90.0, 300.0, 500.0, 600.0, 1000.0, 1400.0])
def test_the_hold_never_shrinks_as_the_run_grows(rpm: float) -> None:
    holds = [hold_s(for_run_length(rpm, s)) for s in np.arange(0.5, 40.0, 0.05)]
    steps = np.diff(holds)
    assert np.all(steps >= -1e-9), f"the hold shrinks at {rpm} rpm: {min(steps)}"
    assert holds[-1] > holds[0]


def test_at_600_rpm_half_a_second_more_run_never_means_less_hold() -> None:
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


def test_profile_must_start_at_zero_and_increase() -> None:
    with pytest.raises(ProfileError, match="at 0 s"):
        SpinProfile("p", (1.0, 2.0), (0.0, 1.0))
    with pytest.raises(ProfileError, match="strictly increasing"):
        SpinProfile("p", (0.0, 2.0, 2.0), (0.0, 1.0, 1.0))


def test_csv(tmp_path: Path) -> None:
    f = tmp_path / "spin.csv"
    f.write_text("time_s,rpm\n# a comment\n0,0\n5,400\n10,400\n12,0\n")
    p = load_csv(f)
    assert p.times_s == (0, 5, 10, 12) and p.max_rpm == 400
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n1,x\n")
    assert _error(load_csv, bad) == f"{bad}:2: '1,x' is not two numbers"
    bad.write_text("0,0\n1,nan\n")
    assert _error(load_csv, bad) == f"{bad}:2: rpm nan: must be a finite number"
    bad.write_text("0,0\n1e308,200\n")
    assert _error(load_csv, bad) == (
        f"{bad}:2: time_s 1e308: must be <= 86400 s (a profile lasts at most a day)"
    )
    bad.write_text("0,0\n5,1e308\n")
    assert _error(load_csv, bad) == (
        f"{bad}:2: rpm 1e308: must be <= 5000 rpm (the model runs up to 5000 rpm)"
    )
    bad.write_text("0,0,1\n")
    assert _error(load_csv, bad) == f"{bad}:1: expected 'time_s,rpm', got '0,0,1'"
    (tmp_path / "empty.csv").write_text("time_s,rpm\n")
    assert _error(load_csv, tmp_path / "empty.csv") == (
        f"profile file {tmp_path / 'empty.csv'}: no 'time_s,rpm' rows"
    )
    missing = tmp_path / "missing.csv"
    assert _error(load_csv, missing) == f"{missing}: no such profile file"
    latin = tmp_path / "latin.csv"
    latin.write_bytes(b"time_s,rpm\n0,0\n# caf\xe9\n")
    assert _error(load_csv, latin) == f"{latin} is not UTF-8 text (byte 0xe9 at offset 20)"


def _error(function: Any, *args: Any) -> str:
    with pytest.raises(ProfileError) as caught:
        function(*args)
    return str(caught.value)


RAMP_KEYS = "hold_s, kind, ramp_down_s, ramp_s, rpm"


def test_toml_and_tables(tmp_path: Path) -> None:
    f = tmp_path / "p.toml"
    f.write_text('[profile]\nkind = "points"\ntimes_s = [0, 4, 8]\nrpm = [0, 500, 500]\n')
    assert load_profile_file(f).max_rpm == 500
    # named for its file, as a CSV profile is (it was "rig file profile" in the recording)
    assert load_profile_file(f).name == "p.toml"
    f.write_text('kind = "points"\ntimes_s = [0, 4, 8]\nrpm = [0, 500, 500]\n')  # no [profile]
    assert load_profile_file(f).max_rpm == 500
    (tmp_path / "s.csv").write_text("0,0\n2,100\n")
    assert from_table({"kind": "csv", "file": "s.csv"}, "profile", tmp_path).max_rpm == 100
    assert from_table({"kind": "ramp", "rpm": 300}, "profile", None).max_rpm == 300
    assert from_table({}, "profile", None) == washing_spin_up()
    assert _error(from_table, {"kind": "ramp", "rpm": 300, "hold": 3}, "profile", None) == (
        f"profile.hold: unknown key (did you mean 'hold_s'?); [profile] (kind = 'ramp') takes "
        f"{RAMP_KEYS}"
    )
    assert _error(from_table, {"kind": "ramp"}, "profile", None) == (
        "profile.rpm: missing (the target rpm)"
    )
    assert _error(from_table, {"kind": "ramp", "rpm": 9000}, "profile", None) == (
        "profile.rpm = 9000: must be <= 5000 (the model runs up to 5000 rpm)"
    )
    table = {"kind": "points", "times_s": [0, "a"], "rpm": [0, 1]}
    assert _error(from_table, table, "profile", None) == (
        "profile.times_s[1] = 'a': must be a number"
    )
    table = {"kind": "points", "times_s": [0, 1, 2], "rpm": [0, 1]}
    assert _error(from_table, table, "profile", None) == (
        "profile: times_s has 3 points and rpm 2; give one speed per time"
    )
    table = {"kind": "points", "times_s": [0, 1], "rpm": [0, -1]}
    assert _error(from_table, table, "profile", None) == (
        "profile.rpm[1] = -1: must be between 0 and 5000 (the model runs up to 5000 rpm)"
    )
    (tmp_path / "bad.toml").write_text("[profile\n")
    assert _error(load_profile_file, tmp_path / "bad.toml").startswith(
        f"{tmp_path / 'bad.toml'}: not valid TOML ("
    )


def test_a_table_without_its_kind_lists_the_kinds_and_their_keys(tmp_path: Path) -> None:
    f = tmp_path / "p.toml"
    f.write_text("rpm = 700\n")
    assert _error(load_profile_file, f) == (
        f"{f}: kind: missing (one of 'washing' (no other key), 'ramp' (with hold_s, ramp_down_s, "
        "ramp_s, rpm), 'points' (with rpm, times_s), 'csv' (with file))"
    )
    f.write_text('[profile]\nkind = "washing"\nrpm = 700\n')
    assert _error(load_profile_file, f) == (
        f"{f}: profile.rpm: unknown key; [profile] (kind = 'washing') takes kind (kind = 'ramp' "
        "or kind = 'points' takes rpm)"
    )
    f.write_text('[profile]\nkind = "ramp"\nrpm = 700\n[device]\nsample_rate_hz = 1.0\n')
    assert _error(load_profile_file, f) == (
        f"{f}: a profile file holds a [profile] table and nothing else (found device)"
    )


def test_a_note_when_the_profile_ramps_faster_than_the_drive() -> None:
    assert drive_follows(washing_spin_up(), 150.0, 300.0) == ""
    note = drive_follows(for_run_length(600.0, 5.0), 150.0, 300.0)
    assert note.endswith("600 rpm is reached at 4.0 s, not 2 s")


def test_a_top_speed_reached_on_time_names_the_stretch_the_drive_cannot_follow() -> None:
    # 0 -> 500 rpm in 10 s (50 rpm/s, within the drive), then down to 0 in 0.5 s (1000 rpm/s).
    profile = SpinProfile("fast stop", (0.0, 10.0, 10.5), (0.0, 500.0, 0.0))
    note = drive_follows(profile, 150.0, 300.0)
    assert note == (
        "the drive ramps at 150 rpm/s (brakes at 300): 500 rpm is reached on time at 10 s, "
        "but the drum lags where the profile changes faster (up to 50 rpm/s up, "
        "1000 rpm/s down)"
    )


EXAMPLES = Path(__file__).resolve().parents[3] / "examples" / "profiles"


@pytest.mark.parametrize(
    ("name", "duration_s", "top_rpm", "holds"),
    [
        ("washing-cycle.toml", 58.0, 800.0, {90.0: 7.0, 400.0: 12.0, 800.0: 16.0}),
        ("run-up-in-steps.csv", 48.0, 800.0, {200.0: 8.0, 400.0: 8.0, 600.0: 8.0, 800.0: 8.0}),
        ("spin-down.toml", 50.0, 1000.0, {1000.0: 10.0}),
    ],
)
def test_the_example_profiles_load_as_documented(
    name: str, duration_s: float, top_rpm: float, holds: dict[float, float]
) -> None:
    profile = load_profile_file(EXAMPLES / name)
    assert profile.duration_s == duration_s and profile.max_rpm == top_rpm
    points = list(zip(profile.times_s, profile.rpm, strict=True))
    for rpm, seconds in holds.items():
        held = [t1 - t0 for (t0, r0), (t1, r1) in itertools.pairwise(points) if r0 == r1 == rpm]
        assert held == [seconds], (name, rpm)
    assert profile.rpm[-1] == 0.0  # every example ends at rest
    assert drive_follows(profile, 150.0, 300.0) == ""  # within the default drive's ramps


def test_a_profile_file_of_points_is_named_by_its_file_and_the_rig_files_by_the_rig_file(
    tmp_path: Path,
) -> None:
    """The name goes into the run's header and the recording's ``profile`` property: a points
    table read with ``--profile`` was called "rig file profile"."""
    assert load_profile_file(EXAMPLES / "washing-cycle.toml").name == "washing-cycle.toml"
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text(
        default_config_path()
        .read_text(encoding="utf-8")
        .replace('kind = "washing"\n', 'kind = "points"\ntimes_s = [0, 5]\nrpm = [0, 300]\n', 1)
    )
    assert load_config(rig_file).profile.name == "rig file profile"
