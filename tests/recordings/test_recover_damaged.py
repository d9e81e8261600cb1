"""`hwm recover` on damaged files: it saves what can be saved, says what could not, and never
ends in a traceback."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import h5py
import pytest

from recordings import Recording
from tests.cli_support import run_cli
from tests.recordings.support import blocks, write


def _recording(tmp_path: Path) -> Path:
    path = tmp_path / "run.h5"
    write(path, blocks([1000] * 20))
    return path


def _cut(fraction: float) -> Callable[[Path], None]:
    def cut(path: Path) -> None:
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * fraction)])

    return cut


def _replace(where: str, value: object, *, complete: int = 1) -> Callable[[Path], None]:
    def change(path: Path) -> None:
        with h5py.File(path, "a") as f:
            f["complete"][()] = complete
            if where in f:
                data = f[where][()]
                del f[where]
            if value is not None:
                f[where] = data if value == "same, contiguous" else value

    return change


@pytest.mark.parametrize(
    ("damage", "said"),
    [
        (_cut(0.1), "truncated"),
        (_cut(0.5), "truncated"),
        (_replace("complete", None), "/complete is missing"),
        (_replace("complete", "yes"), "/complete holds object values"),
        (_replace("events/kind", "same, contiguous", complete=0), "not closed"),
    ],
    ids=[
        "cut at 10 %",
        "cut at 50 %",
        "/complete missing",
        "/complete a string",
        "contiguous events",
    ],
)
def test_recover_saves_what_can_be_saved_and_says_what_not(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    damage: Callable[[Path], None],
    said: str,
) -> None:
    path = _recording(tmp_path)
    damage(path)
    out = tmp_path / "copy.h5"
    code, text, err = run_cli(capsys, "recover", str(path), "-o", str(out))
    assert code == 0 and err == "", err
    assert said in text and f"wrote       {out}: closed and complete" in text
    with Recording.open(out) as copy:  # without salvage: the copy is whole
        assert copy.complete and copy.notices == []
        n = copy.n_samples
        assert 0 <= n <= 20_000  # a file cut at 10 % may keep its metadata and events only
        assert copy.read_indices(0, n).shape == (3, n)
        assert copy.events[-1].kind == "recovered"
    with h5py.File(out, "r") as plain:  # any HDF5 tool opens it
        assert int(plain["complete"][()]) == 1
