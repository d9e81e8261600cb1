"""The live window's redraw rate with a run going, on one core, and what the run lost.

Run: ``python bench/bench_gui_live.py [--seconds 10] [--rate 10000] [--full-rate]``. A fresh
process, pinned to one CPU (the window and the run's process, session and recorder, share it),
opens the live window offscreen at 1600 × 1000 on the simulated card at 600 rpm, recording,
and once the run is going redraws as fast as it can for ``--seconds``: every redraw takes the
new samples of 7 channels plus the model's traces, folds them into min/max columns, hands
every curve its data and paints the plots (synchronously). Reported: redraws per second (the
median frame), the slowest frame, and the run's samples lost and gaps. ``--full-rate`` runs the
card at the USB-6251's multi-channel aggregate maximum (1 MS/s over 7 channels) instead: the
window may draw less often, acquisition must lose nothing.
Targets: >= 30 redraws a second at 10 kS/s with the 3x margin a slower machine needs (>= 90
here), 0 samples lost in both.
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
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {{sorted(os.sched_getaffinity(0))[0]}})
from pathlib import Path
import numpy as np
from gui.app import application
from gui.live_window import LiveWindow
from rig.live_run import LiveRequest
app = application()
request = LiveRequest(rpm=600.0, seconds={seconds} + 8.0, record=Path({out!r}),
                      calibration_dir={tmp!r}, rate={rate})
window = LiveWindow(request, start=True)
window.resize(1600, 1000)
window.show()
deadline = time.monotonic() + 60
while window.session is None or window.session.snapshot().samples_acquired < 3 * {rate}:
    app.processEvents()
    time.sleep(0.01)
    if time.monotonic() > deadline:
        raise SystemExit("the run did not start")
session = window.session
frames = []
end = time.monotonic() + {seconds}
while time.monotonic() < end:
    began = time.perf_counter()
    window._last_drawn_samples = -1  # draw even when no block arrived since the last frame
    window.redraw()
    window.graphics.viewport().repaint()
    app.processEvents()
    frames.append(time.perf_counter() - began)
session.wait(120)
result = session.result
window.shutdown()
frames = np.array(frames)
print(json.dumps(dict(frames=len(frames), fps=1.0 / float(np.median(frames)),
                      achieved=len(frames) / {seconds}, slowest_ms=float(frames.max()) * 1e3,
                      lost=result.samples_lost, gaps=len(result.gaps), ok=result.ok,
                      error=result.error)))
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
        lines = [line for line in done.stderr.splitlines() if "propagateSizeHints" not in line]
        raise RuntimeError(lines[-1] if lines else f"exit {done.returncode}")
    figures: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=10_000.0)
    parser.add_argument("--full-rate", action="store_true")
    args = parser.parse_args()
    ok = True
    cases = [(f"7 x {args.rate:.0f} S/s", args.rate, TARGET_FPS * MARGIN)]
    if args.full_rate:
        cases.append((f"7 x {FULL_RATE:.0f} S/s (the card's full rate)", FULL_RATE, 1.0))
    for label, rate, needed in cases:
        try:
            r = measure(args.seconds, rate)
        except RuntimeError as error:
            print(f"{label}: the run did not go: {error}: MISSED")
            ok = False
            continue
        good = r["fps"] >= needed and r["lost"] == 0 and r["gaps"] == 0 and bool(r["ok"])
        ok &= good
        print(
            f"{label}, one core: {r['fps']:.0f} redraws/s (median frame; {r['achieved']:.0f}/s "
            f"achieved, slowest {r['slowest_ms']:.0f} ms); run lost {r['lost']:.0f} samples, "
            f"{r['gaps']:.0f} gaps{'' if r['ok'] else ', failed: ' + str(r['error'])}: "
            f"target >= {needed:.0f} redraws/s and 0 lost: {'ok' if good else 'MISSED'}"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
