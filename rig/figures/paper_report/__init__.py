"""`hwm paper`: reproduce the paper's studies with our model and write a Markdown + PNG report.

- ``published``: what the paper printed (its grid, Table 2, its Fig. 8 values);
- ``study``: the computation, ``run_paper_study(spec) -> PaperStudy``;
- ``findings``: each of the paper's claims judged by a study's numbers, ``discuss(study)``;
- ``figures``: the figures (matplotlib, Agg canvas);
- ``markdown``: report.md, and ``write_paper_report(study, out_dir)``.

``write_paper_report`` is loaded on first use: the study and its findings need no matplotlib.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rig.figures.paper_report.findings import Finding, discuss
from rig.figures.paper_report.published import (
    PAPER_CONFIGURATIONS,
    PAPER_SPEEDS_RPM,
    PAPER_THETA_D_DEG,
)
from rig.figures.paper_report.study import (
    MODEL_NAMES,
    SETTLED_DURATION_S,
    CaseKey,
    OrbitTrace,
    PaperStudy,
    StudySpec,
    Table2Cell,
    run_paper_study,
)

if TYPE_CHECKING:
    from rig.figures.paper_report.markdown import write_paper_report


def __getattr__(name: str) -> Any:
    if name == "write_paper_report":
        from rig.figures.paper_report.markdown import write_paper_report

        return write_paper_report
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "MODEL_NAMES",
    "PAPER_CONFIGURATIONS",
    "PAPER_SPEEDS_RPM",
    "PAPER_THETA_D_DEG",
    "SETTLED_DURATION_S",
    "CaseKey",
    "Finding",
    "OrbitTrace",
    "PaperStudy",
    "StudySpec",
    "Table2Cell",
    "discuss",
    "run_paper_study",
    "write_paper_report",
]
