"""`hwm campaign run`: a plan's runs on the simulated card, end to end, and the folder it leaves."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import pytest
from filelock import FileLock

from recordings import Recording
from rig.campaign.catalog import Catalog, Query
from tests.cli_support import run_cli
from tests.rig.campaign.conftest import RanCampaign
from tests.rig.campaign.support import campaign_args, write_plan

RUNS = {"baseline": ("1R2L", 33.0), "fewer": ("1R1L", 33.0), "more": ("2R4L", 40.0)}


def test_a_campaign_of_three_configurations_records_one_file_per_run(
    three_configurations: RanCampaign,
) -> None:
    assert three_configurations.code == 0
    folder = three_configurations.folder
    for name, (dampers, theta) in RUNS.items():
        with Recording.open(folder / f"{name}.h5") as recording:
            props = recording.metadata.test_properties
            assert recording.complete
            assert props["campaign"] == "damper study"
            assert props["run_name"] == name
            assert props["damper_configuration"] == dampers
            assert props["theta_d_deg"] == theta
            assert props["campaign_version"] == 1.0
            assert recording.metadata.operator == "test"
            stored = tomllib.loads(recording.metadata.config_text)
        # The model and the simulated card's truth are both the run's configuration.
        for table in (stored["model"], stored["simulated"]["parameters"]):
            assert (table["configuration"], table["theta_d_deg"]) == (dampers, theta)


def test_each_run_is_compared_with_a_model_of_its_own_configuration(
    three_configurations: RanCampaign,
) -> None:
    runs = {r["run_name"]: r for r in Catalog(three_configurations.folder).runs()}
    assert set(runs) == set(RUNS)
    holds = {name: run["holds"] for name, run in runs.items()}
    assert all(len(h) == 1 and abs(h[0]["speed_rpm"] - 600) < 5 for h in holds.values())
    hold = {name: h[0] for name, h in holds.items()}
    # The truth is the model with a 4 % larger unbalance and 10 % stronger dampers: with both
    # following the run, measured and model agree within a few per cent in every run. Had the
    # card kept the rig file's 1R2L at 33°, the 2R4L run at 40° would be ~20 % off.
    for h in hold.values():
        for axis in ("x", "y"):
            measured, model = h[f"amplitude_{axis}_measured_mm"], h[f"amplitude_{axis}_model_mm"]
            assert abs(model - measured) / measured < 0.08
    # Fewer dampers: a larger orbit and less energy per revolution, in the rig and the model.
    for role in ("measured", "model"):
        assert hold["fewer"][f"amplitude_x_{role}_mm"] > hold["baseline"][f"amplitude_x_{role}_mm"]
        assert (
            hold["fewer"][f"energy_per_rev_{role}_j"] < hold["baseline"][f"energy_per_rev_{role}_j"]
        )
    # The 1R1L run leaves the cell of the missing second left damper out; 2R4L keeps three.
    cells = {
        name: {c["channel"] for c in h["cells"] if c["kind"] == "damper"}
        for name, h in hold.items()
    }
    assert cells["fewer"] == {"damper_r1", "damper_l1"}
    assert cells["more"] == cells["baseline"] == {"damper_r1", "damper_l1", "damper_l2"}


def test_before_each_run_it_says_what_to_change_on_the_rig(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    plan = write_plan(tmp_path)
    code, out, err = run_cli(
        capsys, *campaign_args(plan, tmp_path / "out", tmp_path / "cal"), "--seed", "3"
    )
    assert code == 0, err
    assert "run 1 of 3: 'baseline'" in out
    assert "fit 1 right and 2 left dampers at θD = 33°" in out
    assert "fit 1 right and 1 left dampers at θD = 33°" in out
    assert "not used in this run (no damper there): damper_l2" in out
    assert "run 3 of 3: 'more'" in out and "fit 2 right and 4 left dampers at θD = 40°" in out
    assert "campaign complete: every run is done" in out
    assert f"report: {tmp_path / 'out' / 'report.md'}" in out


def test_without_yes_it_waits_for_enter_and_a_run_can_be_skipped(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    plan = write_plan(tmp_path)
    answers = iter(["", "s", "q"])
    prompts: list[str] = []

    def answer(prompt: str) -> str:
        prompts.append(prompt)
        return next(answers)

    monkeypatch.setattr("builtins.input", answer)
    args = [a for a in campaign_args(plan, tmp_path / "out", tmp_path / "cal") if a != "--yes"]
    code, out, _ = run_cli(capsys, *args)
    assert code == 130
    assert len(prompts) == 3 and "press Enter" in prompts[0]
    assert sorted(p.name for p in (tmp_path / "out").glob("*.h5")) == ["baseline.h5"]
    assert "skipped 'fewer'" in out
    assert "2 runs still to do (fewer, more)" in out


def test_a_run_again_without_resume_is_refused_and_with_resume_redoes_nothing(
    capsys: pytest.CaptureFixture[str], campaign_copy: RanCampaign
) -> None:
    folder = campaign_copy.folder
    before = {p.name: p.stat().st_mtime_ns for p in folder.glob("*.h5")}
    args = campaign_args(campaign_copy.plan, folder, campaign_copy.calibration)
    code, out, err = run_cli(capsys, *args)
    assert code == 2
    assert err.strip().splitlines() == [
        f"hwm campaign: error: --out {folder}: holds 3 done and 0 cut runs of campaign 'damper "
        "study' already; --resume continues it"
    ]
    code, out, err = run_cli(capsys, *args, "--resume")
    assert code == 0, err
    assert "(3 done, skipped)" in out and "campaign complete" in out
    assert {p.name: p.stat().st_mtime_ns for p in folder.glob("*.h5")} == before


def test_a_folder_that_holds_other_files_is_refused_and_left_as_it_is(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    (out_dir / "notes.txt").write_text("mine", encoding="utf-8")
    plan = write_plan(tmp_path)
    code, _, err = run_cli(capsys, *campaign_args(plan, out_dir, tmp_path / "cal"))
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert "holds files that are not a campaign's (notes.txt)" in err
    assert sorted(p.name for p in out_dir.iterdir()) == ["notes.txt"]


def test_a_second_campaign_into_one_folder_is_refused(
    capsys: pytest.CaptureFixture[str], campaign_copy: RanCampaign, tmp_path: Path
) -> None:
    folder = campaign_copy.folder
    before = sorted((p.name, p.stat().st_mtime_ns) for p in folder.iterdir())
    other = write_plan(
        tmp_path,
        campaign_copy.plan.read_text(encoding="utf-8").replace("damper study", "other study"),
        "other.toml",
    )
    code, _, err = run_cli(capsys, *campaign_args(other, folder, campaign_copy.calibration))
    assert code == 2
    assert (
        "a recording of campaign 'damper study', not 'other study'; one campaign per folder" in err
    )
    # While one campaign writes into the folder, another of the same plan is refused too.
    with FileLock(str(folder / ".campaign.lock"), timeout=0):
        code, _, err = run_cli(
            capsys,
            *campaign_args(campaign_copy.plan, folder, campaign_copy.calibration, "--resume"),
        )
    assert code == 2
    assert "another hwm campaign run is writing into this folder" in err
    after = sorted(
        (p.name, p.stat().st_mtime_ns) for p in folder.iterdir() if p.name != ".campaign.lock"
    )
    assert after == before  # the test's own lock file aside


def test_a_recording_changed_since_the_plan_is_not_taken_for_its_run(
    capsys: pytest.CaptureFixture[str], campaign_copy: RanCampaign, tmp_path: Path
) -> None:
    changed = campaign_copy.plan.read_text(encoding="utf-8").replace('"1R1L"', '"2R2L"')
    plan = write_plan(tmp_path, changed, "changed.toml")
    code, _, err = run_cli(
        capsys, *campaign_args(plan, campaign_copy.folder, campaign_copy.calibration, "--resume")
    )
    assert code == 2
    assert "fewer.h5: recorded as run 'fewer' with 1R1L at θD = 33.0°, but the plan's run[1]" in err
    assert os.path.exists(campaign_copy.folder / "fewer.h5")


def test_the_catalog_of_the_campaign_answers_its_queries(
    three_configurations: RanCampaign,
) -> None:
    catalog = Catalog(three_configurations.folder)
    assert [r["run_name"] for r in catalog.runs(Query(dampers="1r1l"))] == ["fewer"]
    assert [r["run_name"] for r in catalog.runs(Query(theta_d_deg=40.0))] == ["more"]
    assert len(catalog.runs(Query(rpm=600))) == 3
    assert catalog.runs(Query(rpm=800)) == []
    assert [r["run_name"] for r in catalog.runs(Query(dampers="1R2L", rpm=590))] == ["baseline"]
