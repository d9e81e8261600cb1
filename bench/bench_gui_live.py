"""The live window's redraw rate with a run going, on one core, and what the run lost.

Run: ``python bench/bench_gui_live.py [--seconds 10] [--rate 10000] [--full-rate]``. A fresh
process, pinned to one CPU (the window and the run's process, session and recorder, share it),
opens the live window offscreen at 1600 × 1000 on the simulated card at 600 rpm, recording,
and once the run is going draws a frame after every new block for ``--seconds``: every frame
takes the new samples of 7 channels plus the model's traces, folds them into min/max columns,
hands every plot its new columns and paints the plots once, as the window's timer does.
Reported: the frame's CPU on the window's thread, from the update to the end of the paint it
asks for (median, slowest, and the mean with the slow refresh of ranges, table and revolution
plots every 1/3 s; beside it the status line's own median frame time), the CPU everything else
spent per second of data (the run's own process: the session, the recorder and the simulated
card's physics, which the rig's card does in hardware; the window's other threads), the redraws
a second that leaves on one core, the median frame's wall-clock rate (it also counts the time
the run had the core: load from other processes lowers it), and the run's samples lost and
gaps. ``--full-rate`` runs the card at the USB-6251's
multi-channel aggregate maximum (1 MS/s over 7 channels) as well, unpinned (on one core the
simulated card's physics alone cannot keep up): the window may draw less often, acquisition
must lose nothing.

Target: >= 30 redraws a second on one core beside the run at 10 kS/s on a machine 3x slower
than this one, i.e. (1 - 3 x run CPU per second) / (3 x mean frame CPU) >= 30 (a frame's CPU
about 7 ms or less with the run at 0.12 of the core, 11 ms with a run that cost nothing), and 0
samples lost; at the full rate 0 lost and
the window still drawing (>= 1 redraw a second).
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
sys.path.insert(0, {root!r})
os.environ["QT_QPA_PLATFORM"] = "offscreen"
if {pin} and hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {{sorted(os.sched_getaffinity(0))[0]}})
from pathlib import Path
import numpy as np
from PySide6.QtCore import QEvent, QObject
from gui.app import application
from gui.live_window import LiveWindow
from rig.session.live_run import LiveRequest


class Paints(QObject):
    count = 0

    def eventFilter(self, watched, event):
        if event.type() == QEvent.Type.Paint:
            Paints.count += 1
        return False


app = application()
# As `hwm gui` runs its window (gui/app.py): garbage cycles collected on this thread only. Left
# to the collector, the run's pipe reader collected the window's Qt objects on its own thread
# once and the bench hung in Qt's destructors.
from gui.gui_thread_gc import GuiThreadCollector
collector = GuiThreadCollector()
collector.hold()
request = LiveRequest(rpm=600.0, seconds={seconds} + 8.0, record=Path({out!r}),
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


def tree_cpu():
    # CPU seconds of this process and every process below it (the run's own process)
    tick = os.sysconf("SC_CLK_TCK")
    stats = {{}}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{{entry}}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            stats[int(entry)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / tick)
    total, wanted = 0.0, {{os.getpid()}}
    grew = True
    while grew:
        grew = False
        for pid, (parent, _) in stats.items():
            if parent in wanted and pid not in wanted:
                wanted.add(pid)
                grew = True
    return sum(stats[pid][1] for pid in wanted if pid in stats)


walls, cpus = [], []
first = session.snapshot().samples_acquired
tree0, thread0 = tree_cpu(), time.thread_time()
end = time.monotonic() + {seconds}
while time.monotonic() < end:
    # A frame as the window draws one: after a block came in (a frame with nothing new draws
    # nothing, and would wait here for a paint that never comes). The wait is not measured.
    acquired = session.snapshot().samples_acquired
    while session.snapshot().samples_acquired == acquired and time.monotonic() < end:
        app.processEvents()
        time.sleep(0.0005)
    began, cpu = time.perf_counter(), time.thread_time()
    drawn = len(window.frame_seconds), window.frames_drawn
    window.redraw()
    if window.frames_drawn == drawn[1]:
        continue  # not due yet: the window skips this tick (gui.frame_pacing)
    painted = Paints.count
    limit = time.monotonic() + 1.0
    while Paints.count == painted and time.monotonic() < limit:
        app.processEvents()  # the scene's update, then the view's one paint
    cpus.append(time.thread_time() - cpu)
    walls.append(time.perf_counter() - began)
others = (tree_cpu() - tree0) - (time.thread_time() - thread0)
data_s = (session.snapshot().samples_acquired - first) / {rate}
session.wait(120)
result = session.result
status_ms = window.pacer.median_ms()
window.shutdown()
collector.release()
walls, cpus = np.array(walls), np.array(cpus)
print(json.dumps(dict(frames=len(walls), fps=1.0 / float(np.median(walls)),
                      achieved=len(walls) / {seconds}, slowest_ms=float(walls.max()) * 1e3,
                      cpu_median_ms=float(np.median(cpus)) * 1e3,
                      cpu_mean_ms=float(cpus.mean()) * 1e3,
                      cpu_slowest_ms=float(cpus.max()) * 1e3,
                      status_ms=status_ms or 0.0,
                      run_cpu=others / max(data_s, 1e-9), data_s=data_s,
                      lost=result.samples_lost, gaps=len(result.gaps), ok=result.ok,
                      error=result.error)))
"""


