"""`hwm catalog` and ``DIR/catalog.sqlite``: queries, rebuild, a damaged or newer catalog, files
added from outside a campaign."""

from __future__ import annotations

import csv
import io
import json
import shutil
import sqlite3
from pathlib import Path

import pytest

from rig.campaign.catalog import SCHEMA_VERSION, Catalog
from rig.cli.main import main
from tests.cli_support import run_cli
from tests.rig.campaign.conftest import RanCampaign
from tests.rig.campaign.support import RATE

NUMBERS = (
    "speed_rpm",
    "amplitude_x_measured_mm",
    "amplitude_x_model_mm",
    "amplitude_y_measured_mm",
    "amplitude_y_model_mm",
    "energy_per_rev_measured_j",
    "energy_per_rev_model_j",
)


def _rows(folder: Path) -> dict[str, list[dict[str, object]]]:
    return {r["file"]: r["holds"] for r in Catalog(folder).runs()}


def test_the_catalog_is_sqlite_in_wal_mode_with_runs_and_holds(
    three_configurations: RanCampaign,
) -> None:
    db = sqlite3.connect(three_configurations.folder / "catalog.sqlite")
    try:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"runs", "holds", "hold_cells", "meta"} <= tables
        runs = [c[1] for c in db.execute("PRAGMA table_info(runs)")]
        for column in (
            "file",
            "campaign",
            "run_name",
            "dampers",
            "theta_d_deg",
            "started_utc",
            "seconds",
            "device",
            "simulated",
            "operator",
            "complete",
        ):
            assert column in runs
        holds = [c[1] for c in db.execute("PRAGMA table_info(holds)")]
        assert {"file", *NUMBERS} <= set(holds)
        rows = db.execute("SELECT device, simulated, operator, seconds FROM runs").fetchall()
        assert rows == [("sim", 1, "test", 8.0)] * 3
    finally:
        db.close()


def test_a_rebuild_from_the_files_gives_the_rows_the_runs_indexed(
    campaign_copy: RanCampaign, capsys: pytest.CaptureFixture[str]
) -> None:
    live = _rows(campaign_copy.folder)  # indexed from each run's session
    code, _, err = run_cli(capsys, "catalog", str(campaign_copy.folder), "--rebuild")
    assert code == 0, err
    assert "rebuilt from 3 recordings" in err
    replayed = _rows(campaign_copy.folder)  # from a replay of each recording
    assert replayed.keys() == live.keys()
    for file, holds in live.items():
        assert len(replayed[file]) == len(holds) == 1
        for key in NUMBERS:
            assert replayed[file][0][key] == pytest.approx(holds[0][key], rel=1e-9), (file, key)


def test_a_damaged_catalog_is_kept_aside_and_rebuilt(
    campaign_copy: RanCampaign, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = campaign_copy.folder
    expected = _rows(folder)
    for side in ("catalog.sqlite-wal", "catalog.sqlite-shm"):
        (folder / side).unlink(missing_ok=True)
    garbage = b"this is no database " * 100
    (folder / "catalog.sqlite").write_bytes(garbage)
    code, out, err = run_cli(capsys, "catalog", str(folder))
    assert code == 0, err
    assert "is damaged or not a catalog: kept as catalog.sqlite.damaged-1" in err
    assert (folder / "catalog.sqlite.damaged-1").read_bytes() == garbage
    assert _rows(folder).keys() == expected.keys()
    assert "baseline.h5" in out


def test_a_catalog_of_a_newer_version_is_not_trusted(
    campaign_copy: RanCampaign, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = campaign_copy.folder
    db = sqlite3.connect(folder / "catalog.sqlite")
    db.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION + 1),))
    db.execute("DELETE FROM holds")  # what a newer version might have moved elsewhere
    db.commit()
    db.close()
    code, _, err = run_cli(capsys, "catalog", str(folder), "--json")
    assert code == 0, err
    assert f"written by a newer hwm-rig (schema {SCHEMA_VERSION + 1}" in err
    assert (folder / "catalog.sqlite.newer-1").exists()
    assert all(len(h) == 1 for h in _rows(folder).values())


def test_a_file_changed_or_gone_is_noticed_when_the_catalog_opens(
    campaign_copy: RanCampaign,
) -> None:
    folder = campaign_copy.folder
    (folder / "fewer.h5").unlink()
    assert sorted(_rows(folder)) == ["baseline.h5", "fewer.h5", "more.h5"]  # not yet synced
    assert Catalog(folder).sync() == []
    assert sorted(_rows(folder)) == ["baseline.h5", "more.h5"]


