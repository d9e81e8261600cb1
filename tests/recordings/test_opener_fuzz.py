"""Property: whatever bytes a file holds (a recording or a TDMS file with bytes flipped, cut or
shuffled), opening and reading it gives a result or one of the project's own errors, never any
other exception."""

from __future__ import annotations

import functools
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nptdms import ChannelObject, TdmsWriter

from recordings import Recording, RecordingFormatError, open_recording
from recordings.verify import verify

from .support import blocks, write


@functools.cache
def _hdf5_bytes() -> bytes:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "run.h5"
        writer = write(path, blocks([1500, 1500]), sim_trace_names=())
        assert writer.error is None
        return path.read_bytes()


@functools.cache
def _tdms_bytes() -> bytes:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "run.tdms"
        props = {"wf_increment": 0.001, "unit_string": "V"}
        with TdmsWriter(path) as w:
            for k in range(3):
                w.write_segment(
                    [
                        ChannelObject("G", name, np.arange(200.0) + k, properties=props)
                        for name in ("lvdt_x", "lvdt_y")
                    ]
                )
        return path.read_bytes()


def _mutations(size: int) -> st.SearchStrategy[list[tuple[str, int, int]]]:
    position = st.integers(0, size - 1)
    one = st.one_of(
        st.tuples(st.just("flip"), position, st.integers(0, 7)),
        st.tuples(st.just("set"), position, st.integers(0, 255)),
        st.tuples(st.just("cut"), position, st.just(0)),
        st.tuples(st.just("swap"), position, position),
    )
    return st.lists(one, min_size=1, max_size=4)


def _mutate(data: bytes, mutations: list[tuple[str, int, int]]) -> bytes:
    out = bytearray(data)
    for kind, a, b in mutations:
        if not out:
            break
        a %= len(out)
        if kind == "flip":
            out[a] ^= 1 << b
        elif kind == "set":
            out[a] = b
        elif kind == "cut":
            del out[a:]
        else:  # swap two 64-byte pieces: a shuffled copy
            b %= len(out)
            pa, pb = bytes(out[a : a + 64]), bytes(out[b : b + 64])
            if len(pa) == len(pb):
                out[a : a + 64], out[b : b + 64] = pb, pa
    return bytes(out)


def _exercise(path: Path, salvage: bool) -> None:
    try:
        recording = open_recording(path, salvage=salvage)
    except RecordingFormatError:
        return
    try:
        n = recording.n_samples
        _ = (recording.channels, recording.metadata, recording.duration_s)
        _ = (recording.events, recording.gaps, recording.description)
        recording.read_indices(0, min(n, 4000))
        recording.overview(max_points=200)
        if isinstance(recording, Recording):
            _ = (recording.complete, recording.sim_trace_names, recording.live)
            recording.read_sim(0.0, None)
            verify(recording)
    except RecordingFormatError:
        pass
    finally:
        recording.close()


@settings(max_examples=100, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_any_damaged_hdf5_recording_opens_or_is_refused_with_our_error(data: st.DataObject) -> None:
    original = _hdf5_bytes()
    damaged = _mutate(original, data.draw(_mutations(len(original))))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "run.h5"
        path.write_bytes(damaged)
        for salvage in (False, True):
            _exercise(path, salvage)


@settings(max_examples=100, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_any_damaged_tdms_file_opens_or_is_refused_with_our_error(data: st.DataObject) -> None:
    original = _tdms_bytes()
    damaged = _mutate(original, data.draw(_mutations(len(original))))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "run.tdms"
        path.write_bytes(damaged)
        for salvage in (False, True):
            _exercise(path, salvage)
