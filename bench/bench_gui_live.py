"""The live window's frames a second, achieved, with a run going at the card's full rate, and
what the run lost.

Run: ``python bench/bench_gui_live.py [--seconds 10] [--rate R]``. A fresh process opens the
live window offscreen at 1600 × 1000 on the simulated card at 600 rpm, recording, at the
USB-6251's multi-channel aggregate maximum (7 × 142 857 S/s; ``--rate R`` runs a second case at
R S/s), and once the run is going lets the window draw on its own for ``--seconds``: its display
clock (a ``QTimer`` at 60 Hz, ``gui.frame_pacing``), every frame the newest samples of 7 channels
and the model's traces folded into min/max columns, the traces moved to the display clock's
time and painted, the slow refresh (ranges, the revolution plots, the table, the status line)
3 times a second, exactly as on the operator's screen. Nothing in the loop is the bench's.

Reported, first: the frames a second achieved (frames drawn and painted, over the wall-clock
seconds), the frame's time from its update to the end of its paint (median and 99th
percentile, the status line's "frame N ms" measures the same), and the run's samples lost and
gaps. Then, as a projection only: the frames a second the window's thread could afford at its
measured CPU per frame, here and on a machine 3x slower.

Target: >= 30 frames a second achieved at the full rate, 0 samples lost, 0 gaps. Exit 1 on a
miss. Run on a machine with 2 cores shared with other work, the figure is what an operator
would see there.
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
TARGET_FPS = 30.0
MARGIN = 3.0
FULL_RATE = 142_857.0  # 7 channels at the USB-6251's 1 MS/s aggregate limit

_CHILD = """
import json, os, sys, time
from collections import deque
sys.path.insert(0, {root!r})
os.environ["QT_QPA_PLATFORM"] = "offscreen"
from pathlib import Path
import numpy as np
import psutil
import threading
from PySide6.QtCore import QEvent, QEventLoop, QObject, QTimer
from gui.app import QtMessages, application
from gui.live_window import LiveWindow
from rig.session.live_run import LiveRequest


class Paints(QObject):
    count = 0

    def eventFilter(self, watched, event):
        if event.type() == QEvent.Type.Paint:
            Paints.count += 1
        return False


app = application()
messages = QtMessages()
messages.install()
# As `hwm gui` runs its window (gui/app.py): garbage cycles collected on this thread only. Left
# to the collector, the run's pipe reader collected the window's Qt objects on its own thread
# once and the bench hung in Qt's destructors.
from gui.gui_thread_gc import GuiThreadCollector
collector = GuiThreadCollector()
collector.hold()
request = LiveRequest(rpm=600.0, seconds={seconds} + 12.0, record=Path({out!r}),
                      calibration_dir={tmp!r}, rate={rate})
window = LiveWindow(request, start=True)
window.resize(1600, 1000)
window.show()
paints = Paints()
window.graphics.viewport().installEventFilter(paints)
deadline = time.monotonic() + 300  # a loaded machine starts the run process slowly
while window.session is None or window.session.snapshot().samples_acquired < 3 * {rate}:
    app.processEvents()
    time.sleep(0.01)
    if time.monotonic() > deadline:
        raise SystemExit("the run did not start")
session = window.session
window.pacer.frame_seconds = deque(maxlen=1_000_000)  # every frame of the measurement
window.pacer.frame_parts = deque(maxlen=1_000_000)
first = session.snapshot().samples_acquired
me = psutil.Process()
load = lambda: os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
main_id = threading.get_native_id()
link_id = next(t.native_id for t in threading.enumerate() if t.name == "hwm-live-link")


def thread_cpu():
    # CPU seconds of this process's threads: the window's, the run's link, the others (Qt's
    # painting pool among them)
    times = {{t.id: t.user_time + t.system_time for t in me.threads()}}
    main, link = times.pop(main_id, 0.0), times.pop(link_id, 0.0)
    return main, link, sum(times.values())


