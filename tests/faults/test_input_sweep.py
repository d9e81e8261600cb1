"""A tester's sweep: several hundred malformed inputs across the commands (rig files, profiles,
numbers, output paths, recordings of every odd shape), each a real `hwm` process with a time
limit, one line of output a case (`-s` shows them; docs/reliability.md has the figures).

Every case must end cleanly: within its time limit (no hang), exit 0, 1 or 2, no traceback, no
"session error", nothing on stderr but one line when it exits 2. A case that is a mistake (a
value no field can hold, a file that is no rig file, an output that cannot be written) must exit 2.
The inputs are made here with a seeded generator, independently of the hypothesis suites.
"""

from __future__ import annotations

import contextlib
import os
import random
import re
import shutil
import subprocess
import sys
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import pytest

from tests.platforms import posix_only

from .trials import compile_the_model, report

pytestmark = [pytest.mark.faults, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
DEFAULT_RIG = REPO / "rig" / "data" / "default_rig.toml"
TIME_LIMIT_S = 90.0  # a hang, on a loaded 2-core PC (a case takes 1-5 s)
SEED = 2417


@dataclass(frozen=True, slots=True)
class Case:
    name: str
    argv: tuple[str, ...]
    mistake: bool  # must exit 2


@dataclass(frozen=True, slots=True)
class Outcome:
    case: Case
    code: int | None  # None: killed at the time limit
    err: str

    def problem(self) -> str | None:
        if self.code is None:
            return f"no end within {TIME_LIMIT_S:g} s"
        if self.code not in (0, 1, 2):
            return f"exit {self.code}"
        if "Traceback" in self.err or "session error" in self.err:
            return "a traceback or a session error"
        if self.case.mistake and self.code != 2:
            return f"a mistake accepted (exit {self.code})"
        if self.code == 2 and self.err.count("\n") != 1:
            return f"{self.err.count(chr(10))} lines on stderr, not one"
        return None

    def line(self) -> str:
        said = " ".join(self.err.split())[:150]
        verdict = self.problem()
        return f"{'FAIL' if verdict else 'ok  '} {self.code} {self.case.name}: {verdict or said}"


_NUMBER_LINE = re.compile(r"^\s*([A-Za-z_0-9]+)\s*=\s*(-?[0-9][0-9.eE+-]*)\s*(#.*)?$")


def _rig_cases(folder: Path, rng: random.Random) -> list[Case]:
    lines = DEFAULT_RIG.read_text(encoding="utf-8").splitlines()
    numeric = [i for i, line in enumerate(lines) if _NUMBER_LINE.match(line)]
    cases = []
    wrong = ["nan", "inf", "-inf", '"text"', "[]", "{}", "1e400"]
    odd = ["1e308", "-1e308", "0", "-1", "1e-300", "1e12"]
    for k, i in enumerate(rng.sample(numeric, min(len(numeric), 40))):
        key = lines[i].split("=", 1)[0].strip()
        for m, value in enumerate((rng.choice(wrong), rng.choice(odd))):
            changed = [*lines]
            changed[i] = f"{key} = {value}"
            path = folder / f"rig-{k}-{m}-{key}.toml"
            path.write_text("\n".join(changed) + "\n", encoding="utf-8")
            argv = ("config", "check", str(path))
            cases.append(
                Case(f"config check (line {i + 1}: {key} = {value})", argv, value in wrong)
            )
    text = DEFAULT_RIG.read_bytes()
    for k in range(30):
        cut = folder / f"rig-cut-{k}.toml"
        cut.write_bytes(text[: rng.randrange(1, len(text))])
        cases.append(
            Case(
                f"config check (cut at {cut.stat().st_size} B)",
                ("config", "check", str(cut)),
                False,
            )
        )
    for k in range(10):
        junk = folder / f"rig-junk-{k}.toml"
        junk.write_bytes(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 400))))
        cases.append(Case(f"config check (random bytes {k})", ("config", "check", str(junk)), True))
    fifo = folder / "rig.fifo"
    os.mkfifo(fifo)
    (folder / "rig-folder").mkdir()
    (folder / "empty.toml").write_bytes(b"")
    for name, path in (
        ("a named pipe", fifo),
        ("a folder", folder / "rig-folder"),
        ("a missing file", folder / "nope.toml"),
        ("/dev/zero", Path("/dev/zero")),
        ("/dev/null", Path("/dev/null")),
        ("an empty file", folder / "empty.toml"),
    ):
        for command in (("config", "check"), ("config", "show")):
            cases.append(Case(f"{' '.join(command)} ({name})", (*command, str(path)), True))
    return cases


_MAYBE = {5, 11}  # rows a profile may hold or refuse (times that go back, repeated rows)


