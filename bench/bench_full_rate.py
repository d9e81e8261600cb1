"""Full-rate benchmark: the session at the USB-6251's aggregate limit, 7 × 142 857 S/s, paced in
real time on the simulated card, with the recording, the live model, the comparison and the
display rings, for ten minutes; then again while another process keeps one core busy.

Prints, per run: the load average, samples lost, the process's CPU per second of data
(excluding start-up, the simulated card's own work included), resident memory once running,
after the first minute and at its highest after that, the recorder's queue (its high-water mark
and the bytes the writer keeps), how near the card came to an overflow (the most samples left
unread in its buffer, the longest time between two reads), and the per-block latency (block
arrival → snapshot). Targets: 0 samples lost; ≤ 0.6 of one core per second of data (and ≤ 0.2
for the 3× margin a slower machine needs); memory flat (the highest resident memory after the
first minute ≤ +10 MB over the first minute's); 0 lost with a core busy. Each target is printed
with ok or MISSED; the exit code is 1 if any was missed.

Run: python bench/bench_full_rate.py [--minutes 10] [--busy-minutes 1]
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

from daq import SimulatedCard, open_card
from recordings import RecordingMetadata
from rig.config import RigConfig, load_config, simulated_rig
from rig.config.profiles import SpinProfile
from rig.session import RecordingPlan, Session

RATE_HZ = 142_857.0  # 7 channels × 142 857 S/s: the USB-6251's 1.00 MS/s aggregate


def _rss_mb() -> float:
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _load() -> str:
    return "/".join(f"{v:.1f}" for v in os.getloadavg())


def _config() -> RigConfig:
    return load_config().with_rate(RATE_HZ)


def run(seconds: float, out: Path, label: str) -> dict[str, float]:
    config = _config()
    samples = round(seconds * RATE_HZ)
    card, outputs = open_card(
        config.acquisition("sim", samples), "sim", realtime=True, rig=simulated_rig(config)
    )
    # To speed and hold: the run is spent spinning (recording, model, comparison all busy).
    profile = SpinProfile("bench", (0.0, 4.0, seconds + 10.0), (0.0, 600.0, 600.0))
    session = Session(
        config,
        card,
        outputs,
        profile=profile,
        recording=RecordingPlan(out, RecordingMetadata(source=card.description)),
        samples_expected=samples,
    )
    load_before = _load()
    session.start()
    while session.started_at is None and not session.wait(0.01):
        pass  # start-up: the model's compile, the recording created
    cpu0, wall0 = time.process_time(), time.perf_counter()
    rss = [(0.0, _rss_mb())]
    settle_s = min(60.0, 0.2 * seconds)  # the rings, queues and buffers filled
    settled: tuple[int, int] | None = None  # the recorder's (queue high water, bytes) then
    held = 0  # the most the writer kept for data (it gives it back as it closes)
    while not session.wait(1.0):
        rss.append((time.perf_counter() - wall0, _rss_mb()))
        if session.record is not None:
            held = max(held, session.record.held_bytes)
            if settled is None and rss[-1][0] >= settle_s:
                settled = (session.record.queue_high_water, session.record.held_bytes)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    after_close = _rss_mb()
    result = session.result
    assert result is not None
    lost = result.samples_lost + ((samples - result.samples_per_channel) if result.error else 0)
    data_s = result.samples_per_channel / RATE_HZ
    # Memory "at the start": once the first minute has filled the rings, queues and buffers;
    # judged on its highest while running after that (not one reading at the close, which
    # frees the recorder's buffers).
    running = [(t, mb) for t, mb in rss if t >= settle_s] or rss
    first = running[0][1]
    highest = max(mb for _, mb in running)
    block_ms = [1e3 * v for v in session.latencies_s]
    print(f"{label}: {seconds / 60:g} min of 7 × {RATE_HZ:g} S/s in real time, recorded")
    print(f"  load average (1/5/15 min): {load_before} before, {_load()} after")
    print(
        f"  samples per channel: {result.samples_per_channel} of {samples}, lost: {lost}"
        + (f" (run failed: {result.error})" if result.error else "")
    )
    print(f"  CPU per second of data: {cpu / max(data_s, 1e-9):.3f} of one core ({wall:.0f} s)")
    print(
        f"  resident memory: {rss[0][1]:.1f} MB when running, {first:.1f} MB after "
        f"{settle_s:.0f} s, highest after that {highest:.1f} MB, {running[-1][1]:.1f} MB at the "
        f"end of the run, {after_close:.1f} MB once the recording is closed"
    )
    record = session.record
    if record is not None:
        then = (
            f" ({settled[0]} items and {settled[1] / 1e6:.1f} MB after {settle_s:.0f} s)"
            if settled
            else ""
        )
        print(
            f"  recorder: queue high water {record.queue_high_water} items of "
            f"{2 * config.session.recorder_queue_blocks}, writer kept at most "
            f"{held / 1e6:.1f} MB for data{then}"
        )
    if isinstance(card, SimulatedCard):
        print(
            f"  card buffer: at most {card.unread_high_water} of {card.buffer_size} samples a "
            f"channel unread ({card.unread_high_water / RATE_HZ:.2f} of "
            f"{card.buffer_size / RATE_HZ:.1f} s), longest between two reads "
            f"{1e3 * card.longest_read_gap_s:.0f} ms"
        )
    if block_ms:
        print(
            f"  block arrival → snapshot: median {statistics.median(block_ms):.2f} ms, p99 "
            f"{_pct(block_ms, 0.99):.2f} ms, max {max(block_ms):.2f} ms ({len(block_ms)} "
            f"blocks of {config.samples_per_block} samples)"
        )
    return {
        "lost": float(lost),
        "cpu_per_s": cpu / max(data_s, 1e-9),
        "rss_growth_mb": highest - first,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="the main run (default 10)")
    parser.add_argument(
        "--busy-minutes", type=float, default=1.0, help="the run beside a busy core (default 1)"
    )
    args = parser.parse_args()
    missed: list[str] = []

    def verdict(name: str, ok: bool) -> str:
        if not ok:
            missed.append(name)
        return "ok" if ok else "MISSED"

    with tempfile.TemporaryDirectory() as tmp:
        run(2.0, Path(tmp) / "warm.h5", "warm-up")  # the kernel's compile, the file system
    with tempfile.TemporaryDirectory() as tmp:
        main_run = run(60.0 * args.minutes, Path(tmp) / "full.h5", "full rate")
    print(f"  target 0 samples lost: {verdict('lost', main_run['lost'] == 0)}")
    cpu = main_run["cpu_per_s"]
    print(f"  target ≤ 0.6 of one core per second of data: {verdict('CPU', cpu <= 0.6)}")
    print(f"  with a 3× margin, ≤ 0.2: {verdict('CPU with margin', cpu <= 0.2)}")
    growth = main_run["rss_growth_mb"]
    print(f"  target memory flat, ≤ +10 MB: {growth:+.1f} MB, {verdict('memory', growth <= 10)}")

    if args.busy_minutes > 0:
        busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            with tempfile.TemporaryDirectory() as tmp:
                seconds = 60.0 * args.busy_minutes
                busy_run = run(seconds, Path(tmp) / "busy.h5", "beside a busy core")
        finally:
            busy.terminate()
            busy.wait(10)
        print(f"  target 0 samples lost: {verdict('lost with a busy core', busy_run['lost'] == 0)}")
    if missed:
        print(f"MISSED: {', '.join(missed)}")
        sys.exit(1)


if __name__ == "__main__":
    main()
