"""Start-up benchmark: how soon `hwm` answers, as a command-line tool should.

Targets: `hwm --help` (and `hwm --version`) within 0.3 s of the command; once the model is
compiled, the first progress line of a run (`hwm acquire --device sim`) within 1 s. Each figure
is the median of fresh processes, measured from the moment the process is started; Python's own
start-up (`python -c pass`) is printed beside them as the floor nothing can go below.

Run: ``python bench/bench_startup.py [--repeats N]`` (exit 1 if a target is missed).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HELP_TARGET_S = 0.3
FIRST_LINE_TARGET_S = 1.0
ROOT = Path(__file__).resolve().parents[1]
# What the installed `hwm` script runs.
HWM = [sys.executable, "-c", "import sys; from rig.cli import main; sys.exit(main())"]


def run_to_exit(command: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run(command, capture_output=True, check=True, cwd=ROOT)
    return time.perf_counter() - started


def first_progress_line(folder: Path) -> float:
    """Seconds from starting `hwm acquire --device sim` to its first progress line on stderr."""
    out = folder / "run.h5"
    out.unlink(missing_ok=True)
    command = [*HWM, "acquire", "--device", "sim", "--seconds", "1", "--fast", "--out", str(out)]
    started = time.perf_counter()
    process = subprocess.Popen(
        command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    assert process.stderr is not None
    seen = ""
    elapsed = float("nan")
    while True:
        char = process.stderr.read(1)
        if not char:
            break
        seen += char
        if "acquire " in seen and char in "\r\n":
            elapsed = time.perf_counter() - started
            break
    process.stderr.read()
    if process.wait(timeout=120) != 0:
        raise RuntimeError(f"hwm acquire failed: {seen[-500:]}")
    return elapsed


def verdict(value: float, target: float) -> str:
    return (
        f"ok (target ≤ {target:g} s, {target / value:.1f}× margin)"
        if value <= target
        else (f"MISSED (target ≤ {target:g} s)")
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="fresh processes per figure")
    args = parser.parse_args()

    # Compile (or load) the model once, so the run figure is the start-up of a compiled model.
    subprocess.run(
        [sys.executable, "-c", "from rig.model_compile import compile_model_first as c; c()"],
        check=True,
        cwd=ROOT,
    )
    floor = statistics.median(
        run_to_exit([sys.executable, "-c", "pass"]) for _ in range(args.repeats)
    )
    help_s = statistics.median(run_to_exit([*HWM, "--help"]) for _ in range(args.repeats))
    version_s = statistics.median(run_to_exit([*HWM, "--version"]) for _ in range(args.repeats))
    with tempfile.TemporaryDirectory() as folder:
        first_lines = [first_progress_line(Path(folder)) for _ in range(max(3, args.repeats // 2))]
    first_s = statistics.median(first_lines)

    print(f"cores: {os.cpu_count()}, fresh processes per figure: {args.repeats}")
    print(f"python -c pass (the floor)             median {floor:.3f} s")
    for name, value in (("hwm --help", help_s), ("hwm --version", version_s)):
        print(
            f"{name:38} median {value:.3f} s  (floor + {value - floor:.3f} s)  "
            f"{verdict(value, HELP_TARGET_S)}"
        )
    print(
        f"hwm acquire --device sim: first line   median {first_s:.3f} s  "
        f"(min {min(first_lines):.3f}, max {max(first_lines):.3f})  "
        f"{verdict(first_s, FIRST_LINE_TARGET_S)}"
    )
    missed = help_s > HELP_TARGET_S or version_s > HELP_TARGET_S or first_s > FIRST_LINE_TARGET_S
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
