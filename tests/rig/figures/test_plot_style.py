"""One look for every picture: a hue per quantity kind, measured solid, model dashed."""

from __future__ import annotations

import re
from typing import get_args

from rig.figures.style import hue, span_text, style, window_title
from rig.kinds import Kind, kind_of_channel


def test_measured_and_model_share_a_hue_and_differ_by_the_line() -> None:
    for kind in get_args(Kind):
        measured, model = style(kind, "measured"), style(kind, "model")
        assert measured.colour == model.colour
        assert not measured.dashed
        assert model.dashed
        assert model.matplotlib["linestyle"] == "--"
        assert measured.matplotlib["linestyle"] == "-"


def test_every_kind_has_its_own_colour() -> None:
    colours = [hue(kind) for kind in get_args(Kind)]
    assert len(set(colours)) == len(colours)
    assert all(re.fullmatch(r"#[0-9a-fA-F]{6}", c) for c in colours)


def test_several_cells_of_one_kind_get_distinct_shades() -> None:
    shades = [hue("damper_force", i) for i in range(5)]
    assert len(set(shades)) == 5
    assert shades[0] == hue("damper_force")


def test_channels_map_to_their_kind() -> None:
    assert kind_of_channel("lvdt", "x") == "displacement_x"
    assert kind_of_channel("lvdt", "y") == "displacement_y"
    assert kind_of_channel("spring_cell") == "spring_force"
    assert kind_of_channel("damper_cell") == "damper_force"
    assert kind_of_channel("voltage") == "voltage"


def test_a_title_says_simulated_only_when_it_is() -> None:
    assert window_title("run.h5", 0.0, 60.0, True) == "run.h5, 0.0–60.0 s — SIMULATED"
    assert "SIMULATED" not in window_title("run.h5", 0.0, 60.0, False)


def test_a_short_windows_title_has_the_decimals_its_length_needs() -> None:
    """At one decimal a 50 ms window read "2.0–2.1 s"."""
    assert window_title("run.h5", 4.0, 5.5, False) == "run.h5, 4.0–5.5 s"
    assert window_title("run.h5", 2.03, 2.08, False) == "run.h5, 2.030–2.080 s"
    assert window_title("run.h5", 0.0, 0.5, False) == "run.h5, 0.00–0.50 s"
    assert window_title("run.h5", 7.9998, 8.0, False) == "run.h5, 7.9998–8.0000 s"
    assert span_text(0.0, 10.0, 2) == "0.00–10.00"  # at least the decimals asked for
    assert span_text(2.003, 2.008, 2) == "2.0030–2.0080"
    assert span_text(5.0, 5.01) == "5.000–5.010"  # 5.01 - 5.0 is 0.00999...
