"""`hwm fit DIR`: one model fitted to a whole campaign, every run with its own configuration."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.cli_support import cli_json, run_cli
from tests.rig.campaign.conftest import RanCampaign


def test_one_fit_over_three_configurations_finds_the_simulated_cards_truth(
    three_configurations: RanCampaign, capsys: pytest.CaptureFixture[str]
) -> None:
    result = cli_json(capsys, "fit", str(three_configurations.folder), "--json")
    assert [Path(f).name for f in result["files"]] == ["baseline.h5", "fewer.h5", "more.h5"]
    assert result["determined"]
    fitted = result["parameters"]
    # The rig file's simulated card: unbalance radius × 1.04, damper law × 1.1, in every
    # configuration (a fit that took one configuration for all three would not find both).
    assert fitted["unbalance_radius_m"]["value"] == pytest.approx(0.25 * 1.04, rel=0.01)
    assert fitted["damper_law_scale"]["value"] == pytest.approx(1.1, rel=0.01)


def test_a_folder_without_a_complete_recording_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run_cli(capsys, "fit", str(tmp_path))
    assert code == 2
    assert (
        err.strip() == f"hwm fit: error: {tmp_path}: a folder without a complete recording to fit"
    )