def _profile_cases(folder: Path, out: Path) -> list[Case]:
    rows = [
        "1e308,200",
        "0,1e308",
        "nan,100",
        "0,inf",
        "a,b",
        "0,100\n-5,200",
        "0,-100000",
        "0;100",
        "",
        "0,100,7",
        "1e13,100",
        "0,100\n0,100\n0,100",
        "\x00\x01",
        "time_s,rpm\n0,100\n1,nan",
    ]
    cases = []
    for k, body in enumerate(rows):
        path = folder / f"profile-{k}.csv"
        path.write_text(body + "\n", encoding="utf-8")
        argv = ("acquire", "--device", "sim", "--fast", "--profile", str(path), "--seconds", "1")
        out_file = ("--out", str(out / f"p{k}.h5"))
        cases.append(Case(f"acquire --profile ({body!r})", (*argv, *out_file), k not in _MAYBE))
    return cases


def _number_cases(recording: Path, out: Path) -> list[Case]:
    bad = ["1e308", "-1e308", "nan", "inf", "-inf", "1e13", "abc", "", "0x10", "--", "1e400", "١٢"]
    fast = ("acquire", "--device", "sim", "--fast")
    cases = []
    for k, value in enumerate(bad):
        cases += [
            Case(
                f"acquire --seconds {value!r}",
                (
                    "acquire",
                    "--device",
                    "sim",
                    "--fast",
                    "--seconds",
                    value,
                    "--out",
                    str(out / f"n{k}.h5"),
                ),
                True,
            ),
            Case(
                f"acquire --rpm {value!r}",
                (
                    "acquire",
                    "--device",
                    "sim",
                    "--fast",
                    "--seconds",
                    "1",
                    "--rpm",
                    value,
                    "--out",
                    str(out / f"r{k}.h5"),
                ),
                True,
            ),
            Case(
                f"export --start {value!r}",
                ("export", str(recording), "--start", value, "-o", str(out / f"e{k}.csv")),
                True,
            ),
            Case(
                f"plot --end {value!r}",
                ("plot", str(recording), "--end", value, "--out", str(out / f"f{k}")),
                True,
            ),
            Case(
                f"selftest --seconds {value!r}",
                ("selftest", "--device", "sim", "--seconds", value),
                True,
            ),
            Case(
                f"acquire --seed {value!r}",
                (*fast, "--seconds", "1", "--seed", value, "--out", str(out / f"s{k}.h5")),
                True,
            ),
        ]
    return cases


def _output_cases(recording: Path, folder: Path) -> list[Case]:
    a_file = folder / "a-file"
    a_file.write_text("x\n")
    locked = folder / "locked"
    locked.mkdir()
    fifo = folder / "out.fifo"
    os.mkfifo(fifo)
    targets = {
        "in a missing folder": folder / "no" / "such" / "x",
        "under a file": a_file / "x",
        "a folder": folder,
        "a named pipe": fifo,
        "/dev/null": Path("/dev/null"),
        "/proc": Path("/proc/x"),
        "/sys": Path("/sys/x"),
        "a name too long": folder / ("n" * 300),
        "the recording itself": recording,
    }
    cases = []
    for what, target in targets.items():
        for argv in (
            ("acquire", "--device", "sim", "--fast", "--seconds", "1", "--out", str(target)),
            ("export", str(recording), "-o", str(target)),
            ("recover", str(recording), "-o", str(target)),
            ("plot", str(recording), "--out", str(target)),
            ("fit", str(recording), "--save", str(target)),
        ):
            if what in ("a folder", "/dev/null", "in a missing folder") and argv[0] == "plot":
                continue  # --out of plot is a folder, made if missing: its to write in
            # fit --save and recover: a fit that finds nothing to save (exit 1), a complete file
            # with nothing to recover, may end before the path is looked at.
            cases.append(Case(f"{argv[0]} output {what}", argv, argv[0] not in ("fit", "recover")))
    return cases


_CHANGES: list[Callable[[h5py.File, random.Random], None]] = []


def _change(
    function: Callable[[h5py.File, random.Random], None],
) -> Callable[[h5py.File, random.Random], None]:
    _CHANGES.append(function)
    return function


_VALUES: list[object] = [
    1e-300,
    1e308,
    0.0,
    -1.0,
    float("nan"),
    float("inf"),
    -(2**62),
    2**62,
    "[]",
    '["x","x"]',
    "garbage",
    b"\xff\xfe",
    np.array([1.0, 2.0]),
    np.int64(7),
    "",
    "2026-99-99",
]


@_change
def _root_attribute(f: h5py.File, rng: random.Random) -> None:
    f.attrs[rng.choice(sorted(f.attrs))] = rng.choice(_VALUES)


@_change
def _channel_attribute(f: h5py.File, rng: random.Random) -> None:
    ds = f["channels"][rng.choice(sorted(f["channels"]))]
    ds.attrs[rng.choice(sorted(ds.attrs))] = rng.choice(_VALUES)


