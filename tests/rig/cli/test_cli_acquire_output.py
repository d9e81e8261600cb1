"""What `hwm acquire` says: the header before the run, a count and the worst level per alarm,
and at the end the commands that look at the file it wrote."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from rig.cli.main import main
from rig.session import Session

FAST = ("acquire", "--device", "sim", "--fast")


def test_the_header_and_the_drive_note_come_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    before: list[str] = []
    start = Session.start

    def noting_start(self: Session) -> None:
        before.append(capsys.readouterr().out)
        start(self)

    monkeypatch.setattr(Session, "start", noting_start)
    code = main([*FAST, "--rpm", "600", "--seconds", "3", "--out", str(tmp_path / "h.h5")])
    after = capsys.readouterr().out
    assert code == 0
    assert before[0].startswith("hwm acquire: simulated NI USB-6251")
    assert "the drive does not reach 600 rpm" in before[0]
    assert "hwm acquire:" not in after and "the drive does not reach" not in after
    assert "samples per channel: 30000 of 30000" in after


def _trip_rig(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    assert main(["config", "show"]) == 0
    shown = capsys.readouterr().out
    old = re.search(r'quantity = "lvdt_x"\nwarning = [0-9.]+[^\n]*\ncritical = [0-9.]+', shown)
    assert old is not None
    rig = tmp_path / "trip.toml"
    rig.write_text(
        shown.replace(old.group(0), 'quantity = "lvdt_x"\nwarning = 2.0\ncritical = 3.0')
    )
    return rig


def test_the_alarms_line_counts_each_alarm_and_says_its_worst_level(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rig = _trip_rig(tmp_path, capsys)
    argv = [*FAST, "--config", str(rig), "--rpm", "500", "--seconds", "8"]
    assert main([*argv, "--json", "--out", str(tmp_path / "a.h5")]) == 3
    data: dict[str, Any] = json.loads(capsys.readouterr().out)
    # The count from the events: each transition to a higher level ("was normal" → warning,
    # "was warning"/"was normal" → CRITICAL).
    raised: dict[str, int] = {}
    order = {"normal": 0, "warning": 1, "CRITICAL": 2}
    for event in data["events"]:
        match = re.match(r"(.+): (cleared|warning|CRITICAL) \(.*, was (\w+)\)", event["message"])
        if event["kind"] != "alarm" or match is None:
            continue
        level = "normal" if match.group(2) == "cleared" else match.group(2)
        was = {"normal": "normal", "warning": "warning", "critical": "CRITICAL"}[match.group(3)]
        if order[level] > order[was]:
            raised[match.group(1)] = raised.get(match.group(1), 0) + 1
    alarms = {a["name"]: a for a in data["alarms"]}
    assert {name: a["raised"] for name, a in alarms.items()} == raised
    tub = next(a for a in data["alarms"] if a["worst"] == "critical")
    assert tub["raised"] >= 1
    assert main([*argv, "--out", str(tmp_path / "b.h5")]) == 3
    text = capsys.readouterr().out
    line = next(x for x in text.splitlines() if x.startswith("alarms: "))
    assert f"{tub['name']} {tub['raised']}× (worst CRITICAL)" in line


def test_the_run_ends_with_the_commands_that_look_at_its_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "n.h5"
    assert main([*FAST, "--rpm", "300", "--seconds", "2", "--out", str(out)]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("next: ")
    steps = [s.strip() for s in last.removeprefix("next: ").split("·")]
    assert f"hwm info {out}" in steps and f"hwm plot {out}" in steps
    assert main(["info", str(out)]) == 0  # the command it names works on the file