def test_the_list_filters_and_prints_json_and_csv(
    three_configurations: RanCampaign, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = str(three_configurations.folder)
    code, out, _ = run_cli(capsys, "catalog", folder, "--dampers", "2R4L", "--json")
    assert code == 0
    runs = json.loads(out)
    assert [r["run_name"] for r in runs] == ["more"]
    assert runs[0]["theta_d_deg"] == 40.0 and len(runs[0]["holds"]) == 1
    assert {c["channel"] for c in runs[0]["holds"][0]["cells"]} >= {"damper_l2", "spring_left"}
    code, out, _ = run_cli(capsys, "catalog", folder, "--theta-d", "33", "--rpm", "600", "--csv")
    rows = list(csv.DictReader(io.StringIO(out)))
    assert sorted(r["run_name"] for r in rows) == ["baseline", "fewer"]
    assert float(rows[0]["amplitude_x_measured_mm"]) > 0
    code, out, _ = run_cli(capsys, "catalog", folder, "--rpm", "800")
    assert (code, out.strip()) == (0, "no recording matches")
    code, out, _ = run_cli(capsys, "catalog", folder)
    assert out.splitlines()[0].startswith("run ") and len(out.splitlines()) == 4


def test_recordings_made_outside_a_campaign_are_added(
    campaign_copy: RanCampaign, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    single = tmp_path / "single.h5"
    assert (
        main(
            [
                "acquire",
                "--device",
                "sim",
                "--fast",
                "--rpm",
                "600",
                "--seconds",
                "8",
                "--rate",
                RATE,
                "--out",
                str(single),
                "--json",
                "--calibration-dir",
                str(tmp_path / "cal"),
            ]
        )
        == 0
    )
    capsys.readouterr()
    code, _, err = run_cli(capsys, "catalog", str(campaign_copy.folder), "--add", str(single))
    assert code == 2
    assert "not in" in err and "copy or move it there first" in err
    shutil.copy2(single, campaign_copy.folder / "single.h5")
    code, _, err = run_cli(
        capsys,
        "catalog",
        str(campaign_copy.folder),
        "--add",
        str(campaign_copy.folder / "single.h5"),
    )
    assert code == 0, err
    added = next(r for r in Catalog(campaign_copy.folder).runs() if r["file"] == "single.h5")
    assert (added["campaign"], added["counted"], added["dampers"]) == ("", 1, "1R2L")
    assert len(added["holds"]) == 1


def test_a_bad_filter_is_one_line(
    three_configurations: RanCampaign, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = str(three_configurations.folder)
    code, _, err = run_cli(capsys, "catalog", folder, "--dampers", "1X")
    assert code == 2
    assert err.startswith("hwm catalog: error: --dampers 1X: damper configuration '1X': must be")
    assert len(err.strip().splitlines()) == 1
    with pytest.raises(SystemExit) as stopped:
        main(["catalog", folder, "--theta-d", "95"])
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert "argument --theta-d: 95: must be <= 90" in err and len(err.strip().splitlines()) == 1


def test_a_folder_with_other_files_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "notes.txt").write_text("x", encoding="utf-8")
    code, _, err = run_cli(capsys, "catalog", str(tmp_path))
    assert code == 2
    assert "holds files that are not recordings (notes.txt)" in err
    assert not (tmp_path / "catalog.sqlite").exists()


def test_each_hold_carries_the_drift_figures_its_recording_keeps(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # A fitted rig whose damper_r1 is 12 % weaker from 9 s, holds at 600 and 800 rpm: the file's
    # drift table (/result/drift) reaches the catalog's holds, figure by figure, and its list.
    from rig.config.profiles import SpinProfile
    from tests.rig.session.test_drift import fitted_matched
    from tests.rig.session_helpers import sim_session

    monkeypatch.setenv("HWM_CALIBRATION_DIR", str(tmp_path / "calibration"))
    folder = tmp_path / "worn"
    folder.mkdir()
    config = fitted_matched({"damper_r1": {"factor": 0.88, "from_s": 9.0}})
    profile = SpinProfile("holds", (0.0, 4.0, 14.0, 16.0, 24.0), (0.0, 600.0, 600.0, 800.0, 800.0))
    session, _, _ = sim_session(config, 24.0, folder / "worn.h5", profile=profile)
    result = session.run()
    assert len(result.drift) == 2
    code, _, err = run_cli(capsys, "catalog", str(folder), "--add", str(folder / "worn.h5"))
    assert code == 0, err
    (run,) = Catalog(folder).runs()
    watched = [h for h in run["holds"] if h["drift"]]
    assert [round(h["speed_rpm"], -2) for h in watched] == [600.0, 800.0]
    for hold, kept in zip(watched, result.drift, strict=True):
        assert set(hold["drift"]) == set(kept.figures)
        for name, figure in kept.figures.items():
            assert hold["drift"][name]["mean_pct"] == pytest.approx(figure.mean_pct), name
            assert hold["drift"][name]["revolutions"] == figure.revolutions, name
    worn = watched[0]["drift"]["damper_r1.force"]
    assert worn["mean_pct"] < -5.0 and worn["shift_pct"] is not None and worn["shift_pct"] < 0
    assert watched[0]["drift"]["damper_l1.force"]["shift_pct"] is None  # not the worn one
    code, out, _ = run_cli(capsys, "catalog", str(folder), "--json")
    listed = json.loads(out)
    assert listed[0]["holds"][-1]["drift"]["damper_r1.force"]["mean_pct"] < -5.0
    code, out, _ = run_cli(capsys, "catalog", str(folder), "--csv")
    rows = list(csv.DictReader(io.StringIO(out)))
    assert float(rows[-1]["damper_r1.force.mean_pct"]) < -5.0
    with sqlite3.connect(folder / "catalog.sqlite") as db:
        figures = db.execute("SELECT DISTINCT figure FROM hold_drift ORDER BY figure").fetchall()
    assert ("damper_r1.force",) in figures and ("energy",) in figures
