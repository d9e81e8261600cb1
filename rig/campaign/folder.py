"""The campaign's folder, which is its state: the complete recordings in it say which runs are done.

Nothing is remembered between two `hwm campaign run`s but the files: a run is done when its
recording (``<run>.h5``) is closed cleanly and holds every sample the run asked for; a recording
that is there but is not (the writer was killed, the run was stopped or failed) is a cut run.
``--resume`` sets a cut recording aside as ``<run>.cut-N.h5`` (recovered into a closed copy
first when its writer was killed, so every HDF5 tool opens it) and runs the run again: a cut run
is kept, indexed and never counted. A run repeated on purpose keeps its earlier recording as
``<run>.earlier-N.h5`` the same way.

The folder holds nothing else: the recordings (of this campaign, or added with `hwm catalog
--add`), ``catalog.sqlite`` (and SQLite's ``-wal``/``-shm``, a damaged or newer catalog set
aside as ``catalog.sqlite.<why>-N``), ``report.md`` with its ``report/`` figures, and the
campaign's lock. A folder that holds anything else, or another campaign's recordings, is
refused before anything is written; so is a folder another `hwm campaign run` is writing (its
lock, ``filelock``, works on Windows and POSIX alike).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from filelock import FileLock, Timeout

from recordings import Recording, RecordingBase, RecordingFormatError
from rig.campaign.configure import RunRig
from rig.campaign.plan import CampaignPlan, PlannedRun

CATALOG_NAME = "catalog.sqlite"
REPORT_NAME = "report.md"
FIGURES_DIR = "report"
LOCK_NAME = ".campaign.lock"
# The recording's test properties a campaign writes (docs/recording-format.md, ``test.*``).
CAMPAIGN_VERSION = 1  # ``test.campaign_version``: what these properties mean
RECORDING_SUFFIX = ".h5"
_SET_ASIDE = re.compile(r"^(?P<run>.+)\.(?P<why>cut|earlier)-(?P<n>\d+)\.h5$")
_CATALOG_FILES = re.compile(r"^catalog\.sqlite(-wal|-shm|-journal|\.[a-z]+-\d+(-wal|-shm)?)?$")

RunState = Literal["pending", "done", "cut"]


class FolderError(ValueError):
    """The folder cannot hold this campaign; the message names the folder and what is wrong."""


@dataclass(frozen=True, slots=True)
class RecordingInfo:
    """What the folder needs of one recording: its campaign, run and whether it is whole."""

    path: Path
    campaign: str
    run_name: str
    complete: bool  # closed cleanly by its writer
    samples: int
    samples_expected: int | None
    configuration: str
    theta_d_deg: float | None
    problem: str = ""  # why it could not be read, if it could not

    @property
    def whole(self) -> bool:
        """Closed cleanly with every sample its run asked for: the run is done."""
        if not self.complete or self.problem:
            return False
        return self.samples_expected is None or self.samples >= self.samples_expected


def finite_number(value: object) -> float | None:
    """A value read from a recording (a test property, a stored figure) as a finite float; None
    for one that is missing, not a number or not finite."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def recording_info(path: Path) -> RecordingInfo:
    """``path``'s campaign metadata; a file that cannot be read is returned with its problem."""
    try:
        recording: RecordingBase = Recording.open(path, salvage=True)
    except (OSError, RecordingFormatError, ValueError, KeyError) as error:
        reason = " ".join(str(error).split()) or type(error).__name__
        return RecordingInfo(path, "", "", False, 0, None, "", None, reason)
    try:
        props = recording.metadata.test_properties
        seconds = finite_number(props.get("seconds"))
        expected = round(seconds * recording.sample_rate_hz) if seconds is not None else None
        assert isinstance(recording, Recording)
        return RecordingInfo(
            path=path,
            campaign=str(props.get("campaign", "")),
            run_name=str(props.get("run_name", "")),
            complete=recording.complete and not recording.truncated,
            samples=recording.n_samples,
            samples_expected=expected,
            configuration=str(props.get("damper_configuration", "")),
            theta_d_deg=finite_number(props.get("theta_d_deg")),
        )
    finally:
        recording.close()


def set_aside_name(path: Path) -> tuple[str, str] | None:
    """(run, why) of a set-aside recording's name (``<run>.cut-2.h5``), else None."""
    match = _SET_ASIDE.match(path.name)
    return (match["run"], match["why"]) if match else None


def recordings_in(folder: Path) -> list[Path]:
    """The folder's recordings (``*.h5``), in name order."""
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix == RECORDING_SUFFIX)


def foreign_files(folder: Path) -> list[str]:
    """What a campaign folder may not hold: anything but its recordings, catalog, report and
    lock (``report/`` holds the report's figures only)."""
    odd: list[str] = []
    for entry in sorted(folder.iterdir()):
        name = entry.name
        if entry.is_dir():
            if name != FIGURES_DIR or any(not f.name.endswith(".png") for f in entry.iterdir()):
                odd.append(name + "/")
        elif not (
            entry.suffix == RECORDING_SUFFIX
            or name.endswith(RECORDING_SUFFIX + ".part")  # a copy cut short: its source stays
            or name in (REPORT_NAME, REPORT_NAME + ".part", LOCK_NAME)
            or _CATALOG_FILES.match(name)
        ):
            odd.append(name)
    return odd


