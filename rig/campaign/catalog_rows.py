"""What one recording gives the catalog (``rig.campaign.catalog``): its ``runs`` row from the
file's attributes, its ``holds`` and ``hold_cells`` rows from the run's holds (the session's,
or a replay's), and each hold's ``hold_drift`` rows from the recording's own drift table."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from rig.analysis.holds import Hold
from rig.analysis.run_up import RUN_UP_FIELDS
from rig.campaign.folder import RecordingInfo, finite_number, set_aside_name

# A replay of one recording for its holds ends within this, or is abandoned (and said).
REPLAY_TIMEOUT_S = 3600.0


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


# A hold's figures in the catalog: the comparison's figures of one speed, the run-up's per
# speed (its fields of ``RevolutionFigures``).
HOLD_FIGURES = RUN_UP_FIELDS


def hold_rows(holds: Sequence[Hold]) -> list[tuple[dict[str, Any], list[dict[str, Any]]]]:
    """The catalog's rows of a run's holds: (hold, its cells), numbered from 1."""
    out = []
    for n, hold in enumerate(holds, 1):
        f = hold.figures
        row = {
            "hold": n,
            "speed_rpm": hold.speed_rpm,
            "start_s": hold.start_time_s,
            "end_s": hold.end_time_s,
            "revolutions": hold.revolutions,
            **{name: _finite(getattr(f, name)) for name in HOLD_FIGURES},
        }
        cells = [
            {
                "channel": c.channel,
                "kind": c.kind,
                "amplitude_measured_n": _finite(c.amplitude_measured_n),
                "amplitude_model_n": _finite(c.amplitude_model_n),
            }
            for c in f.forces
        ]
        out.append((row, cells))
    return out


def recorded_drift(path: Path) -> dict[str, npt.NDArray[np.generic]] | None:
    """The drift table a recording keeps (``/result/drift``), or None: it keeps none (no fitted
    model, an older file) or cannot be read (the run's row says its problem otherwise)."""
    from recordings import RecordingFormatError, open_recording

    try:
        with open_recording(path) as recording:
            return recording.drift
    except (RecordingFormatError, OSError):
        return None


def attach_drift(
    rows: list[tuple[dict[str, Any], list[dict[str, Any]]]],
    table: Mapping[str, npt.NDArray[np.generic]] | None,
) -> None:
    """Give each hold row (``hold_rows``) the drift figures of the drift holds whose
    revolutions overlap it most (key ``drift``: a list of ``DRIFT_COLUMNS`` rows). The drift
    test finds its own steady stretches (speed steady over seconds), so its holds are matched to
    the table's by time, not by number."""
    if not table or "start_s" not in table:
        return
    starts = np.asarray(table["start_s"], dtype=float)
    ends = np.asarray(table["end_s"], dtype=float)
    figures = sorted({name.rsplit(".", 1)[0] for name in table if name.endswith(".mean_pct")})
    for k in range(starts.size):
        overlaps = [
            min(ends[k], hold["end_s"]) - max(starts[k], hold["start_s"]) for hold, _ in rows
        ]
        best = int(np.argmax(overlaps))
        if overlaps[best] <= 0.0:
            continue
        hold = rows[best][0]
        listed = hold.setdefault("drift", [])
        seen = {d["figure"] for d in listed}
        for figure in figures:
            if figure in seen:
                continue  # a second drift hold in one table hold: the first (longer) is kept
            revolutions = table.get(f"{figure}.revolutions")
            listed.append(
                {
                    "figure": figure,
                    "mean_pct": finite_number(table[f"{figure}.mean_pct"][k]),
                    "scatter_pct": finite_number(table[f"{figure}.scatter_pct"][k]),
                    "revolutions": int(revolutions[k]) if revolutions is not None else None,
                    "shift_pct": finite_number(table[f"{figure}.shift_pct"][k]),
                    "since_s": finite_number(table[f"{figure}.since_s"][k]),
                }
            )


def replayed_holds(path: Path) -> tuple[Hold, ...]:
    """A recording's holds, by replaying it through the session; ReplayError/ConfigError."""
    from rig.replay.opening import open_replay

    plan = open_replay(path)
    session = plan.session
    try:
        session.start()
        if not session.wait(REPLAY_TIMEOUT_S):
            session.abandon(f"the replay for the catalog took over {REPLAY_TIMEOUT_S:g} s")
            session.wait(10.0)
        result = session.result
    finally:
        plan.recording.close()
    if result is None or result.error:
        reason = result.error if result is not None else "no result"
        raise ValueError(f"{path.name}: its replay failed ({reason})")
    return result.holds


def run_row(folder: Path, info: RecordingInfo, props: Mapping[str, Any]) -> dict[str, Any]:
    stat = info.path.stat()
    aside = set_aside_name(info.path)
    return {
        "file": info.path.name,
        "campaign": info.campaign,
        "run_name": info.run_name or (aside[0] if aside else info.path.stem),
        "run_index": int(props["run_index"])
        if finite_number(props.get("run_index")) is not None
        else None,
        "dampers": info.configuration,
        "theta_d_deg": info.theta_d_deg,
        "instrumented": str(props.get("instrumented", "")),
        "started_utc": str(props.get("_started_utc", "")),
        "seconds": finite_number(props.get("_seconds")),
        "sample_rate_hz": finite_number(props.get("_rate")),
        "device": str(props.get("device", "")),
        "source": str(props.get("_source", "")),
        "simulated": int(bool(props.get("_simulated", False))),
        "operator": str(props.get("_operator", "")),
        "notes": str(props.get("_notes", "")),
        "profile": str(props.get("profile", "")),
        "max_rpm": finite_number(props.get("max_rpm")),
        "complete": int(info.whole),
        "counted": int(info.whole and aside is None),
        "set_aside": aside[1] if aside else "",
        "problem": info.problem,
        "file_bytes": stat.st_size,
        "file_mtime_ns": stat.st_mtime_ns,
    }


def properties_of(path: Path) -> dict[str, Any]:
    """The recording's test properties and header, for its row (empty if unreadable)."""
    from recordings import Recording, RecordingFormatError

    try:
        recording = Recording.open(path, salvage=True)
    except (OSError, RecordingFormatError, ValueError, KeyError):
        return {}
    try:
        meta = recording.metadata
        props: dict[str, Any] = dict(meta.test_properties)
        props.update(
            _started_utc=recording.start_time_utc,
            _seconds=recording.n_samples / recording.sample_rate_hz,
            _rate=recording.sample_rate_hz,
            _source=meta.source,
            _simulated=meta.simulated,
            _operator=meta.operator,
            _notes=meta.notes,
        )
        return props
    finally:
        recording.close()
