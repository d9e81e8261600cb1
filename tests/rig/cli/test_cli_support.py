"""The options' one number parser, NAME=VALUE pairs and --map, and the one-line parser."""

from __future__ import annotations

import argparse

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig.cli.support import OneLineParser, channel_map, channel_map_dict, name_value
from rig.user_input import (
    MAX_LIST_VALUES,
    MAX_MAGNITUDE,
    CommandError,
    number,
    number_list,
    whole_number_type,
)


def _refused(function: object, *args: object, **kwargs: object) -> str:
    with pytest.raises(argparse.ArgumentTypeError) as caught:
        function(*args, **kwargs)  # type: ignore[operator]
    return str(caught.value)


def test_numbers_within_their_limits() -> None:
    assert number("2.5") == 2.5 and number(" 1e3 ") == 1000.0
    assert number("0", minimum=0) == 0.0 and number("600", maximum=600) == 600.0
    assert _refused(number, "abc") == "'abc' is not a number"
    assert _refused(number, "") == "'' is not a number"
    # Other scripts' digits: no rig file (TOML) reads them either.
    assert _refused(number, "١٢") == "'١٢' is not a number"
    for text in ("nan", "inf", "-inf", "1e999"):
        assert _refused(number, text) == f"{text}: must be a finite number"
    assert _refused(number, "0", above=0) == "0: must be > 0"
    assert _refused(number, "-1", minimum=0, unit="rpm") == "-1: must be >= 0 rpm"
    assert _refused(number, "601", maximum=600, unit="s", why="a long run") == (
        "601: must be <= 600 s (a long run)"
    )
    parse = whole_number_type(minimum=1)
    assert parse("4") == 4
    assert _refused(parse, "2.5") == "'2.5' is not a whole number"
    assert _refused(parse, "0") == "0: must be >= 1"


def test_no_number_beyond_the_bound_passes_whatever_the_limits() -> None:
    bound = f"must be within ±{MAX_MAGNITUDE:g} s (no quantity of the rig is larger)"
    for text in ("1e308", "-1e308", "1e13"):
        assert _refused(number, text, unit="s") == f"{text}: {bound}"
    long = "9" * 400  # beyond a float: infinite, and said in a line of its own length
    assert _refused(number, long) == f"{'9' * 20}…{'9' * 10}: must be a finite number"
    assert number(f"{MAX_MAGNITUDE:g}") == MAX_MAGNITUDE
    # A caller's own maximum is said first: it is the rule the user needs.
    assert _refused(number, "1e308", maximum=600, unit="s") == "1e308: must be <= 600 s"
    whole = whole_number_type(minimum=0)
    huge = "1" + "0" * 30
    rule = "must be within ±1e+12 (no quantity of the rig is larger)"
    assert _refused(whole, huge) == f"{huge}: {rule}"


@settings(max_examples=60, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_every_accepted_number_is_finite_and_within_the_bound(value: float) -> None:
    try:
        parsed = number(repr(value))
    except argparse.ArgumentTypeError:
        assert not (abs(value) <= MAX_MAGNITUDE)
    else:
        assert parsed == value and abs(parsed) <= MAX_MAGNITUDE
        # The products the commands form stay exact integers.
        assert abs(round(parsed * 1.25e6)) < 2**63


def test_number_lists_and_ranges() -> None:
    assert number_list("600,800") == [600.0, 800.0]
    assert number_list("10:45:5") == [10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0]
    assert number_list("0:1:0.25, 5") == [0.0, 0.25, 0.5, 0.75, 1.0, 5.0]
    assert _refused(number_list, "10:5:1") == "'10:5:1': STOP must not be below START"
    assert _refused(number_list, "1:2") == (
        "'1:2': expected START:STOP:STEP (e.g. 10:45:5) or numbers separated by commas"
    )
    assert _refused(number_list, "0:1:0") == "0: must be > 0"
    assert _refused(number_list, "0:1e11:1e-300") == (
        f"'0:1e11:1e-300': more than {MAX_LIST_VALUES:,} values (check the step)"
    )
    assert len(number_list(f"1:{MAX_LIST_VALUES}:1")) == MAX_LIST_VALUES
    assert _refused(number_list, "1,nan") == "nan: must be a finite number"
    assert _refused(number_list, "0:6000:1000", maximum=5000) == "6000: must be <= 5000"


def test_pairs_and_the_channel_map() -> None:
    assert name_value("spring_right=162", "LOAD", "x=1") == ("spring_right", "162")
    assert _refused(name_value, "spring_right", "LOAD", "spring_right=162") == (
        "'spring_right': expected NAME=LOAD, e.g. spring_right=162"
    )
    assert _refused(name_value, "=3", "LOAD", "a=1") == "'=3': expected NAME=LOAD, e.g. a=1"
    assert channel_map("lvdt_x=Group/Dev1_ai0") == ("lvdt_x", "Group/Dev1_ai0")
    expected = "'lvdt_x': expected NAME=TDMS_CHANNEL, e.g. lvdt_x=Dev1_ai0 or lvdt_x=Group/Dev1_ai0"
    assert _refused(channel_map, "lvdt_x") == expected
    assert channel_map_dict(None) is None
    assert channel_map_dict([("a", "x"), ("b", "y"), ("a", "x")]) == {"a": "x", "b": "y"}
    with pytest.raises(CommandError, match=r"^--map a=y: a is already mapped to 'x'$"):
        channel_map_dict([("a", "x"), ("a", "y")])


def test_a_command_line_mistake_is_one_line_with_a_hint(
    capsys: pytest.CaptureFixture[str],
) -> None:
    parser = OneLineParser(prog="hwm thing")
    parser.add_argument("--n", type=whole_number_type(minimum=1))
    with pytest.raises(SystemExit) as exit_:
        parser.parse_args(["--n", "0"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err == (
        "hwm thing: error: argument --n: 0: must be >= 1 (see 'hwm thing --help')\n"
    )