@_change
def _delete(f: h5py.File, rng: random.Random) -> None:
    names: list[str] = []
    f.visit(names.append)
    del f[rng.choice(names)]


@_change
def _retype(f: h5py.File, rng: random.Random) -> None:
    names: list[str] = []
    f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    name = rng.choice(names)
    shape = f[name].shape
    del f[name]
    dtype = rng.choice([np.int64, np.float64, np.uint8, "S4"])
    f.create_dataset(name, data=np.zeros(shape, dtype=dtype))


@_change
def _table_rows(f: h5py.File, rng: random.Random) -> None:
    table = f[rng.choice(["events", "gaps"])]
    n = rng.randrange(1, 4)
    for ds in table.values():
        ds.resize((n,))
        if ds.dtype.kind in "iu":
            ds[:] = [rng.choice([-3, 0, 10**6, 2**40, 19_999, 20_000]) for _ in range(n)]


@_change
def _samples(f: h5py.File, rng: random.Random) -> None:
    ds = f["channels"][rng.choice(sorted(f["channels"]))]
    ds[rng.randrange(ds.shape[0]) :] = rng.choice([np.nan, np.inf, -np.inf, 1e38, 0.0])


def _recording_cases(recording: Path, folder: Path, rng: random.Random, n: int) -> list[Case]:
    commands = ["info", "export", "replay", "plot", "recover", "fit", "info --verify"]
    cases = []
    for k in range(n):
        path = folder / f"rec-{k}.h5"
        shutil.copy(recording, path)
        changes = rng.sample(_CHANGES, rng.randrange(1, 3))
        with h5py.File(path, "a") as f:
            for change in changes:
                # A change h5py refuses is no file.
                with contextlib.suppress(TypeError, ValueError, KeyError, OSError, RuntimeError):
                    change(f, rng)
        what = "+".join(c.__name__.strip("_") for c in changes)
        if rng.random() < 0.2:
            data = path.read_bytes()
            path.write_bytes(data[: rng.randrange(len(data))])
            what += "+cut"
        command = commands[k % len(commands)].split()
        extra = {
            "export": ["-o", str(folder / f"rec-{k}.csv")],
            "plot": ["--out", str(folder / f"rec-{k}-figures")],
            "recover": ["-o", str(folder / f"rec-{k}-copy.h5")],
        }.get(command[0], [])
        cases.append(
            Case(
                f"{' '.join(command)} ({what})",
                (command[0], str(path), *command[1:], *extra),
                False,
            )
        )
    return cases


def _run(case: Case, cwd: Path) -> Outcome:
    env = {**os.environ, "PYTHONPATH": str(REPO), "QT_QPA_PLATFORM": "offscreen"}
    try:
        done = subprocess.run(
            [sys.executable, "-m", "rig.cli", *case.argv],
            capture_output=True,
            text=True,
            errors="replace",
            timeout=TIME_LIMIT_S,
            env=env,
            cwd=cwd,
            stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired as expired:
        err = expired.stderr if isinstance(expired.stderr, str) else ""
        return Outcome(case, None, err)
    return Outcome(case, done.returncode, done.stderr)


@posix_only("named pipes, /proc and /sys")
@pytest.mark.timeout(3600)
def test_several_hundred_malformed_inputs_end_in_one_line_or_in_output(tmp_path: Path) -> None:
    compile_the_model()
    rng = random.Random(SEED)
    recording = tmp_path / "run.h5"
    made = subprocess.run(
        [
            sys.executable,
            "-m",
            "rig.cli",
            "acquire",
            "--device",
            "sim",
            "--fast",
            "--rpm",
            "300",
            "--seconds",
            "2",
            "--seed",
            "1",
            "--out",
            str(recording),
        ],
        capture_output=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        check=True,
        timeout=300,
    )
    del made
    outputs = tmp_path / "out"
    outputs.mkdir()
    cases = (
        _rig_cases(tmp_path, rng)
        + _profile_cases(tmp_path, outputs)
        + _number_cases(recording, outputs)
        + _output_cases(recording, tmp_path)
        + _recording_cases(recording, tmp_path, rng, 140)
    )
    before = recording.read_bytes()
    with ThreadPoolExecutor(max_workers=2) as pool:
        outcomes = list(pool.map(lambda c: _run(c, tmp_path), cases))
    for outcome in outcomes:
        print(outcome.line())
    failed = [o for o in outcomes if o.problem()]
    codes = Counter(o.code for o in outcomes)
    report(
        "input sweep",
        cases=len(outcomes),
        failed=len(failed),
        exit_0=codes[0],
        exit_1=codes[1],
        exit_2=codes[2],
        hangs=codes[None],
    )
    assert recording.read_bytes() == before  # nothing a command read was changed
    assert not failed, "\n".join(o.line() for o in failed)
