"""A short simulated recording for the tests of the pictures (`hwm plot`, the window)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from recordings import Recording
from rig.cli import main


def make_recording(out: Path, rpm: float = 400.0, seconds: float = 5.5) -> Path:
    """`hwm acquire --device sim --fast`: a ramp at the drive's 150 rpm/s, then a hold."""
    code = main(
        [
            "acquire",
            "--device",
            "sim",
            "--fast",
            "--rpm",
            f"{rpm:g}",
            "--seconds",
            f"{seconds:g}",
            "--seed",
            "3",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert code == 0
    return out


def make_tdms(source: Path, out: Path) -> Path:
    """The recording's volts as a LabVIEW-style TDMS file (no rig file, no calibration)."""
    from nptdms import ChannelObject, TdmsWriter

    with Recording.open(source) as rec, TdmsWriter(out) as writer:
        data = rec.read_indices(0, rec.n_samples)
        writer.write_segment(
            [
                ChannelObject(
                    "rig",
                    name,
                    np.asarray(row, dtype=np.float64),
                    properties={"wf_increment": 1.0 / rec.sample_rate_hz},
                )
                for name, row in zip(rec.channel_names, data, strict=True)
            ]
        )
    return out
