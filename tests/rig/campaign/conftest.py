"""One campaign of three configurations on the simulated card, run once for the tests that only
read its folder; a test that changes the folder works on a copy (``campaign_copy``)."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest

from rig.cli.main import main
from tests.rig.campaign.support import campaign_args, write_plan


@dataclass(frozen=True)
class RanCampaign:
    plan: Path
    folder: Path
    calibration: Path
    code: int


@pytest.fixture(scope="session")
def three_configurations(tmp_path_factory: pytest.TempPathFactory) -> RanCampaign:
    base = tmp_path_factory.mktemp("campaign")
    plan = write_plan(base)
    folder, calibration = base / "out", base / "calibration"
    code = main(campaign_args(plan, folder, calibration))
    return RanCampaign(plan, folder, calibration, code)


@pytest.fixture
def campaign_copy(three_configurations: RanCampaign, tmp_path: Path) -> RanCampaign:
    folder = tmp_path / "out"
    shutil.copytree(three_configurations.folder, folder)
    return RanCampaign(three_configurations.plan, folder, three_configurations.calibration, 0)
