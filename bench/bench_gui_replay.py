"""The replay window over a 1-hour recording: first frame, memory, and stalls while scrubbing.

Run: ``python bench/bench_gui_replay.py [--file REC.h5] [--repeats 3] [--steps 60]``. Without
``--file`` a 1-hour recording at 7 × 10 kS/s with the model traces a simulated run records beside
them (about 2 GB) is written first by the real writer into a temporary folder. Each repeat is a
fresh process running ``hwm gui --replay FILE`` (its parser, checks and ``gui.app.run_replay``;
offscreen, 1600 × 1000; the event loop driven by the bench) and measures:

- the first frame: from the command's start to the whole file's overview on screen, with the
  start's timeline (Qt loaded and the command's checks done, the overview painted by Qt alone,
  pyqtgraph and the replay window loaded and built behind it, the first window from the
  overview levels, then at full resolution), the window's own part of it, and which heavy
  modules (pyqtgraph, the live run, the rig file, the session, the model, ...) were loaded by
  then;
- scrubbing, while a 5 ms heartbeat timer runs on the GUI thread (a gap in its beats is a
  stall: the window did not answer for that long): first ``--steps`` jumps of the window across
  the file, 0.1 s apart, then a drag (the window moved a little every 16 ms for 2 s, as a mouse
  delivers it); the longest stall over both (median over the repeats, and the longest of all),
  the median turn, the GUI thread's own CPU in its longest turn, how many jumps were drawn
  within 0.1 s, and how long after the drag's last move its window was drawn;
- the process's peak RSS.

Targets: first frame <= 1 s and no stall > 100 ms, CPU figures met with the 3x margin
(<= 0.33 s, <= 33 ms here); <= 300 MB resident. Medians over the repeats; exit 1 on a miss.
The report says how much of the file was in the page cache before each repeat
(``bench/page_cache.py``): the hour the bench has just written, or opened in the repeat before,
is read from memory, so its first frame is a warm one; ``--cold`` drops the file before each
repeat (Linux) to time the first frame of a file read from the disk.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_overview import write_file  # noqa: E402  (beside this script)
from page_cache import cache_note, drop, resident_fraction  # noqa: E402  (beside this script)

from gui.replay_opening import LOADED_BEHIND_THE_OVERVIEW, LOADED_ON_PLAY  # noqa: E402

RATE = 10_000.0
NAMES = ("lvdt_x", "lvdt_y", "spring_right", "spring_left", "damper_r1", "damper_l1", "damper_l2")
MARGIN = 3.0
FIRST_FRAME_S = 1.0
STALL_S = 0.1
RSS_MB = 300.0
# What the first frame must not wait for (gui/replay_opening.py says why).
HEAVY = (*LOADED_BEHIND_THE_OVERVIEW, *LOADED_ON_PLAY)

_CHILD = """
import json, sys, time
started = {started!r}  # the parent's clock just before it started this process
stamps = dict(python=time.time())
sys.path.insert(0, {root!r})
# `hwm gui --replay FILE` itself: the command's parser, its checks and gui.app.run_replay, with
# the event loop driven here (gui.app is imported first only to hand the loop to this script;
# the same modules load either way).
import gui.app
from PySide6.QtCore import QTimer
HEAVY = {heavy!r}
out = {{}}

import gui.replay_opening

class Watched(gui.replay_opening.OpeningWindow):
    # What is loaded when the overview is first on screen (the window shown first paints it)
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.picture.painted.connect(
            lambda: state.setdefault("loaded", sorted(m for m in HEAVY if m in sys.modules)))

gui.replay_opening.OpeningWindow = Watched
state = {{}}

def drive(app, make, screenshot, quit_after_s):
    stamps["imports"] = time.time()
    opened_cpu = time.process_time()
    window = make()
    stamps["window"] = time.time()
    window.resize(1600, 1000)
    window.show()
    window.first_window_shown.connect(lambda: stamps.setdefault("first_window", time.time()))
    while not window.drawn:
        app.processEvents()
        time.sleep(0.001)
    app.processEvents()
    stamps["full"] = time.time()
    # the overview's paint, on the perf_counter clock, as a time.time() stamp (read once the
    # window is drawn: a window shown first but never painted leaves it to the replay window)
    stamps["overview"] = window.overview_on_screen_at + (time.time() - time.perf_counter())
    out.update(first_cpu_s=time.process_time() - opened_cpu, heavy=state.get("loaded", []))
    scrub(app, window)
    window.shutdown()
    return 0

