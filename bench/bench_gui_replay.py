"""The replay window over a 1-hour recording: first frame, memory, and stalls while scrubbing.

Run: ``python bench/bench_gui_replay.py [--file REC.h5] [--steps 60]``. Without ``--file`` a
1-hour recording at 7 × 10 kS/s (about 1 GB) is written first by the real writer into a
temporary folder. A fresh process opens it in the replay window (offscreen, 1600 × 1000) and
measures: the time from opening to the first frame (the whole-file overview on the timeline
and the first window drawn), the process's peak RSS, and, while the window is dragged across
the file in ``--steps`` steps (each step a new window to read), the longest time the GUI
thread's event loop did not turn (a 5 ms heartbeat timer: a gap in its beats is a stall).
Targets: first frame <= 1 s and no stall > 100 ms, met with the 3x margin (<= 0.33 s, <= 33 ms
here); <= 300 MB resident.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_overview import write_file  # noqa: E402  (beside this script)

RATE = 10_000.0
NAMES = ("lvdt_x", "lvdt_y", "spring_right", "spring_left", "damper_r1", "damper_l1", "damper_l2")
MARGIN = 3.0
FIRST_FRAME_S = 1.0
STALL_S = 0.1
RSS_MB = 300.0

_CHILD = """
import json, sys, time
sys.path.insert(0, {root!r})
t0 = time.perf_counter()
from PySide6.QtCore import QTimer
from gui.app import application
from gui.replay_window import ReplayWindow
app = application()
t_open = time.perf_counter()
window = ReplayWindow({path!r})
window.resize(1600, 1000)
window.show()
while window.window_data is None:
    app.processEvents()
    time.sleep(0.001)
app.processEvents()
first = time.perf_counter() - t_open
beats = []
timer = QTimer()
timer.setInterval(5)
timer.timeout.connect(lambda: beats.append(time.perf_counter()))
timer.start()
duration = window.summary.duration_s
width = 10.0
answered = 0
for k in range({steps}):
    start = (duration - width) * k / max(1, {steps} - 1)
    window.region.setRegion((start, start + width))
    wanted = window.reader.requests
    end = time.perf_counter() + 0.1
    while time.perf_counter() < end:
        app.processEvents()
        time.sleep(0.002)
    if window.window_data is not None and window.window_data.request >= wanted - 1:
        answered += 1
gaps = [b - a for a, b in zip(beats, beats[1:])]
with open("/proc/self/status") as status:
    rss_kb = next(int(l.split()[1]) for l in status if l.startswith("VmHWM:"))
window.shutdown()
print(json.dumps(dict(first_frame_s=first, import_s=t_open - t0, stall_s=max(gaps) if gaps else 0,
                      beats=len(beats), answered=answered, rss_mb=rss_kb / 1e3,
                      duration_s=duration)))
"""


def write_hour(path: Path, seconds: float) -> None:
    write_file(path, seconds, NAMES)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", type=Path)
    parser.add_argument("--seconds", type=float, default=3600.0)
    parser.add_argument("--steps", type=int, default=60)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="hwm-bench-", dir=Path.cwd()) as tmp:
        path = args.file
        if path is None:
            path = Path(tmp) / "hour.h5"
            print(f"writing a {args.seconds:g} s recording at 7 x {RATE:g} S/s ...", flush=True)
            write_hour(path, args.seconds)
        code = _CHILD.format(root=str(ROOT), path=str(path), steps=args.steps)
        done = subprocess.run(
            [sys.executable, "-c", code],
            check=True,
            capture_output=True,
            text=True,
            env={**os.environ, "QT_QPA_PLATFORM": "offscreen"},
        )
    r = json.loads(done.stdout.strip().splitlines()[-1])
    first_ok = r["first_frame_s"] <= FIRST_FRAME_S / MARGIN
    stall_ok = r["stall_s"] <= STALL_S / MARGIN
    rss_ok = r["rss_mb"] <= RSS_MB
    print(
        f"replay window over {r['duration_s']:.0f} s: first frame {r['first_frame_s']:.3f} s "
        f"(target <= {FIRST_FRAME_S / MARGIN:.2f} s with the margin: "
        f"{'ok' if first_ok else 'MISSED'}; Qt and the window imported first in "
        f"{r['import_s']:.2f} s)"
    )
    print(
        f"scrubbing {args.steps} windows: longest event-loop stall {r['stall_s'] * 1e3:.0f} ms "
        f"(target <= {STALL_S / MARGIN * 1e3:.0f} ms: {'ok' if stall_ok else 'MISSED'}), "
        f"{r['answered']}/{args.steps} windows drawn within 0.1 s"
    )
    print(
        f"peak RSS {r['rss_mb']:.0f} MB (target <= {RSS_MB:.0f} MB: {'ok' if rss_ok else 'MISSED'})"
    )
    return 0 if first_ok and stall_ok and rss_ok else 1


if __name__ == "__main__":
    sys.exit(main())
