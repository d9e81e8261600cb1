"""A short simulated recording for the tests of the pictures (`hwm plot`, the window)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from recordings import Recording
from rig.cli.main import main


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


def assert_figures_close(a: object, b: object) -> None:
    """A replay's figures against a reference's: every number within 0.1 % (and 1e-3 of its
    unit near zero); everything else equal."""
    assert type(a) is type(b)
    for field in dataclasses.fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, tuple):
            assert len(x) == len(y), field.name
            for p, q in zip(x, y, strict=True):
                assert_figures_close(p, q)
        elif isinstance(x, float) and not isinstance(x, bool):
            assert math.isnan(x) == math.isnan(y), field.name
            if not math.isnan(x):
                assert x == pytest.approx(y, rel=1e-3, abs=1e-3), field.name
        else:
            assert x == y, field.name