def scrub(app, window):
    beats = []
    timer = QTimer()
    timer.setInterval(5)
    timer.timeout.connect(lambda: beats.append((time.perf_counter(), time.thread_time())))

    def turn(seconds):
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            app.processEvents()
            time.sleep(0.002)

    def gaps():
        wall = sorted(b[0] - a[0] for a, b in zip(beats, beats[1:]))
        cpu = max((b[1] - a[1] for a, b in zip(beats, beats[1:])), default=0.0)
        return wall, cpu

    timer.start()
    turn(1.0)  # the event loop alone first: what the machine's load costs it
    timer.stop()
    idle = gaps()[0][-1]
    beats.clear()
    timer.start()
    duration = window.summary.duration_s
    width = 10.0
    answered = 0
    for k in range({steps}):
        start = (duration - width) * k / max(1, {steps} - 1)
        window.region.setRegion((start, start + width))
        turn(0.1)
        if window.drawn and abs(window.window_data.start_s - start) < 1e-6:
            answered += 1
    start = 0.25 * duration
    for k in range(125):
        window.region.setRegion((start + 0.4 * k, start + 0.4 * k + width))
        turn(0.016)
    last = start + 0.4 * 124
    moved = time.perf_counter()
    while time.perf_counter() - moved < 5.0:
        if window.drawn and abs(window.window_data.start_s - last) < 1e-6:
            break
        turn(0.002)
    settle = time.perf_counter() - moved
    timer.stop()
    wall, cpu = gaps()
    out.update(stall_s=wall[-1] if wall else 0, median_turn_s=wall[len(wall) // 2] if wall else 0,
               p99_s=wall[int(0.99 * (len(wall) - 1))] if wall else 0, cpu_s=cpu, idle_s=idle,
               answered=answered, settle_s=settle, duration_s=duration)

gui.app._show = drive
from rig.cli.main import main
code = main(["gui", "--replay", {path!r}])
with open("/proc/self/status") as status:
    rss_kb = next(int(l.split()[1]) for l in status if l.startswith("VmHWM:"))
since = {{name: at - started for name, at in stamps.items()}}
print(json.dumps(dict(out, code=code, rss_mb=rss_kb / 1e3, since=since,
                      first_frame_s=since["overview"], window_overview_s=stamps["overview"]
                      - stamps["imports"], window_first_s=stamps["first_window"]
                      - stamps["imports"], window_full_s=stamps["full"] - stamps["imports"])))
"""


def write_hour(path: Path, seconds: float) -> None:
    write_file(path, seconds, NAMES, model=True)


def measure(path: Path, steps: int) -> dict[str, Any]:
    started = time.time()
    code = _CHILD.format(root=str(ROOT), path=str(path), steps=steps, started=started, heavy=HEAVY)
    done = subprocess.run(
        [sys.executable, "-c", code],
        check=True,
        capture_output=True,
        text=True,
        env={**os.environ, "QT_QPA_PLATFORM": "offscreen"},
    )
    result: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def verdict(name: str, values: list[float], unit: str, target: float, margin: float) -> bool:
    """One line: the median (and range) of ``values`` against the target, which is met with
    ``margin`` (3 for CPU, 1 for memory); True when met. ``unit`` "ms" shows seconds as ms."""
    scale = 1e3 if unit == "ms" else 1.0
    digits = 3 if unit == "s" else 0
    median = statistics.median(values)
    limit = target / margin

    def show(value: float) -> str:
        return f"{value * scale:.{digits}f}"

    spread = f" ({show(min(values))}–{show(max(values))})" if len(values) > 1 else ""
    wanted = f"<= {show(target)} {unit}"
    if margin > 1:
        wanted += f", with the {margin:g}x margin <= {show(limit)} {unit}"
    under = f"x{target / median:.1f} under the target" if median > 0 else "0"
    met = "ok" if median <= limit else "MISSED"
    print(f"  {name}: {show(median)} {unit}{spread}; target {wanted}: {met} ({under})")
    return median <= limit


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", type=Path)
    parser.add_argument("--seconds", type=float, default=3600.0)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--cold",
        action="store_true",
        help="drop the file from the page cache before each repeat (Linux), so that the first "
        "frame reads it from the disk as on its first opening after a reboot",
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="hwm-bench-", dir=Path.cwd()) as tmp:
        path = args.file
        if path is None:
            path = Path(tmp) / "hour.h5"
            print(
                f"writing a {args.seconds:g} s recording at 7 x {RATE:g} S/s with model traces ...",
                flush=True,
            )
            write_hour(path, args.seconds)
        runs, cached = [], []
        for _ in range(args.repeats):
            if args.cold and not drop(path):
                raise SystemExit("--cold: this system cannot drop a file from its cache")
            cached.append(resident_fraction(path))
            runs.append(measure(path, args.steps))
        # Said with the figures: a file just written, or opened by the repeat before, is read
        # from memory; the first frame of a file read from the disk is not measured then.
        note = cache_note(path, written_here=args.file is None, fractions=cached)
    load = os.getloadavg()[0]
    print(
        f"replay window over {runs[0]['duration_s']:.0f} s, median of {args.repeats} fresh "
        f"processes (load average {load:.1f} at the end):"
    )
    print(f"  {note}")
    ok = [
        verdict(
            "first frame, `hwm gui --replay` started -> the whole file's overview on screen",
            [r["first_frame_s"] for r in runs],
            "s",
            FIRST_FRAME_S,
            MARGIN,
        ),
        verdict(
            "  of it the window's own, from the command's checks done -> overview on screen",
            [r["window_overview_s"] for r in runs],
            "s",
            FIRST_FRAME_S,
            MARGIN,
        ),
        verdict(
            "longest stall scrubbing (median of the runs' longest; the range's top is the "
            "longest of all)",
            [r["stall_s"] for r in runs],
            "ms",
            STALL_S,
            MARGIN,
        ),
        verdict("peak RSS", [r["rss_mb"] for r in runs], "MB", RSS_MB, 1.0),
    ]

    def median(key: str) -> float:
        return statistics.median(float(r[key]) for r in runs)

    names = {
        "python": "the interpreter running",
        "imports": "Qt imported, the command's checks done",
        "overview": "the whole file's overview on screen (numpy, h5py, the file read; Qt's paint)",
        "window": "pyqtgraph and the replay window loaded, the window built behind it",
        "first_window": "the first window on every plot (from the overview levels)",
        "full": "the first window at full resolution, model traces too",
    }
    print("  the start, from the command (median ms):")
    for key, text in names.items():
        at = statistics.median(r["since"][key] for r in runs)
        print(f"    {at * 1e3:6.0f}  {text}")
    heavy = sorted({m for r in runs for m in r["heavy"]})
    print(
        f"  the CPU of both threads from the command's checks to the full-resolution window "
        f"{median('first_cpu_s') * 1e3:.0f} ms; loaded at the first frame of "
        f"{', '.join(HEAVY)}: {', '.join(heavy) if heavy else 'none'}"
    )
    print(
        f"  scrubbing: the GUI thread's own CPU in its longest turn {median('cpu_s') * 1e3:.0f} "
        f"ms; the median turn {median('median_turn_s') * 1e3:.1f} ms, 99 % within "
        f"{median('p99_s') * 1e3:.0f} ms (a 5 ms heartbeat); the event loop alone, before the "
        f"window, stalled up to {median('idle_s') * 1e3:.0f} ms (the machine's load); "
        f"{median('answered'):.0f}/{args.steps} jumps drawn within 0.1 s; a drag's last window "
        f"drawn {median('settle_s') * 1e3:.0f} ms after its last move"
    )
    return 0 if all(ok) else 1


if __name__ == "__main__":
    sys.exit(main())
