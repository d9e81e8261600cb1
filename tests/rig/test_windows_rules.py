"""Every command that writes a file works under Windows' rules (tests/windows_rules.py: no sync
of a read-only descriptor, no fcntl, no umask changes): acquire, plot, export, recover -o,
calibrate, the paper's report (fit --save and screenshots are tried beside their own tests:
tests/rig/fit/test_cli.py, tests/gui/test_app.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from recordings import Recording
from rig.cli.main import main
from rig.figures.paper_report import write_paper_report
from rig.figures.paper_report.markdown import report_file_names
from rig.figures.paper_report.study import CaseKey, StudySpec
from tests.platforms import WINDOWS
from tests.rig.figures.paper_report.support import figures, orbit, study_of
from tests.rig.plot_support import make_recording
from tests.windows_rules import windows_rules

pytestmark = pytest.mark.skipif(WINDOWS, reason="on Windows the rules are the system's own")

WRITER_CHILD = Path(__file__).resolve().parents[1] / "recordings" / "writer_child.py"


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`hwm acquire` (the recording and its calibration read) under the rules."""
    with windows_rules():
        return make_recording(tmp_path_factory.mktemp("windows") / "run.h5")


def test_the_emulation_refuses_what_windows_refuses(tmp_path: Path) -> None:
    path = tmp_path / "f"
    path.write_bytes(b"x")
    with windows_rules():
        fd = os.open(path, os.O_RDONLY)
        try:
            with pytest.raises(OSError) as refused:
                os.fsync(fd)  # what rig/output_files.py did after every write
            assert refused.value.errno == 9  # EBADF
        finally:
            os.close(fd)
        with open(path, "r+b") as handle:
            os.fsync(handle.fileno())  # a handle opened for writing syncs
        with pytest.raises(ImportError):
            import fcntl
        with pytest.raises(AssertionError, match="umask is process-wide"):
            os.umask(0)
        assert not hasattr(os, "fdatasync")
    import fcntl  # noqa: F401  (and back after the block)


def test_plot_and_export_write_their_files(
    recording: Path, tmp_path: Path, windows_rules: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(recording), "--out", str(tmp_path / "figs")]) == 0
    printed = capsys.readouterr().out.split()
    assert len(printed) == 5
    for png in printed:
        assert Path(png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = tmp_path / "run.csv"
    assert main(["export", str(recording), "-o", str(out), "--end", "0.01", "--no-model"]) == 0
    assert out.read_text(encoding="utf-8").startswith("time_s,")
    assert main(["export", str(recording), "-o", str(out), "--end", "0.02", "--force"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figs", "run.csv"]  # no part left


def test_recover_writes_its_copy(
    tmp_path: Path, windows_rules: None, capsys: pytest.CaptureFixture[str]
) -> None:
    killed = tmp_path / "killed.h5"
    with subprocess.Popen(
        [sys.executable, str(WRITER_CHILD), "kill", str(killed)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    ) as child:
        assert child.stdout is not None and child.stdout.readline().startswith("flushed ")
        child.kill()
        child.wait(timeout=30)
    copy = tmp_path / "copy.h5"
    assert main(["recover", str(killed), "-o", str(copy), "--json"]) == 0
    capsys.readouterr()
    with Recording.open(copy) as rec:
        assert rec.n_samples > 0 and not rec.live
    assert main(["recover", str(copy), "--in-place"]) == 0  # a closed file: nothing to clear


def test_calibrate_writes_its_history(
    tmp_path: Path, windows_rules: None, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = ["--calibration-dir", str(tmp_path / "cal")]
    assert main(["calibrate", "tare", "--fast", "--seconds", "0.2", *cal]) == 0
    two_point = ["--channel", "damper_l1", "--point", "0:0", "--point", "100:2"]
    assert main(["calibrate", "two-point", *two_point, *cal]) == 0
    capsys.readouterr()
    assert main(["calibrate", "history", "--json", *cal]) == 0
    history = json.loads(capsys.readouterr().out)
    assert [e["method"] for e in history][-1] == "two-point"
    assert {e["method"] for e in history} == {"tare", "two-point"}


def test_the_papers_report_writes_its_figures_and_markdown(
    tmp_path: Path, windows_rules: None
) -> None:
    spec = StudySpec(
        duration_s=3.0, theta_d_deg=(33.0,), configurations=("1R1L",), orbit_theta_d_deg=(33.0,)
    )
    orbits: dict[CaseKey, object] = {key: orbit(key, radius_mm=4.0) for key in spec.orbit_keys()}
    study = study_of(spec, lambda key: figures(), orbits)  # type: ignore[arg-type]
    report = write_paper_report(study, tmp_path / "report")
    assert report.read_text(encoding="utf-8").startswith("#")
    assert {p.name for p in report.parent.iterdir()} == set(report_file_names(spec))
