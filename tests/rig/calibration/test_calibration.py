"""Calibration: tare, two-point, datasheet, the history on disk, reading at rest."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from daq import ManualClock, open_card
from rig.calibration.history import (
    Calibration,
    CalibrationError,
    CalibrationHistory,
    ChannelCalibration,
    read_at_rest,
    rest_loads,
    tare,
    two_point,
)
from rig.config import load_config


def test_datasheet_and_units() -> None:
    cal = Calibration.datasheet(load_config())
    x = cal.get("lvdt_x")
    assert (x.scale, x.units, x.method) == (5.0, "mm", "datasheet")
    assert x.to_units(1.0) == 5.0
    with pytest.raises(CalibrationError, match="no calibration for channel 'nope'"):
        cal.get("nope")


def test_tare_keeps_the_scale_and_sets_the_zero() -> None:
    cal = Calibration.datasheet(load_config())
    rng = np.random.default_rng(1)
    volts = {"damper_r1": -0.008 + 0.003 * rng.standard_normal(20_000)}
    (entry,) = tare(cal, volts)
    assert entry.method == "tare" and entry.scale == 50.0
    assert entry.offset_v == pytest.approx(-0.008, abs=1e-4)
    (spring,) = tare(cal, {"spring_right": np.full(10, 1.632)}, rest_loads={"spring_right": 162.0})
    assert spring.to_units(1.632) == pytest.approx(162.0)
    with pytest.raises(CalibrationError, match="no finite readings"):
        tare(cal, {"damper_r1": np.array([np.nan])})


def test_two_point() -> None:
    cal = Calibration.datasheet(load_config())
    entry = two_point(cal, "damper_l1", [(0.0, 0.01), (100.0, 2.01)])
    assert entry.scale == pytest.approx(50.0) and entry.offset_v == pytest.approx(0.01)
    assert entry.to_units(1.01) == pytest.approx(50.0)
    with pytest.raises(CalibrationError, match="the two loads are equal"):
        two_point(cal, "damper_l1", [(5.0, 0.1), (5.0, 0.2)])
    with pytest.raises(CalibrationError, match="do not differ"):
        two_point(cal, "damper_l1", [(0.0, 0.1), (5.0, 0.1)])
    with pytest.raises(CalibrationError, match="exactly 2 points"):
        two_point(cal, "damper_l1", [(0.0, 0.1)])


def test_history_in_force_and_errors(tmp_path: Path) -> None:
    config = load_config()
    history = CalibrationHistory(tmp_path / "cal")
    assert history.entries() == [] and history.in_force(config) == Calibration.datasheet(config)
    base = Calibration.datasheet(config)
    first = dataclasses.replace(base.get("damper_r1"), offset_v=-0.01, method="tare")
    second = dataclasses.replace(base.get("damper_r1"), offset_v=-0.008, method="tare")
    wrong_units = dataclasses.replace(base.get("lvdt_x"), units="m", scale=0.005)
    history.append([first])
    history.append([second, wrong_units])
    assert len(history.entries()) == 3
    in_force = history.in_force(config)
    assert in_force.get("damper_r1").offset_v == -0.008  # the latest wins
    assert in_force.get("lvdt_x") == base.get("lvdt_x")  # a mm/V scale is never read as m/V
    history.path.write_text(history.path.read_text() + "not json\n")
    with pytest.raises(CalibrationError, match=r"history.jsonl:4: not a JSON object"):
        history.entries()
    with pytest.raises(CalibrationError, match="scale 0"):
        ChannelCalibration("a", 0.0, 0.0, "N")


def test_read_at_rest_on_the_simulated_card_finds_the_sensor_zeros() -> None:
    config = load_config()
    card, outputs = open_card(
        config.acquisition("sim", 20_000), "sim", clock=ManualClock(), realtime=False
    )
    outputs.safe_state()
    volts = read_at_rest(card, ["damper_r1", "spring_left"], 20_000)
    entries = tare(Calibration.datasheet(config), volts)
    sensors = card.rig.sensors
    damper = next(e for e in entries if e.channel == "damper_r1")
    assert damper.offset_v == pytest.approx(sensors.damper_cell_zero_v, abs=2e-4)
    spring = next(e for e in entries if e.channel == "spring_left")
    preload = card.rig.parameters().spring_preload_n
    assert spring.offset_v == pytest.approx(
        sensors.spring_cell_zero_v + preload / sensors.spring_cell_n_per_v, abs=2e-4
    )
    with pytest.raises(CalibrationError, match="no channel 'nope'"):
        read_at_rest(card, ["nope"], 10)


def test_in_force_takes_only_the_devices_entries_and_cardless_ones(tmp_path: Path) -> None:
    config = load_config()
    base = Calibration.datasheet(config)
    history = CalibrationHistory(tmp_path / "cal")
    old = dataclasses.replace(base.get("spring_left"), offset_v=0.3, method="tare")  # no card
    on_real = dataclasses.replace(
        base.get("damper_r1"), offset_v=-0.01, method="tare", device="Dev1"
    )
    on_sim = dataclasses.replace(base.get("damper_r1"), offset_v=-0.5, method="tare", device="sim")
    history.append([old, on_real, on_sim])
    assert [e.device for e in history.entries()] == ["", "Dev1", "sim"]
    real = history.in_force(config, "Dev1")
    assert real.get("damper_r1").offset_v == -0.01  # the later sim tare is not the real zero
    assert real.get("spring_left").offset_v == 0.3  # an entry without a card counts everywhere
    sim = history.in_force(config, "sim")
    assert sim.get("damper_r1").offset_v == -0.5 and sim.get("spring_left").offset_v == 0.3
    assert history.in_force(config, "Dev2").get("damper_r1") == base.get("damper_r1")
    assert history.in_force(config).get("damper_r1").offset_v == -0.5  # no card: the latest


def test_an_older_history_line_without_a_device_is_read_and_counts_for_every_card(
    tmp_path: Path,
) -> None:
    config = load_config()
    history = CalibrationHistory(tmp_path)
    record = Calibration.datasheet(config).get("damper_l1").as_record()
    del record["device"]
    record.update(offset_v=0.02, method="tare")
    history.path.write_text(json.dumps(record) + "\n", encoding="utf-8")
    assert history.in_force(config, "Dev1").get("damper_l1").offset_v == 0.02


def test_tare_and_two_point_record_the_card() -> None:
    config = load_config()
    base = Calibration.datasheet(config)
    entries = tare(base, {"damper_r1": np.full(10, 0.01)}, device="Dev1")
    assert entries[0].device == "Dev1" and entries[0].as_record()["device"] == "Dev1"
    entry = two_point(base, "damper_l1", [(0.0, 0.0), (100.0, 2.0)], device="sim")
    assert entry.device == "sim"


# The paper's rig: the springs pair carries the 32.5 kg tub at 10° from vertical.
SPRING_LOAD_N = 32.5 * 9.80665 / (2 * np.cos(np.radians(10.0)))  # 161.82 N


def test_at_rest_a_spring_cell_carries_its_share_of_the_tub_and_a_damper_nothing() -> None:
    config = load_config()
    loads = rest_loads(config, config.channel_names)
    assert loads["spring_right"] == pytest.approx(SPRING_LOAD_N, rel=1e-12)
    assert loads["spring_left"] == pytest.approx(SPRING_LOAD_N, rel=1e-12)
    assert pytest.approx(161.8, abs=0.05) == SPRING_LOAD_N
    assert {loads[n] for n in ("damper_r1", "damper_l1", "damper_l2", "lvdt_x", "lvdt_y")} == {0.0}


def test_a_tare_sets_the_zero_so_that_each_cell_reads_its_rest_load() -> None:
    config = load_config()
    cal = Calibration.datasheet(config)
    volts = {"spring_right": np.full(100, 1.63), "damper_r1": np.full(100, -0.008)}
    entries = {e.channel: e for e in tare(cal, volts, rest_loads=rest_loads(config, volts))}
    assert entries["spring_right"].to_units(1.63) == pytest.approx(SPRING_LOAD_N)
    assert entries["spring_right"].offset_v == pytest.approx(1.63 - SPRING_LOAD_N / 100.0)
    assert entries["damper_r1"].to_units(-0.008) == pytest.approx(0.0, abs=1e-12)
    assert entries["spring_right"].note.endswith(f"set to read {SPRING_LOAD_N:.6g} N")
    with pytest.raises(CalibrationError, match="the load at rest nan is not finite"):
        tare(cal, volts, rest_loads={"spring_right": float("nan")})


def test_a_recording_stores_the_method_apart_from_the_date() -> None:
    cal = Calibration.datasheet(load_config()).get("spring_right")
    info = cal.info()
    assert (info.method, info.date, info.scale, info.offset) == ("datasheet", "", 100.0, 0.0)
    again = ChannelCalibration.from_info("spring_right", info, "from the recording")
    assert (again.method, again.date, again.note) == ("datasheet", "", "from the recording")
    # files written before the method was stored held it in the date
    old = dataclasses.replace(info, method="", date="datasheet")
    converted = ChannelCalibration.from_info("x", old)
    assert (converted.method, converted.date) == ("datasheet", "")
    dated = dataclasses.replace(info, method="", date="2026-05-01T10:00:00Z")
    assert ChannelCalibration.from_info("x", dated).method == "manual"
    assert ChannelCalibration.from_info("x", dated).date == "2026-05-01T10:00:00Z"
