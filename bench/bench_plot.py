"""`hwm plot` of a 10-minute recording: wall and CPU time to the last figure, and where it goes.

Run: ``python bench/bench_plot.py [--file REC.h5] [--seconds 600] [--repeats 3]
[--path recording|replay|both]``. Without ``--file`` a recording of ``--seconds`` at
7 × 10 kS/s is made first on the simulated card (``hwm acquire --fast --rpm 800``, about a
minute). Each measurement is a fresh process running the command itself
(``rig.cli.main.main(["plot", FILE, "--out", DIR])``); its wall time is taken from outside and its
CPU time (user + system, the interpreter's start included) from the operating system's account of
the child. Inside it, the CPU time of the imports, of getting the run
(``rig.replay.stored_run.run_for_figures``) and of drawing the figures
(``rig.figures.run_figures.write_figures``).

``--path recording`` (what `hwm plot` does with a recording that stores its result),
``replay`` (the same figures through the session, as for a TDMS or an older file), or
``both`` (the default: both, alternately, so that the two are compared in the same minutes).
Target: 10 s for a 10-minute recording, met with the 3x margin a slower machine needs (<= 3.3 s
here), in wall time and in CPU time, judged on the recording path.
The report says how much of the file was in the page cache before each measurement
(``bench/page_cache.py``): a recording the bench has just made, or read in the repeat before,
is read from memory; ``--cold`` drops it before each measurement (Linux) to time reads from the
disk.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from page_cache import cache_note, drop, resident_fraction  # beside this script

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 10.0
MARGIN = 3.0

_CHILD = """
import json, sys, time
t0 = time.process_time()
sys.path.insert(0, {root!r})
from rig.cli.main import main
import matplotlib
matplotlib.use("Agg")
import matplotlib.figure, matplotlib.backends.backend_agg  # what `hwm plot` imports to draw
import rig.figures.run_figures, rig.replay.stored_run
from rig.replay.capture import replay_run
t1 = time.process_time()
times = {{}}
got = {{}}

def timed(name, function):
    def call(*args, **kwargs):
        start = time.process_time()
        out = function(*args, **kwargs)
        times[name] = time.process_time() - start
        got[name] = out
        return out
    return call

if {path!r} == "replay":
    def run_for_figures(path, before_replay=None, **kwargs):
        before_replay()
        return replay_run(path, replayed_because="bench", **kwargs)
    rig.replay.stored_run.run_for_figures = timed("run_s", run_for_figures)
else:
    rig.replay.stored_run.run_for_figures = timed("run_s", rig.replay.stored_run.run_for_figures)
rig.figures.run_figures.write_figures = timed("figures_s", rig.figures.run_figures.write_figures)
code = main(["plot", {file!r}, "--out", {out!r}])
run = got["run_s"]
with open("/proc/self/status") as status:
    rss_kb = next(int(l.split()[1]) for l in status if l.startswith("VmHWM:"))
print(json.dumps(dict(code=code, import_s=t1 - t0, run_s=times["run_s"], rss_mb=rss_kb / 1e3,
                      figures_s=times["figures_s"], figures=len(got["figures_s"][0]),
                      origin=run.origin, holds=len(run.holds), duration_s=run.duration_s)))
"""


def make_recording(path: Path, seconds: float) -> None:
    command = [sys.executable, "-m", "rig.cli.main", "acquire", "--device", "sim", "--fast"]
    command += ["--rpm", "800", "--seconds", f"{seconds:g}", "--out", str(path), "--json"]
    subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)


def _children_cpu_s() -> float:
    """User + system CPU of every child reaped so far (the operating system's account)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def measure(file: Path, out: Path, path: str) -> dict[str, float | str]:
    code = _CHILD.format(root=str(ROOT), file=str(file), out=str(out), path=path)
    cpu_before = _children_cpu_s()
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"hwm plot failed (exit {done.returncode}):\n{done.stderr}")
    result: dict[str, float | str] = json.loads(done.stdout.strip().splitlines()[-1])
    result["wall_s"] = wall
    result["cpu_s"] = _children_cpu_s() - cpu_before
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--file", type=Path, help="an existing recording (default: make one)")
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--path", choices=("recording", "replay", "both"), default="both")
    parser.add_argument(
        "--cold",
        action="store_true",
        help="drop the file from the page cache before each measurement (Linux), so that it "
        "is read from the disk as on its first reading after a reboot",
    )
    args = parser.parse_args()
    paths = ["recording", "replay"] if args.path == "both" else [args.path]
    with tempfile.TemporaryDirectory() as tmp:
        file = args.file
        if file is None:
            file = Path(tmp) / "ten-minutes.h5"
            print(f"making a {args.seconds:g} s recording on the simulated card ...", flush=True)
            make_recording(file, args.seconds)
        runs: dict[str, list[dict[str, float | str]]] = {p: [] for p in paths}
        cached: list[float | None] = []
        for _ in range(args.repeats):
            for path in paths:  # alternately: both see the same load
                if args.cold and not drop(file):
                    raise SystemExit("--cold: this system cannot drop a file from its cache")
                cached.append(resident_fraction(file))
                runs[path].append(measure(file, Path(tmp), path))
        # Said with the figures: a file just written, or read by the repeat before, is read from
        # memory, and its times say nothing of a file read from the disk.
        note = cache_note(file, written_here=args.file is None, fractions=cached)
    with open("/proc/loadavg") as load:
        load_average = " ".join(load.read().split()[:3])
    ok = True
    for path in paths:
        rows = runs[path]

        def median(key: str, rows: list[dict[str, float | str]] = rows) -> float:
            return statistics.median(float(r[key]) for r in rows)

        first = rows[0]
        duration = float(first["duration_s"])
        print(
            f"hwm plot of {duration:.0f} s, drawn from the {first['origin']} "
            f"({first['holds']} steady holds, {first['figures']} figures), median of "
            f"{len(rows)}: {median('wall_s'):.2f} s wall, {median('cpu_s'):.2f} s CPU "
            f"(user + system); inside, CPU: imports {median('import_s'):.2f} s, the run "
            f"{median('run_s'):.2f} s, the figures {median('figures_s'):.2f} s; peak "
            f"RSS {max(float(r['rss_mb']) for r in rows):.0f} MB; load average {load_average}"
        )
        print(f"  {note}")
        if path != "recording" and "recording" in paths:
            continue  # the fallback's figure is for comparison; the target is the main path's
        scaled = TARGET_S * duration / 600.0
        limit = scaled / MARGIN
        for what in ("wall", "cpu"):
            met = median(f"{what}_s") <= limit
            ok = ok and met
            print(
                f"target: {what} <= {scaled:.1f} s for this length, {limit:.2f} s with the "
                f"{MARGIN:g}x margin: {median(f'{what}_s'):.2f} s {'ok' if met else 'MISSED'}"
            )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