def measure(seconds: float, rate: float, pin: bool = True) -> dict[str, float]:
    with tempfile.TemporaryDirectory(prefix="hwm-bench-gui-") as tmp:
        code = _CHILD.format(
            root=str(ROOT),
            seconds=seconds,
            rate=rate,
            out=str(Path(tmp) / "run.h5"),
            tmp=tmp,
            pin=pin,
        )
        done = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env={**os.environ, "QT_QPA_PLATFORM": "offscreen"},
        )
    if done.returncode != 0:
        lines = [line for line in done.stderr.splitlines() if "propagateSizeHints" not in line]
        raise RuntimeError(lines[-1] if lines else f"exit {done.returncode}")
    figures: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return figures


def affordable(run_cpu: float, frame_cpu_s: float, slower: float) -> float:
    """Redraws a second one core affords beside a run costing ``run_cpu`` of it per second of
    data, on a machine ``slower`` times slower."""
    return max(0.0, 1.0 - slower * run_cpu) / (slower * frame_cpu_s)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=10_000.0)
    parser.add_argument("--full-rate", action="store_true")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    ok = True
    cases = [(f"7 x {args.rate:.0f} S/s, one core", args.rate, False)]
    if args.full_rate:
        # Not pinned: on one core the simulated card's physics alone (which the rig's card does
        # in hardware) cannot keep up with 1 MS/s, window or not.
        label = f"7 x {FULL_RATE:.0f} S/s (the card's full rate), every core"
        cases.append((label, FULL_RATE, True))
    for label, rate, full in cases:
        try:
            r = measure(args.seconds, rate, pin=not full)
        except RuntimeError as error:
            print(f"{label}: the run did not go: {error}: MISSED")
            ok = False
            continue
        lost_ok = r["lost"] == 0 and r["gaps"] == 0 and bool(r["ok"])
        here = affordable(r["run_cpu"], r["cpu_mean_ms"] / 1e3, 1.0)
        slower = affordable(r["run_cpu"], r["cpu_mean_ms"] / 1e3, MARGIN)
        print(
            f"{label}: frame CPU (update and paint) {r['cpu_median_ms']:.1f} ms "
            f"median, {r['cpu_mean_ms']:.1f} ms mean, {r['cpu_slowest_ms']:.0f} ms slowest "
            f"({r['frames']:.0f} frames; the status line's frame {r['status_ms']:.1f} ms); "
            f"everything else "
            f"{r['run_cpu']:.2f} of the core per second of data ({r['data_s']:.1f} s of data); "
            f"wall clock {r['fps']:.0f} redraws/s median frame ({r['achieved']:.0f}/s achieved, "
            f"slowest {r['slowest_ms']:.0f} ms); run lost {r['lost']:.0f} samples, "
            f"{r['gaps']:.0f} gaps{'' if r['ok'] else ', failed: ' + str(r['error'])}"
        )
        if full:
            good = lost_ok and r["achieved"] >= 1.0
            print(
                f"  target 0 lost and the window drawing (>= 1 redraw/s): "
                f"{r['achieved']:.0f}/s, {r['lost']:.0f} lost: {'ok' if good else 'MISSED'}"
            )
        else:
            good = lost_ok and slower >= TARGET_FPS
            print(
                f"  one core affords {here:.0f} redraws/s here, {slower:.0f} on a machine "
                f"{MARGIN:.0f}x slower: target >= {TARGET_FPS:.0f} there "
                f"(margin {slower / TARGET_FPS:.1f}x) and 0 lost: {'ok' if good else 'MISSED'}"
            )
        ok &= good
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
