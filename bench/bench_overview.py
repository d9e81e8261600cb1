"""Open a recording and draw its whole-file overview: a 1-minute and a 1-hour file compared.

Run: ``python bench/bench_overview.py [--repeats 5] [--max-points 2000]``. Both files are written
at 7 channels × 10 kS/s by the real writer into a temporary directory (the hour is ~1 GB and
takes a little while), then each measurement runs in a fresh child process: open, read the
overview at the level that draws the whole file in at most ``max_points`` bins, close. Reported:
median wall time, peak Python allocation while opening and drawing (tracemalloc), and the
child's peak RSS (including the interpreter, numpy and h5py). Targets: <= 0.5 s and <= 200 MB,
and no slower for the hour.
The files were just written, so they are in the page cache: this is the warm-cache figure.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from daq.block import Block
from recordings import ChannelInfo, RecordingMetadata, RecordingWriter

RATE = 10_000.0
TARGET_S = 0.5  # open + whole-file overview of the hour
TARGET_MB = 200.0  # the process's peak RSS while doing it
NAMES = ("lvdt_x", "lvdt_y", "spring_l", "spring_r", "damper_1", "damper_2", "damper_3")

_CHILD = """
import json, resource, sys, time, tracemalloc
sys.path.insert(0, {root!r})
tracemalloc.start()
t0 = time.perf_counter()
from recordings import Recording
t_import = time.perf_counter()
tracemalloc.reset_peak()  # count what opening and drawing allocate, not the imports
base = tracemalloc.get_traced_memory()[0]
with Recording.open({path!r}) as rec:
    ov = rec.overview(max_points={max_points})
    t_open_draw = time.perf_counter() - t_import
    result = dict(level=ov.level, bins=ov.n_bins, duration_s=rec.duration_s)
peak = tracemalloc.get_traced_memory()[1] - base
# VmHWM is this process's own peak; ru_maxrss would carry the parent's peak over fork and exec.
try:
    with open("/proc/self/status") as status:
        rss_kb = next(int(l.split()[1]) for l in status if l.startswith("VmHWM:"))
except OSError:
    rss_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps(dict(result, seconds=t_open_draw, import_s=t_import - t0, py_peak_mb=peak / 1e6,
                      rss_mb=rss_kb / 1e3)))
"""


def write_file(
    path: Path, seconds: float, names: tuple[str, ...] = NAMES, *, model: bool = False
) -> None:
    """A recording of ``seconds`` of phase-shifted sines on ``names``, written as the recorder
    writes a run (also used by bench_gui_replay). ``model``: with the model traces a run on the
    simulated card records beside them (``model_<channel>``, the speed and its setpoint)."""
    block = 100_000
    t = np.arange(block) / RATE
    channels = [ChannelInfo(n, physical_channel=f"Dev1/ai{i}") for i, n in enumerate(names)]
    sim_names = (*(f"model_{n}" for n in names), "speed_rpm", "setpoint_rpm") if model else ()
    writer = RecordingWriter(
        path,
        channels,
        RATE,
        RecordingMetadata(source="bench"),
        queue_blocks=8,
        sim_trace_names=sim_names,
    )
    with writer:
        for k in range(int(seconds * RATE / block)):
            phase = 2 * np.pi * 13.3 * (t + k * block / RATE)
            volts = np.vstack([np.sin(phase + i) * (1 + 0.1 * i) for i in range(len(names))])
            writer.submit(Block(k * block, RATE, names, volts), timeout_s=60.0)
            if model:
                traces = {f"model_{n}": 0.95 * np.sin(phase + i + 0.1) for i, n in enumerate(names)}
                traces["speed_rpm"] = 798.0 + 0.5 * np.sin(phase / 13.3)
                traces["setpoint_rpm"] = np.full(block, 798.0)
                writer.submit_sim(k * block, traces, timeout_s=60.0)
    if writer.error is not None:
        raise writer.error


def measure(path: Path, max_points: int) -> dict[str, float]:
    code = _CHILD.format(
        root=str(Path(__file__).resolve().parents[1]), path=str(path), max_points=max_points
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--max-points", type=int, default=2000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="hwm-bench-", dir=Path.cwd()) as tmp:
        rows = []
        for label, seconds in (("1 minute", 60.0), ("1 hour", 3600.0)):
            path = Path(tmp) / f"{label.replace(' ', '-')}.h5"
            write_file(path, seconds)
            runs = [measure(path, args.max_points) for _ in range(args.repeats)]
            rows.append((label, path.stat().st_size, runs))
    print(
        f"open + whole-file overview (<= {args.max_points} points), 7 x {RATE:.0f} S/s, "
        f"median of {args.repeats} fresh processes:"
    )
    medians = []
    for label, size, runs in rows:
        seconds = statistics.median(r["seconds"] for r in runs)
        py_peak = statistics.median(r["py_peak_mb"] for r in runs)
        rss = statistics.median(r["rss_mb"] for r in runs)
        imports = statistics.median(r["import_s"] for r in runs)
        medians.append((seconds, rss))
        print(
            f"  {label:<9} {size / 1e6:8.1f} MB file  level {runs[0]['level']:.0f} "
            f"({runs[0]['bins']:.0f} bins)  {1000 * seconds:7.2f} ms  "
            f"allocated {py_peak:6.2f} MB  peak RSS {rss:6.1f} MB  (import first: {imports:.2f} s)"
        )
    (minute_s, _), (hour_s, hour_rss) = medians
    # "No slower": the hour may take the minute's time plus measurement noise (20 %, 5 ms).
    checks = [
        (f"1 hour open + draw {1000 * hour_s:.1f} ms <= {TARGET_S:g} s", hour_s <= TARGET_S),
        (f"1 hour peak RSS {hour_rss:.0f} MB <= {TARGET_MB:.0f} MB", hour_rss <= TARGET_MB),
        (
            f"1 hour no slower than 1 minute ({1000 * hour_s:.1f} vs {1000 * minute_s:.1f} ms)",
            hour_s <= 1.2 * minute_s + 0.005,
        ),
    ]
    for text, ok in checks:
        print(f"  target: {text:<60} {'ok' if ok else 'MISSED'}")
    return 0 if all(ok for _, ok in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
