"""``DIR/report.md``: Table 2 over every configuration and speed, the energy figures, the links."""

from __future__ import annotations

import re

import pytest

from rig.campaign.catalog import Catalog
from tests.cli_support import run_cli
from tests.rig.campaign.conftest import RanCampaign

PNG = b"\x89PNG\r\n\x1a\n"


def test_the_report_has_table_2_for_every_configuration_and_the_figures(
    three_configurations: RanCampaign,
) -> None:
    folder = three_configurations.folder
    report = (folder / "report.md").read_text(encoding="utf-8")
    rows = [line for line in report.splitlines() if re.match(r"^\| \dR\dL \|", line)]
    # Table 2 (one row per hold) and the runs' list (one row per recording) name each.
    table = [r for r in rows if " rpm" not in r and r.count("|") == 11]
    assert [r.split("|")[1].strip() for r in table] == ["1R1L", "1R2L", "2R4L"]
    holds = {r["dampers"]: r["holds"][0] for r in Catalog(folder).runs()}
    for row in table:
        cells = [c.strip() for c in row.split("|")[1:-1]]
        hold = holds[cells[0]]
        assert float(cells[3]) == pytest.approx(hold["amplitude_x_measured_mm"], abs=0.005)
        assert float(cells[4]) == pytest.approx(hold["amplitude_x_model_mm"], abs=0.005)
        error = (hold["amplitude_x_model_mm"] / hold["amplitude_x_measured_mm"] - 1) * 100
        assert cells[5] == f"{error:+.1f} %"
        assert re.fullmatch(r"\[\w+\.h5\]\(<\w+\.h5>\)", cells[9])
    assert "**SIMULATED**" in report
    for name in ("energy-by-configuration", "energy-by-angle", "amplitude-x-by-configuration"):
        assert f"(report/{name}.png)" in report
        assert (folder / "report" / f"{name}.png").read_bytes().startswith(PNG)


def test_campaign_report_writes_it_again(
    campaign_copy: RanCampaign, capsys: pytest.CaptureFixture[str]
) -> None:
    (campaign_copy.folder / "report.md").unlink()
    code, out, _ = run_cli(capsys, "campaign", "report", str(campaign_copy.folder))
    assert code == 0
    assert out.strip() == f"report: {campaign_copy.folder / 'report.md'}"
    assert "3 counted runs" in (campaign_copy.folder / "report.md").read_text(encoding="utf-8")