class CampaignFolder:
    """The folder of one campaign: its lock, its runs' recordings and their states."""

    def __init__(self, path: Path, plan: CampaignPlan) -> None:
        self.path = path
        self.plan = plan
        self._lock = FileLock(str(path / LOCK_NAME), timeout=0)

    # -- opening ------------------------------------------------------------------------------

    def open(self, *, create: bool = True) -> None:
        """Make the folder (if ``create``), take its lock and check what it holds; FolderError."""
        where = str(self.path)
        if self.path.exists() and not self.path.is_dir():
            raise FolderError(f"--out {where}: is a file, not a folder")
        if not self.path.exists():
            if not create:
                raise FolderError(f"--out {where}: no such folder")
            try:
                self.path.mkdir(parents=True)
            except OSError as error:
                reason = os.strerror(error.errno).lower() if error.errno else str(error)
                raise FolderError(f"--out {where}: cannot create the folder ({reason})") from None
        try:
            self._lock.acquire()
        except Timeout:
            raise FolderError(
                f"--out {where}: another hwm campaign run is writing into this folder (it "
                f"holds {LOCK_NAME}); one campaign at a time per folder"
            ) from None
        except OSError as error:
            reason = os.strerror(error.errno).lower() if error.errno else str(error)
            raise FolderError(f"--out {where}: cannot write into the folder ({reason})") from None
        try:
            self._check_contents()
        except FolderError:
            self.close()
            raise

    def close(self) -> None:
        if self._lock.is_locked:
            self._lock.release()
        # The lock file is the folder's own: gone once no campaign holds it.
        with contextlib.suppress(OSError):
            (self.path / LOCK_NAME).unlink()

    def __enter__(self) -> CampaignFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_contents(self) -> None:
        odd = foreign_files(self.path)
        if odd:
            shown = ", ".join(odd[:3]) + (f" and {len(odd) - 3} more" if len(odd) > 3 else "")
            raise FolderError(
                f"--out {self.path}: holds files that are not a campaign's ({shown}); a "
                "campaign folder holds its recordings, catalog.sqlite and report.md only: "
                "give a new or empty folder"
            )
        for path in recordings_in(self.path):
            info = recording_info(path)
            if info.campaign and info.campaign != self.plan.name:
                raise FolderError(
                    f"--out {self.path}: holds {path.name}, a recording of campaign "
                    f"{info.campaign!r}, not {self.plan.name!r}; one campaign per folder"
                )

    # -- the runs -----------------------------------------------------------------------------

    def recording_path(self, run: PlannedRun) -> Path:
        return self.path / run.file_name

    def state(self, run: PlannedRun) -> tuple[RunState, RecordingInfo | None]:
        path = self.recording_path(run)
        if not path.exists():
            return "pending", None
        info = recording_info(path)
        return ("done" if info.whole else "cut"), info

    def check_matches(self, rig: RunRig, info: RecordingInfo) -> None:
        """A done run's recording must be of the run as the plan now says it (the plan may
        have changed since): else FolderError, nothing moved."""
        run = rig.run
        same = (
            info.run_name == run.name
            and info.configuration == rig.configuration
            and info.theta_d_deg is not None
            and math.isclose(info.theta_d_deg, rig.theta_d_deg, abs_tol=1e-9)
        )
        if not same:
            raise FolderError(
                f"{info.path}: recorded as run {info.run_name!r} with {info.configuration or '?'} "
                f"at θD = {info.theta_d_deg if info.theta_d_deg is not None else '?'}°, but the "
                f"plan's {run.label} is {rig.configuration} at θD = {rig.theta_d_deg:g}°; "
                "rename the run or move the file out of the folder"
            )

    def set_aside(self, run: PlannedRun, why: Literal["cut", "earlier"]) -> Path:
        """Move the run's recording to ``<run>.<why>-N.h5``, a closed copy when its writer was
        killed (``hwm recover``'s copy), and return where it went. Nothing is deleted before
        its copy is whole."""
        path = self.recording_path(run)
        n = 1
        while (target := self.path / f"{run.name}.{why}-{n}{RECORDING_SUFFIX}").exists():
            n += 1
        if why == "cut":
            try:
                recording = Recording.open(path, salvage=True)
            except (OSError, RecordingFormatError, ValueError, KeyError):
                recording = None  # unreadable: kept as it is, under its new name
            if recording is not None:
                try:
                    if not recording.complete:
                        from recordings.recover import write_recovered_copy

                        partial = target.with_name(target.name + ".part")
                        write_recovered_copy(recording, partial)
                        recording.close()
                        os.replace(partial, target)
                        path.unlink()
                        return target
                finally:
                    recording.close()
        os.replace(path, target)
        return target


def counted_recordings(folder: Path) -> list[Path]:
    """The folder's recordings that count (whole, not set aside), in name order: what `hwm fit
    DIR` fits, each with its own configuration."""
    return [
        p for p in recordings_in(folder) if set_aside_name(p) is None and recording_info(p).whole
    ]
