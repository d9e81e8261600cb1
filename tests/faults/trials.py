"""What every fault trial checks of the recording a run left, and where the trials' figures go.

A trial's recording must open (SWMR for a killed writer), hold every channel at one length, keep
the model traces no longer than the channels, and end with the event that says why the run
ended (where the file could still take it). The figures of each trial are printed (``-s``) and,
when ``HWM_FAULT_REPORT`` names a file, added to it as one JSON line, for docs/reliability.md.
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from recordings import Event, Recording


@dataclass(frozen=True, slots=True)
class FileFigures:
    samples: int  # a channel
    seconds: float
    complete: bool
    sim_rows: int  # rows of the shortest model trace (-1: none)
    last_event: Event | None


def check_recording(path: Path, *, salvage: bool = False) -> FileFigures:
    """Open the recording as every reader does and check the promises every fault keeps
    (``salvage``: a file a failed write left shorter than its header says)."""
    with Recording.open(path, salvage=salvage) as rec:
        n = rec.n_samples
        complete = rec.complete
        events = rec.events
        rate = rec.sample_rate_hz
        sim = rec.read_sim_indices(0, n) if rec.stored_sim_traces else {}
        assert rec.notices == [], rec.notices  # channels of one length: nothing set aside
        assert rec.truncated == salvage
        data = rec.read_indices(0, n)
        assert data.shape[1] == n
        # The datasets as stored (every channel resized together, block by block).
        f = rec.hdf5_file
        lengths = {name: int(ds.shape[0]) for name, ds in f["channels"].items()}
        sim_rows = [int(ds.shape[0]) for ds in f["sim"].values()] if "sim" in f else []
    assert len(set(lengths.values())) == 1, lengths
    assert all(rows <= max(lengths.values()) for rows in sim_rows), (sim_rows, lengths)
    assert all(len(v) == n for v in sim.values())
    return FileFigures(
        n, n / rate, complete, min(sim_rows) if sim_rows else -1, events[-1] if events else None
    )


def compile_the_model() -> None:
    """The model's first compile prints two lines on stderr (a fresh checkout): done here, so a
    trial's stderr holds only what its run says."""
    from rig.cli.model_compile import compile_model_first

    compile_model_first(io.StringIO())


def report(trial: str, **figures: object) -> None:
    line = {"trial": trial, **figures}
    print(f"fault trial {trial}: " + ", ".join(f"{k}={v}" for k, v in figures.items()))
    target = os.environ.get("HWM_FAULT_REPORT")
    if target:
        with open(target, "a", encoding="utf-8") as out:
            out.write(json.dumps(line, default=_plain) + "\n")


def _plain(value: object) -> object:
    if isinstance(value, Event):
        return asdict(value)
    return str(value)
