"""`hwm plot` of a 10-minute recording: the time to the last figure, and where it goes.

Run: ``python bench/bench_plot.py [--file REC.h5] [--seconds 600] [--repeats 1]``. Without
``--file`` a recording of ``--seconds`` at 7 × 10 kS/s is made first on the simulated card
(``hwm acquire --fast --rpm 800``, a few minutes). Each measurement is a fresh ``hwm plot``
process; reported: wall time of the whole command, and inside it the replay through the session
(the pipeline that gives the model traces and revolutions) and the drawing of the figures, with
the process's peak RSS. Target: 10 s for a 10-minute recording, met with the 3x margin a slower
machine needs (<= 3.3 s here).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 10.0
MARGIN = 3.0

_CHILD = """
import json, sys, time
sys.path.insert(0, {root!r})
t0 = time.perf_counter()
import matplotlib
matplotlib.use("Agg")
from rig.replay_capture import replay_run
from rig.run_figures import write_figures
t1 = time.perf_counter()
run = replay_run({path!r})
t2 = time.perf_counter()
paths, notes = write_figures(run, __import__("pathlib").Path({out!r}), "bench")
t3 = time.perf_counter()
with open("/proc/self/status") as status:
    rss_kb = next(int(l.split()[1]) for l in status if l.startswith("VmHWM:"))
print(json.dumps(dict(import_s=t1 - t0, replay_s=t2 - t1, figures_s=t3 - t2,
                      figures=len(paths), revolutions=len(run.revolutions),
                      duration_s=run.duration_s, rss_mb=rss_kb / 1e3,
                      cpu_s=time.process_time())))
"""


def make_recording(path: Path, seconds: float) -> None:
    command = [sys.executable, "-m", "rig.cli", "acquire", "--device", "sim", "--fast"]
    command += ["--rpm", "800", "--seconds", f"{seconds:g}", "--out", str(path), "--json"]
    subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)


def measure(path: Path, out: Path) -> dict[str, float]:
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", _CHILD.format(root=str(ROOT), path=str(path), out=str(out))],
        check=True,
        capture_output=True,
        text=True,
    )
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    figures["wall_s"] = time.perf_counter() - start
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--file", type=Path, help="an existing recording (default: make one)")
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = args.file
        if path is None:
            path = Path(tmp) / "ten-minutes.h5"
            print(f"making a {args.seconds:g} s recording on the simulated card ...", flush=True)
            make_recording(path, args.seconds)
        runs = [measure(path, Path(tmp)) for _ in range(args.repeats)]
    wall = statistics.median(r["wall_s"] for r in runs)
    replay = statistics.median(r["replay_s"] for r in runs)
    drawing = statistics.median(r["figures_s"] for r in runs)
    cpu = statistics.median(r["cpu_s"] for r in runs)
    first = runs[0]
    with open("/proc/loadavg") as load:
        load_average = load.read().split()[0]
    print(
        f"hwm plot of {first['duration_s']:.0f} s ({first['revolutions']} revolutions, "
        f"{first['figures']} figures): {wall:.2f} s wall (median of {len(runs)}): replay "
        f"through the session {replay:.2f} s, figures {drawing:.2f} s, imports "
        f"{first['import_s']:.2f} s; CPU {cpu:.2f} s (a wall time well above it is a machine "
        f"busy with others: load average {load_average}); peak RSS "
        f"{max(r['rss_mb'] for r in runs):.0f} MB"
    )
    scaled = TARGET_S * first["duration_s"] / 600.0
    limit = scaled / MARGIN
    ok = wall <= limit
    print(
        f"target: <= {scaled:.1f} s for this length, {limit:.2f} s with the {MARGIN:g}x margin: "
        f"{'ok' if ok else 'MISSED'}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
