"""Plans and campaign folders for the campaign tests: short runs at a low rate on the simulated
card, as fast as it goes."""

from __future__ import annotations

from pathlib import Path

# 1 000 S/s is 100 samples a revolution at 600 rpm: plenty for the LVDT orbit and the holds, and
# a tenth of the bundled rate's work.
RATE = "1000"
SECONDS = 8  # the ramp to 600 rpm and a hold of about 4 s: one steady hold

THREE_CONFIGURATIONS = f"""
[campaign]
name = "damper study"
operator = "test"

[[run]]
name = "baseline"
dampers = "1R2L"
theta_d_deg = 33.0
rpm = 600
seconds = {SECONDS}

[[run]]
name = "fewer"
dampers = "1R1L"
theta_d_deg = 33.0
rpm = 600
seconds = {SECONDS}

[[run]]
name = "more"
dampers = "2R4L"
theta_d_deg = 40.0
rpm = 600
seconds = {SECONDS}
"""


def write_plan(folder: Path, text: str = THREE_CONFIGURATIONS, name: str = "plan.toml") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def campaign_args(plan: Path, out: Path, calibration: Path, *more: str) -> list[str]:
    """`hwm campaign run` on the simulated card, fast, without waiting for Enter."""
    return [
        "campaign",
        "run",
        str(plan),
        "--device",
        "sim",
        "--out",
        str(out),
        "--fast",
        "--yes",
        "--rate",
        RATE,
        "--calibration-dir",
        str(calibration),
        *more,
    ]
