"""Start-up benchmark: how soon `hwm` answers, as a command-line tool should.

Targets: `hwm --help` (and `hwm --version`) within 0.3 s of the command; once the model is
compiled, the first progress line of a run (`hwm acquire --device sim`) within 1 s. Each figure
is the median of fresh processes, measured from the moment the process is started: the wall time
the user waits (judged against the target) and the CPU time the process used (what a loaded
machine stretches); Python's own start-up (`python -c pass`) is printed as the floor.

Run: ``python bench/bench_startup.py [--repeats N]`` (exit 1 if a target is missed).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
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
HWM = [sys.executable, "-c", "import sys; from rig.cli.main import main; sys.exit(main())"]


def run_to_exit(command: list[str]) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of a fresh process run to its end."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run(command, capture_output=True, check=True, cwd=ROOT)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _cpu_so_far(pid: int) -> float:
    """CPU seconds a running process has used, all its threads (Linux; NaN elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return math.nan
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def first_progress_line(folder: Path) -> tuple[float, float]:
    """(wall, CPU) seconds from starting `hwm acquire --device sim` to its first progress line."""
    out = folder / "run.h5"
    out.unlink(missing_ok=True)
    command = [*HWM, "acquire", "--device", "sim", "--seconds", "1", "--fast", "--out", str(out)]
    started = time.perf_counter()
    process = subprocess.Popen(
        command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    assert process.stderr is not None
    seen = ""
    wall = cpu = math.nan
    while True:
        char = process.stderr.read(1)
        if not char:
            break
        seen += char
        if "acquire " in seen and char in "\r\n":
            wall = time.perf_counter() - started
            cpu = _cpu_so_far(process.pid)
            break
    process.stderr.read()
    if process.wait(timeout=120) != 0:
        raise RuntimeError(f"hwm acquire failed: {seen[-500:]}")
    return wall, cpu


def verdict(value: float, target: float) -> str:
    if value <= target:
        return f"ok (target ≤ {target:g} s, {target / value:.1f}× margin)"
    return f"MISSED (target ≤ {target:g} s)"


def medians(samples: list[tuple[float, float]]) -> tuple[float, float]:
    return statistics.median(s[0] for s in samples), statistics.median(s[1] for s in samples)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="fresh processes per figure")
    args = parser.parse_args()

    # Compile (or load) the model once, so the run figure is the start-up of a compiled model.
    subprocess.run(
        [sys.executable, "-c", "from rig.cli.model_compile import compile_model_first as c; c()"],
        check=True,
        cwd=ROOT,
    )
    n = args.repeats
    floor = medians([run_to_exit([sys.executable, "-c", "pass"]) for _ in range(n)])
    help_s = medians([run_to_exit([*HWM, "--help"]) for _ in range(n)])
    version_s = medians([run_to_exit([*HWM, "--version"]) for _ in range(n)])
    with tempfile.TemporaryDirectory() as folder:
        lines = [first_progress_line(Path(folder)) for _ in range(max(3, n // 2))]
    first_s = medians(lines)

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(f"cores: {os.cpu_count()}, load average {load:.1f}, fresh processes per figure: {n}")
    print("medians, wall (what the user waits) and CPU (the process's own work):")
    print(f"{'python -c pass (the floor)':38} wall {floor[0]:.3f} s  CPU {floor[1]:.3f} s")
    rows = (
        ("hwm --help", help_s, HELP_TARGET_S),
        ("hwm --version", version_s, HELP_TARGET_S),
        ("hwm acquire --device sim: first line", first_s, FIRST_LINE_TARGET_S),
    )
    missed = False
    for name, (wall, cpu), target in rows:
        print(f"{name:38} wall {wall:.3f} s  CPU {cpu:.3f} s  {verdict(wall, target)}")
        missed = missed or not wall <= target
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
