"""Property: whatever a recording's layout holds (any root or channel attribute set to any value,
a dataset removed or replaced by one of another type, shape or storage, table rows anywhere, the
file cut at any byte), every command that reads recordings ends in its output or in one line:
exit 0, 1 or 2, never an exception, a traceback, a "session error" or a raw numpy warning; exit 2
is one line naming the file; the file read is never changed.

The recording fuzzed is a real one (`hwm acquire --device sim`), 1 s at 10 kS/s."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rig.cli.main import main

ROOT_ATTRIBUTES = (
    "channel_names",
    "first_sample_index",
    "format",
    "format_version",
    "notes",
    "operator",
    "sample_rate_hz",
    "sim_trace_names",
    "simulated",
    "software_version",
    "source",
    "start_time_utc",
    "test.max_rpm",
    "test.profile",
)
CHANNEL_ATTRIBUTES = (
    "calibration_offset",
    "calibration_scale",
    "calibration_units",
    "calibration_method",
    "range_v",
    "units",
    "physical_channel",
)
DATASETS = (
    "channels/lvdt_x",
    "channels/damper_l1",
    "complete",
    "config",
    "events/kind",
    "events/message",
    "events/sample_index",
    "gaps/count",
    "gaps/first_index",
    "overview/level0/lvdt_x",
    "overview/level2/lvdt_y",
    "result/run_up/speed_rpm",
    "result/run_up_stored",
    "sim/setpoint_rpm",
    "sim/speed_rpm",
    "sim/model_lvdt_x",
)
GROUPS = ("channels", "events", "gaps", "overview", "result", "sim")

# Values as a script, MATLAB or a damaged disk might leave them.
_text = st.text(
    st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=24
)
VALUES: st.SearchStrategy[Any] = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e-300, 1e308, -1e308, 2.0**63, 0.5, 1e7 + 1]),
    st.integers(-(2**63), 2**63 - 1),
    _text,
    st.binary(max_size=12),
    st.sampled_from(
        [
            "[]",
            '["lvdt_x", "lvdt_x"]',
            '["a/b"]',
            '["nope"]',
            "[1, 2]",
            "{",
            "2026-13-45T99:00:00Z",
            "1.9",
            "2.0",
            "hwm-rig recording",
            "not-hwm",
        ]
    ),
    st.lists(st.floats(allow_nan=True), min_size=0, max_size=3).map(np.array),
    st.just(np.array([[1, 2], [3, 4]], dtype=np.int64)),
)
DTYPES = (np.int64, np.float64, np.float32, np.uint8, np.dtype("S8"), np.int8)
SHAPES = ((), (0,), (7,), (20_000,), (40_000,), (3, 4))


@functools.cache
def _recording_bytes() -> bytes:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "run.h5"
        argv = ["acquire", "--device", "sim", "--fast", "--rpm", "300", "--seconds", "1"]
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            assert main([*argv, "--seed", "5", "--out", str(path)]) == 0
        return path.read_bytes()


def _apply(f: h5py.File, change: tuple[Any, ...]) -> None:
    kind = change[0]
    if kind == "root":
        f.attrs[change[1]] = change[2]
    elif kind == "delroot":
        del f.attrs[change[1]]
    elif kind == "channel":
        f[f"channels/{change[1]}"].attrs[change[2]] = change[3]
    elif kind == "delete":
        del f[change[1]]
    elif kind == "replace":
        _, where, dtype, shape, chunked = change
        del f[where]
        data = np.zeros(shape, dtype=dtype)
        if chunked and shape not in ((), (0,)):
            f.create_dataset(where, data=data, chunks=True, maxshape=(None,) * len(shape))
        else:
            f.create_dataset(where, data=data)
    elif kind == "rows":
        _, table, values = change
        for name, ds in f[table].items():
            ds.resize((len(values),))
            if ds.dtype.kind in "iuf":
                ds[:] = np.asarray(values, dtype=np.int64)
            else:
                ds[:] = np.array([b"x"] * len(values), dtype=ds.dtype)
            del name


_changes = st.one_of(
    st.tuples(st.just("root"), st.sampled_from(ROOT_ATTRIBUTES), VALUES),
    st.tuples(st.just("delroot"), st.sampled_from(ROOT_ATTRIBUTES)),
    st.tuples(
        st.just("channel"),
        st.sampled_from(["lvdt_x", "damper_r1"]),
        st.sampled_from(CHANNEL_ATTRIBUTES),
        VALUES,
    ),
    st.tuples(st.just("delete"), st.sampled_from(DATASETS + GROUPS)),
    st.tuples(
        st.just("replace"),
        st.sampled_from(DATASETS),
        st.sampled_from(DTYPES),
        st.sampled_from(SHAPES),
        st.booleans(),
    ),
    st.tuples(
        st.just("rows"),
        st.sampled_from(["events", "gaps"]),
        st.lists(
            st.one_of(st.integers(-5, 25_000), st.integers(-(2**62), 2**62)),
            min_size=1,
            max_size=4,
        ),
    ),
)
# A cut: none (three examples in four), or at a fraction of the file's length.
_cuts = st.one_of(st.none(), st.none(), st.none(), st.floats(0.0, 1.0))


def _mutated(folder: Path, changes: list[tuple[Any, ...]], cut: float | None) -> Path:
    path = folder / "run.h5"
    path.write_bytes(_recording_bytes())
    with h5py.File(path, "a") as f:
        for change in changes:
            # A change h5py itself refuses (an attribute type it cannot store) is not a file.
            with contextlib.suppress(TypeError, ValueError, KeyError, OSError, RuntimeError):
                _apply(f, change)
    if cut is not None:
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * cut)])
    return path


def _extra(command: str, folder: Path) -> list[str]:
    return {
        "export": ["-o", str(folder / "x.csv")],
        "plot": ["--out", str(folder / "figures")],
        "recover": ["-o", str(folder / "copy.h5")],
        "fit": [],
        "info": [],
        "replay": [],
    }[command]


def _check(command: str, changes: list[tuple[Any, ...]], cut: float | None) -> None:
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        path = _mutated(folder, changes, cut)
        before = hashlib.sha256(path.read_bytes()).hexdigest()
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main([command, str(path), *_extra(command, folder)])
        text = err.getvalue()
        assert code in (0, 1, 2), (code, text)
        assert "Traceback" not in text and "session error" not in text, text
        assert "Warning" not in text, text
        if code == 2:
            assert text.count("\n") == 1 and text.startswith(f"hwm {command}: error: "), text
        assert hashlib.sha256(path.read_bytes()).hexdigest() == before  # never changed
        shutil.rmtree(folder / "figures", ignore_errors=True)


_EXAMPLES = {"info": 100, "export": 50, "recover": 80, "replay": 60, "fit": 60, "plot": 20}


@pytest.mark.timeout(900)
@pytest.mark.parametrize("command", list(_EXAMPLES))
def test_no_layout_makes_a_command_raise_or_say_more_than_one_line(command: str) -> None:
    @settings(
        max_examples=_EXAMPLES[command],
        deadline=None,
        derandomize=os.environ.get("HWM_FUZZ_RANDOM") is None,
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(changes=st.lists(_changes, min_size=1, max_size=3), cut=_cuts)
    def fuzz(changes: list[tuple[Any, ...]], cut: float | None) -> None:
        _check(command, changes, cut)

    fuzz()