threads0 = thread_cpu()
painted0, cpu0, wall0 = Paints.count, time.thread_time(), time.perf_counter()
loop = QEventLoop()
QTimer.singleShot(round({seconds} * 1000), loop.quit)
loop.exec()  # the window on its own: its timer, its frames, its paints
wall = time.perf_counter() - wall0
cpu = time.thread_time() - cpu0
threads = [b - a for a, b in zip(threads0, thread_cpu())]
parts = np.array(window.pacer.frame_parts).reshape(-1, 2)
frames = np.array(window.pacer.frame_seconds)
painted = Paints.count - painted0
data_s = (session.snapshot().samples_acquired - first) / {rate}
status_ms = window.pacer.median_ms()
session.wait(120)
result = session.result
window.shutdown()
messages.remove()
collector.release()
print(json.dumps(dict(
    frames=int(frames.size), seconds=wall, achieved=frames.size / wall,
    paints=painted / wall,
    median_ms=float(np.median(frames)) * 1e3 if frames.size else 0.0,
    p99_ms=float(np.percentile(frames, 99)) * 1e3 if frames.size else 0.0,
    slowest_ms=float(frames.max()) * 1e3 if frames.size else 0.0,
    cpu_per_frame_ms=cpu / max(frames.size, 1) * 1e3, thread_cpu=cpu / wall,
    update_ms=float(np.median(parts[:, 0])) * 1e3 if parts.size else 0.0,
    paint_ms=float(np.median(parts[:, 1])) * 1e3 if parts.size else 0.0,
    link_cpu=threads[1] / wall, other_cpu=threads[2] / wall, load=load(),
    status_ms=status_ms or 0.0, skipped=window.pacer.skipped, data_s=data_s,
    lost=result.samples_lost, gaps=len(result.gaps), ok=result.ok, error=result.error)))
"""


def measure(seconds: float, rate: float) -> dict[str, float]:
    with tempfile.TemporaryDirectory(prefix="hwm-bench-gui-") as tmp:
        code = _CHILD.format(
            root=str(ROOT), seconds=seconds, rate=rate, out=str(Path(tmp) / "run.h5"), tmp=tmp
        )
        done = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env={**os.environ, "QT_QPA_PLATFORM": "offscreen"},
        )
    if done.returncode != 0:
        lines = done.stderr.splitlines()
        raise RuntimeError(lines[-1] if lines else f"exit {done.returncode}")
    figures: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return figures


def affordable(thread_cpu_per_frame_s: float, slower: float) -> float:
    """Frames a second the window's thread could afford at its CPU per frame (the frame, the
    slow refresh and everything else the thread did, shared out over the frames), on a
    machine ``slower`` times slower: a projection, not a measurement."""
    return 1.0 / max(slower * thread_cpu_per_frame_s, 1e-9)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=None, help="a second case at R S/s")
    args = parser.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average {load:.1f} on {os.cpu_count()} CPUs")
    ok = True
    rates = [FULL_RATE] + ([args.rate] if args.rate else [])
    for rate in rates:
        label = f"7 x {rate:.0f} S/s" + (" (the card's full rate)" if rate == FULL_RATE else "")
        try:
            r = measure(args.seconds, rate)
        except RuntimeError as error:
            print(f"{label}: the run did not go: {error}: MISSED")
            ok = False
            continue
        lost_ok = r["lost"] == 0 and r["gaps"] == 0 and bool(r["ok"])
        good = lost_ok and r["achieved"] >= TARGET_FPS
        print(
            f"{label}: {r['achieved']:.1f} frames/s ACHIEVED ({r['frames']:.0f} frames in "
            f"{r['seconds']:.1f} s; {r['paints']:.1f} paints/s); frame update + paint "
            f"{r['median_ms']:.1f} ms median, {r['p99_ms']:.1f} ms p99, {r['slowest_ms']:.0f} ms "
            f"slowest (status line's frame {r['status_ms']:.1f} ms); run lost "
            f"{r['lost']:.0f} samples, {r['gaps']:.0f} gaps"
            f"{'' if r['ok'] else ', failed: ' + str(r['error'])} "
            f"({r['data_s']:.1f} s of data)"
        )
        print(
            f"  target >= {TARGET_FPS:.0f} frames/s achieved and 0 lost: "
            f"{'ok' if good else 'MISSED'} (margin {r['achieved'] / TARGET_FPS:.2f}x)"
        )
        print(
            f"  the frame's parts: update {r['update_ms']:.1f} ms median, paint "
            f"{r['paint_ms']:.1f} ms; besides the window's thread, the link to the run used "
            f"{r['link_cpu'] * 100:.0f} % of a core and the process's other threads (Qt's "
            f"painting pool among them) {r['other_cpu'] * 100:.0f} %; load average "
            f"{r['load']:.1f} at the end"
        )
        print(
            f"  projection only: the window's thread used {r['thread_cpu'] * 100:.0f} % of a "
            f"core, {r['cpu_per_frame_ms']:.1f} ms a frame; at that cost it could afford "
            f"{affordable(r['cpu_per_frame_ms'] / 1e3, 1.0):.0f} frames/s here, "
            f"{affordable(r['cpu_per_frame_ms'] / 1e3, MARGIN):.0f} on a machine "
            f"{MARGIN:.0f}x slower"
        )
        ok &= good
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
