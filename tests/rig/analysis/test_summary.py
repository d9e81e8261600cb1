"""The summary of a window of revolutions: a tub the dampers hold is a position, not a response
(no percent errors of amplitudes near zero, no phases), and every summary states the mean
position measured and model."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from rig.analysis.holds import find_holds
from rig.analysis.revolution import ForceFigures, RevolutionFigures
from rig.analysis.summary import HOLDING_NOTE, summarise
from rig.cli.support import _json_safe
from tests.rig.revolution_support import revolution


def _rev(
    number: int,
    amplitude_mm: float,
    model_amplitude_mm: float,
    *,
    mean_x_model_mm: float = 0.0,
) -> RevolutionFigures:
    """A 90 rpm revolution (0.667 s) with the given amplitudes; the measured tub at x +0.04 mm,
    the model at ``mean_x_model_mm``; one damper cell holding 40 N measured, 38 N model."""
    rate = 10_000.0
    length = round(60.0 / 90.0 * rate)
    start = number * length
    error = (model_amplitude_mm - amplitude_mm) / amplitude_mm * 100.0
    return revolution(
        number,
        start,
        start + length,
        rate_hz=rate,
        speed_rpm=90.0,
        amplitude_x_mm=(amplitude_mm, model_amplitude_mm),
        amplitude_y_mm=(0.5 * amplitude_mm, 0.5 * model_amplitude_mm),
        phase_lag_x_deg=(100.0, 102.0),
        phase_lag_y_deg=(60.0, 62.0),
        energy_per_rev_j=(0.002, 0.0022),
        errors_pct=(error, error, 10.0),
        orbit=(0.5, 56.0),
        forces=(ForceFigures("damper_r1", "damper", 15.8, 15.1, -4.4, 40.0, 38.0),),
        mean_x_measured_mm=0.04,
        mean_x_model_mm=mean_x_model_mm,
        mean_y_measured_mm=-0.01,
        mean_y_model_mm=0.02,
    )


def test_a_tub_under_the_floor_is_held_a_position_without_percent_errors() -> None:
    """At 90 rpm the rig's tub moves 0.04 mm (the dampers hold it): the summary says so, has
    no error %, phase lag or orbit figure, and states the position and the cells' mean force."""
    summary = summarise([_rev(i, 0.04, 0.033) for i in range(3)], 2.0)
    assert summary is not None and summary.dampers_holding and summary.model_holding
    assert math.isnan(summary.error_x_pct) and math.isnan(summary.error_y_pct)
    assert math.isnan(summary.energy_error_pct) and math.isnan(summary.forces[0].error_pct)
    assert math.isnan(summary.phase_lag_x_measured_deg) and math.isnan(summary.orbit_error_pct)
    assert summary.mean_x_measured_mm == pytest.approx(0.04)
    text = summary.table()
    assert HOLDING_NOTE in text and "the model's too" in text
    assert "phase lag" not in text and "orbit:" not in text and "-18.4" not in text
    amplitude_x = next(line for line in text.splitlines() if line.startswith("amplitude x"))
    assert amplitude_x.split() == ["amplitude", "x", "(mm)", "0.040", "0.033", "–"]
    assert "damper_r1 mean (N)           40.00     38.00" in text
    # --json: the errors are null, the position and the verdict are there.
    figures = json.loads(json.dumps(_json_safe(summary.as_dict()), allow_nan=False))
    assert figures["dampers_holding"] is True and figures["error_x_pct"] is None
    assert figures["mean_x_measured_mm"] == pytest.approx(0.04)


def test_a_held_rig_whose_model_moves_says_the_model_moves() -> None:
    summary = summarise([_rev(i, 0.04, 1.2) for i in range(3)], 2.0)
    assert summary is not None and summary.dampers_holding and not summary.model_holding
    assert "the model's tub moves: 1.200 mm" in summary.table()


def test_an_orbiting_tub_keeps_its_errors_and_shows_a_model_off_centre() -> None:
    """4.6 mm measured, 5.0 mm model: a response, with its error %; the model's x at +1.19 mm
    (the stepped run-up's 400 rpm hold) is in the table beside the measured +0.04 mm."""
    summary = summarise([_rev(i, 4.6, 5.0, mean_x_model_mm=1.19) for i in range(3)], 2.0)
    assert summary is not None and not summary.dampers_holding
    assert summary.error_x_pct == pytest.approx(8.7, abs=0.1)
    text = summary.table()
    assert HOLDING_NOTE not in text and "phase lag x" in text
    assert "mean position x (mm)         0.040     1.190" in text
    assert "mean position y (mm)        -0.010     0.020" in text


def test_the_floor_is_the_one_given() -> None:
    """The session's ``min_orbit_mm`` decides: 0.04 mm is a response above a 0.01 mm floor."""
    revs = [_rev(i, 0.04, 0.033) for i in range(3)]
    low = summarise(revs, 2.0, still_orbit_mm=0.01)
    assert low is not None and not low.dampers_holding and math.isfinite(low.error_x_pct)


def test_a_hold_of_a_held_tub_says_so_in_its_table() -> None:
    revs = [_rev(i, 0.04, 0.033) for i in range(6)]
    (hold,) = find_holds(revs, 2.0)
    assert hold.figures.dampers_holding
    assert HOLDING_NOTE in hold.table()
    assert hold.as_dict()["dampers_holding"] is True
    (other,) = find_holds(revs, 2.0, still_orbit_mm=0.01)
    assert not other.figures.dampers_holding


def test_a_position_a_hair_below_zero_reads_zero() -> None:
    rev = _rev(0, 4.6, 5.0)
    summary = summarise([dataclasses.replace(rev, mean_x_model_mm=-1e-5)], 2.0)
    assert summary is not None
    assert "mean position x (mm)         0.040     0.000" in summary.table()
