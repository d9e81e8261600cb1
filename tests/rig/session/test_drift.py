"""Drift watched live: a worn simulated rig flagged and named, a matched one left alone, the
steady-hold rule that arms it, and what an unfitted model says."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from daq import Block
from rig.config import ConfigError, RigConfig, model_digest, parse_config
from rig.config.profiles import SpinProfile
from rig.kinds import drift_figure_names
from rig.session.context import BlockContext
from rig.session.drift import why_not_watched
from rig.session.steady import SteadySpeed
from tests.rig.session_helpers import config_with, sim_session

CELLS = ["damper_r1", "damper_l1", "damper_l2"]
AXES = [(1.0, 0.0), (-1.0, 0.0), (-1.0, 0.0)]  # 1R2L: the two left dampers on one axis


def fitted_matched(wear: dict[str, Any] | None = None, rate: float = 2000.0) -> RigConfig:
    """The bundled rig with its simulated truth equal to its model, marked as fitted with a
    scatter of 0.2 % on every drift figure (what the fit measures on such a rig)."""

    def change(data: dict[str, Any]) -> None:
        data["device"]["sample_rate_hz"] = rate
        data["device"]["block_size"] = round(rate / 20)
        data["simulated"]["parameters"] = copy.deepcopy(data["model"])
        data["model"]["fitted"] = {
            "date": "2026-01-01T00:00:00+00:00",
            "recordings": ["fit.h5"],
            "drift": {
                n: {"bias_pct": 0.0, "scatter_pct": 0.2} for n in drift_figure_names(CELLS, AXES)
            },
        }
        if wear:
            data["simulated"]["wear"] = wear

    return config_with(change)


def _run(config: RigConfig, times: list[float], rpm: list[float]) -> Any:
    profile = SpinProfile("holds", tuple(times), tuple(rpm))
    session, _, _ = sim_session(config, times[-1], None, profile=profile)
    return session.run()


def test_a_weaker_damper_is_flagged_named_and_dated() -> None:
    # 600 rpm from 4 s (the drive's 150 rpm/s), damper_l1 15 % weaker from 10 s.
    config = fitted_matched({"damper_l1": {"factor": 0.85, "from_s": 10.0}})
    result = _run(config, [0.0, 4.0, 16.0], [0.0, 600.0, 600.0])
    drift = [e for e in result.events if e.kind == "drift"]
    assert drift, result.events
    first = drift[0]
    assert first.message.startswith("damper_l1: force ")
    head, since = first.message.split(" % below the fitted model at 600 rpm since ")
    assert 9.8 < float(since.removesuffix(" s")) < 10.2
    assert 13 <= float(head.removeprefix("damper_l1: force ")) <= 17
    assert 10.0 < first.sample_index / config.sample_rate_hz < 12.0
    assert not [e for e in drift if e.message.startswith(("damper_r1", "damper_l2"))]
    (hold,) = result.drift
    stats = hold.figures["damper_l1.force"]
    assert stats.decided and stats.shift_pct == pytest.approx(-15.0, abs=1.5)
    assert 9.9 < stats.since_s < 10.3
    assert not hold.figures["damper_r1.force"].decided
    assert result.drift_note == ""


def test_a_matched_fitted_rig_across_holds_and_ramps_raises_nothing() -> None:
    times, rpm, t = [0.0], [0.0], 0.0
    for speed in (200.0, 500.0, 800.0, 300.0):
        t += 4.0
        times.append(t)
        rpm.append(speed)
        t += 8.0
        times.append(t)
        rpm.append(speed)
    result = _run(fitted_matched(), times, rpm)
    kinds = [e.kind for e in result.events]
    assert "drift" not in kinds and "alarm" not in kinds, result.events
    assert len(result.drift) == 4  # every hold watched
    for hold in result.drift:  # the forces' sizes and the energy within 0.5 % of the model's
        sizes = [f for n, f in hold.figures.items() if n.endswith(".force") or n == "energy"]
        assert all(abs(f.mean_pct) < 0.5 for f in sizes) or hold.speed_rpm < 400, hold


def test_an_unfitted_model_says_once_why_drift_is_not_watched() -> None:
    result = _run(config_with(), [0.0, 3.0, 6.0], [0.0, 300.0, 300.0])
    notes = [e.message for e in result.events if e.kind == "note"]
    assert notes == [
        "drift not watched: the rig file's model is not fitted (no [model.fitted]: `hwm fit "
        "RECORDING --save FILE` fits it and marks it, with the scatter the drift test needs)"
    ]
    assert result.drift == ()
    assert result.drift_note.startswith("the rig file's model is not fitted")


def test_a_model_edited_after_its_fit_is_not_watched() -> None:
    config = fitted_matched()
    digest = model_digest(config.model)

    def edited(data: dict[str, Any]) -> None:
        data["model"]["fitted"] = {"date": "d", "recordings": ["a.h5"], "model_digest": digest}
        data["model"]["unbalance_radius_m"] = 0.27

    assert "changed after the fit" in why_not_watched(config_with(edited))
    assert why_not_watched(config) == ""


def test_drift_settings_are_checked_like_every_alarm() -> None:
    text = fitted_matched().text

    def message(extra: str) -> str:
        with pytest.raises(ConfigError) as caught:
            parse_config(text + extra)
        return str(caught.value)

    assert message(
        '\n[[alarms]]\nname = "d2"\nquantity = "drift"\nwarning = 6.0\ncritical = 9.0\n'
    ) == (
        "alarms[6].critical = 9.0: a drift alarm has no critical level (drift is reported, "
        "never a reason to stop the drive)"
    )
    assert message(
        '\n[[alarms]]\nname = "t"\nquantity = "lvdt_x"\nwarning = 6.0\nthreshold_sigma = 5.0\n'
    ) == ("alarms[6].threshold_sigma = 5.0: only a drift alarm (quantity = 'drift') takes it")
    bad = text.replace('"damper_r1.force"', '"damper_r9.force"', 1)
    assert bad != text
    with pytest.raises(ConfigError, match=r"model\.fitted\.drift\.\"?damper_r9\.force"):
        parse_config(bad)


def _context(first: int, rpm: np.ndarray) -> BlockContext:
    block = Block(first, 10_000.0, ("a",), np.zeros((1, rpm.size)))
    return BlockContext(block, 0.0, rpm, rpm, True)


def test_steady_means_steady_over_seconds_not_per_block() -> None:
    # A 300 → 1000 rpm ramp over 60 s moves 0.06–0.2 % within a 50 ms block (steady by the old
    # per-block rule) but 2–8 % over 2 s: never steady. A hold after it is, 2 s on.
    steady = SteadySpeed(10_000.0, 2.0)
    block = 500
    armed = []
    for first in range(0, 600_000, block):
        t = (first + np.arange(block)) / 10_000.0
        armed.append(steady.update(_context(first, 300.0 + 700.0 * t / 60.0)))
    assert not any(armed)
    armed = []
    for first in range(600_000, 650_000, block):
        armed.append(steady.update(_context(first, np.full(block, 1000.0))))
    # 2 s after the speed last left its band: the hold, and the ramp's last 0.4 s within 0.5 %
    assert 35 <= armed.index(True) <= 40


def test_the_recording_keeps_each_holds_drift_figures_and_replay_reproduces_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from recordings import Recording
    from rig.session.record import recorded_drift
    from tests.cli_support import cli_json

    monkeypatch.setenv("HWM_CALIBRATION_DIR", str(tmp_path / "calibration"))
    config = fitted_matched({"damper_r1": {"factor": 0.88, "from_s": 9.0}})
    out = tmp_path / "worn.h5"
    profile = SpinProfile("holds", (0.0, 4.0, 14.0, 16.0, 24.0), (0.0, 600.0, 600.0, 800.0, 800.0))
    session, _, _ = sim_session(config, 24.0, out, profile=profile)
    result = session.run()
    assert len(result.drift) == 2
    with Recording.open(out) as rec:
        stored = recorded_drift(rec)
        columns = rec.drift
    assert stored is not None and columns is not None
    # One row per hold; a hold's figures read by name (what a catalog reads).
    assert columns["speed_rpm"].tolist() == pytest.approx([600.0, 800.0], abs=1.0)
    assert np.isfinite(columns["damper_r1.force.shift_pct"][0])
    assert [h.as_dict() for h in stored] == [h.as_dict() for h in result.drift]
    replayed = cli_json(capsys, "replay", str(out), "--json")
    assert [h["speed_rpm"] for h in replayed["drift"]] == pytest.approx(
        [h.speed_rpm for h in stored], abs=0.5
    )
    for again, kept in zip(replayed["drift"], stored, strict=True):
        for name, figure in kept.figures.items():
            got = again["figures"][name]
            assert got["mean_pct"] == pytest.approx(figure.mean_pct, abs=0.05), name
            assert got["decided"] == figure.decided, name
    drift_events = [e["message"] for e in replayed["events"] if e["kind"] == "drift"]
    assert drift_events == [e.message for e in result.events if e.kind == "drift"]
