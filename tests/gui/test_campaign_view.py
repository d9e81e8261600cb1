"""The campaign view: the plan's runs with their state, the next run's instructions, start,
skip, repeat and stop, over a campaign on the simulated card (fast, a low rate)."""

from __future__ import annotations

from pathlib import Path

from pytestqt.qtbot import QtBot

from gui.campaign_view import CampaignWindow
from rig.calibration.history import CalibrationHistory
from rig.campaign import parse_plan
from rig.campaign.catalog import Catalog
from rig.campaign.runner import Campaign
from rig.config import load_config
from tests.gui.conftest import deleted_at_the_end

PLAN = """
[campaign]
name = "window study"
[[run]]
name = "baseline"
dampers = "1R2L"
rpm = 600
seconds = 8
[[run]]
name = "fewer"
dampers = "1R1L"
rpm = 600
seconds = 8
[[run]]
name = "long"
dampers = "2R2L"
rpm = 600
seconds = 60
"""
RUN_TIMEOUT_MS = 60_000


def _window(tmp_path: Path) -> CampaignWindow:
    campaign = Campaign(
        parse_plan(PLAN, "plan.toml"),
        load_config().with_rate(1000.0),
        tmp_path / "out",
        device="sim",
        fast=True,
        calibration=CalibrationHistory(tmp_path / "calibration"),
    )
    campaign.open()
    return deleted_at_the_end(CampaignWindow(campaign))


def _states(window: CampaignWindow) -> list[str]:
    return [window.table.item(row, 6).text() for row in range(window.table.rowCount())]


def _run_selected(qtbot: QtBot, window: CampaignWindow, button_name: str = "start") -> None:
    getattr(window, f"{button_name}_button").click()
    qtbot.waitUntil(
        lambda: window._running is None and window._opening is None, timeout=RUN_TIMEOUT_MS
    )


def test_the_runs_are_listed_with_their_state_and_the_next_runs_instructions(
    qtbot: QtBot, tmp_path: Path
) -> None:
    window = _window(tmp_path)
    assert window.table.rowCount() == 3
    assert [window.table.item(r, 1).text() for r in range(3)] == ["baseline", "fewer", "long"]
    assert _states(window) == ["pending"] * 3
    assert "run 1 of 3: 'baseline'" in window.instructions.text()
    assert "fit 1 right and 2 left dampers at θD = 33°" in window.instructions.text()
    assert window.start_button.isEnabled() and not window.repeat_button.isEnabled()
    assert not window.stop_button.isEnabled()


def test_start_runs_the_run_and_skip_leaves_one_for_later(qtbot: QtBot, tmp_path: Path) -> None:
    window = _window(tmp_path)
    _run_selected(qtbot, window)
    assert _states(window) == ["done", "pending", "pending"]
    assert "'baseline' done: 600 rpm x" in window.progress.text()
    assert [r["file"] for r in Catalog(tmp_path / "out").runs()] == ["baseline.h5"]
    # The next run is selected, with what to change from the run before it.
    assert window.selected() is not None and window.selected().run.name == "fewer"
    assert "not used in this run (no damper there): damper_l2" in window.instructions.text()
    window.skip_button.click()
    assert _states(window) == ["done", "skipped", "pending"]
    assert window.selected().run.name == "long"


def test_repeat_keeps_the_earlier_recording_aside_and_not_counted(
    qtbot: QtBot, tmp_path: Path
) -> None:
    window = _window(tmp_path)
    _run_selected(qtbot, window)
    window.table.selectRow(0)
    assert window.repeat_button.isEnabled() and not window.start_button.isEnabled()
    _run_selected(qtbot, window, "repeat")
    assert _states(window)[0] == "done"
    runs = {r["file"]: r for r in Catalog(tmp_path / "out").runs()}
    assert runs["baseline.earlier-1.h5"]["counted"] == 0
    assert runs["baseline.earlier-1.h5"]["set_aside"] == "earlier"
    assert len(runs["baseline.earlier-1.h5"]["holds"]) == 1  # its holds followed it
    assert runs["baseline.h5"]["counted"] == 1


def test_stop_ends_the_run_cleanly_and_leaves_it_cut(qtbot: QtBot, tmp_path: Path) -> None:
    window = _window(tmp_path)
    window.table.selectRow(2)
    window.start_button.click()
    qtbot.waitUntil(lambda: window.stop_button.isEnabled(), timeout=RUN_TIMEOUT_MS)
    assert _states(window)[2] == "running"
    window.stop_button.click()
    qtbot.waitUntil(lambda: window._running is None, timeout=RUN_TIMEOUT_MS)
    assert _states(window)[2] == "cut"
    assert "its recording is cut, Start runs it again" in window.progress.text()


def test_the_report_is_written_off_the_gui_thread(qtbot: QtBot, tmp_path: Path) -> None:
    window = _window(tmp_path)
    _run_selected(qtbot, window)
    window.report_button.click()
    qtbot.waitUntil(lambda: window.progress.text().startswith("report: "), timeout=RUN_TIMEOUT_MS)
    assert (tmp_path / "out" / "report.md").exists()


def test_the_window_closes_with_a_run_going_and_lets_the_folder_go(
    qtbot: QtBot, tmp_path: Path
) -> None:
    window = _window(tmp_path)
    window.table.selectRow(2)
    window.start_button.click()
    qtbot.waitUntil(lambda: window.stop_button.isEnabled(), timeout=RUN_TIMEOUT_MS)
    window.close()
    assert not (tmp_path / "out" / ".campaign.lock").exists()
    # The run was stopped and indexed as cut: kept, not counted.
    runs = Catalog(tmp_path / "out").runs()
    assert [(r["file"], r["complete"], r["counted"]) for r in runs] == [("long.h5", 0, 0)]


def test_hwm_campaign_run_gui_opens_the_view_and_saves_a_screenshot(
    tmp_path: Path, capsys: object
) -> None:
    from rig.cli.main import main

    plan = tmp_path / "plan.toml"
    plan.write_text(PLAN, encoding="utf-8")
    shot = tmp_path / "view.png"
    code = main(
        [
            "campaign",
            "run",
            str(plan),
            "--out",
            str(tmp_path / "out"),
            "--gui",
            "--fast",
            "--rate",
            "1000",
            "--calibration-dir",
            str(tmp_path / "cal"),
            "--screenshot",
            str(shot),
            "--quit-after",
            "0.5",
        ]
    )
    assert code == 0
    assert shot.read_bytes().startswith(b"\x89PNG")
    assert not (tmp_path / "out" / ".campaign.lock").exists()
