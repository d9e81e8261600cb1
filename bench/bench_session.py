"""Session benchmark: the whole pipeline at 7 channels × 10 kS/s in real time.

Measures, on the simulated USB-6251 paced by the wall clock, with the recorder writing HDF5:
- latency from a block's arrival to the snapshot holding its figures, and from the arrival of a
  revolution's first sample to that revolution's comparison figure (target ≤ 200 ms);
- interlock trip latency: from the moment the sample that crossed the critical threshold was
  acquired to safe_state (target ≤ one block, 100 ms);
- CPU: process CPU time / wall time over the steady run, from 1 s of samples to 0.5 s before
  the end (target ≤ 25 % of one core, and with a 3× margin ≤ 8.3 %; the whole run's, its start
  and end included, is printed beside it). The simulated card
  computes its virtual rig (model, noise, ADC) in the same process; its own cost is measured
  separately and reported, so the session's share can be told apart.

Run: python bench/bench_session.py [--seconds 6]; each target is printed with ok or MISSED, and
the exit code is 1 if any was missed.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from daq import ManualClock, open_card
from recordings import RecordingMetadata
from rig.config import RigConfig, as_dict, load_config, parse_config, simulated_rig, to_toml
from rig.config.profiles import SpinProfile
from rig.session import RecordingPlan, Session


def _config(critical_x_mm: float | None) -> RigConfig:
    data: dict[str, Any] = copy.deepcopy(as_dict(load_config()))
    if critical_x_mm is not None:
        data["alarms"] = [
            {
                "name": "tub x",
                "quantity": "lvdt_x",
                "warning": critical_x_mm * 0.8,
                "critical": critical_x_mm,
                "hysteresis": 0.1,
            }
        ]
    return parse_config(to_toml(data))


def _profile(seconds: float) -> SpinProfile:
    # Straight to speed and hold: the measurement window is spent spinning.
    return SpinProfile("bench", (0.0, 3.0, seconds + 10.0), (0.0, 600.0, 600.0))


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def run_realtime(
    seconds: float, critical_x_mm: float | None, out: Path
) -> tuple[Session, float, float, float]:
    """The session, its process CPU and wall time over the whole run, and the CPU share of one
    core over the steady run."""
    config = _config(critical_x_mm)
    samples = round(seconds * config.sample_rate_hz)
    card, outputs = open_card(
        config.acquisition("sim", samples),
        "sim",
        realtime=True,
        rig=simulated_rig(config),
    )
    session = Session(
        config,
        card,
        outputs,
        profile=_profile(seconds),
        recording=RecordingPlan(out, RecordingMetadata(source=card.description)),
        samples_expected=samples,
    )
    cpu0, wall0 = time.process_time(), time.perf_counter()
    session.start()
    # The steady run: from 1 s of samples to 0.5 s before the end (the session's start, with
    # the recording's file and the model set up, and its end, with the file closed, left out).
    # The bench's own thread sleeps until shortly before each mark and only then watches the
    # snapshot closely: polling it every few milliseconds for the whole run would add its own
    # wake-ups (~1 % of a core) to the session's CPU.
    marks: list[tuple[float, float]] = []
    for mark_s in (1.0, seconds - 0.5):
        wanted = round(mark_s * config.sample_rate_hz)
        session.wait(max(0.0, wall0 + mark_s - 0.1 - time.perf_counter()))
        while session.snapshot().samples_acquired < wanted and not session.wait(0.005):
            pass
        marks.append((time.process_time(), time.perf_counter()))
    if not session.wait(seconds + 30.0):
        session.stop("the benchmark's run did not end")
        raise SystemExit("the session did not end within its run length + 30 s")
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    result = session.result
    assert result is not None and result.ok, result
    (c1, w1), (c2, w2) = marks
    return session, cpu, wall, (c2 - c1) / max(w2 - w1, 1e-9)


def card_only_cpu(seconds: float) -> float:
    """CPU seconds the simulated card needs to produce ``seconds`` of 7 × 10 kS/s by itself."""
    config = load_config()
    samples = round(seconds * config.sample_rate_hz)
    card, outputs = open_card(
        config.acquisition("sim", samples), "sim", clock=ManualClock(), realtime=False
    )
    outputs.set_drive_enable(True)
    outputs.set_speed_setpoint_rpm(600.0)
    card.start()
    cpu0 = time.process_time()
    while card.read_block() is not None:
        pass
    cpu = time.process_time() - cpu0
    card.stop()
    return cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=6.0)
    args = parser.parse_args()
    # Compile the model kernel once (numba cache) so the run measures steady work only.
    with tempfile.TemporaryDirectory() as tmp:
        run_realtime(0.5, None, Path(tmp) / "warm.h5")

    with tempfile.TemporaryDirectory() as tmp:
        session, cpu, wall, steady = run_realtime(args.seconds, None, Path(tmp) / "bench.h5")
    block_ms = [1e3 * v for v in session.latencies_s]
    # A revolution's figure cannot come before the revolution ends: at low speed (the spin-up)
    # that alone takes longer than 200 ms, so the target is read at the test speed.
    revs = session.comparison.revolutions
    figure_ms = [
        1e3 * v
        for v, rev in zip(session.figure_latencies_s, revs, strict=True)
        if rev.speed_rpm >= 550.0
    ]
    all_figure_ms = [1e3 * v for v in session.figure_latencies_s]
    card_cpu = card_only_cpu(args.seconds)
    block_s = session.config.samples_per_block / session.rate
    print(
        f"session at 7 × 10 kS/s, {args.seconds:g} s in real time, {block_s:g} s blocks, "
        "recording to HDF5"
    )
    missed: list[str] = []

    def verdict(name: str, ok: bool) -> str:
        if not ok:
            missed.append(name)
        return "ok" if ok else "MISSED"

    print(
        f"  block arrival → snapshot: median {statistics.median(block_ms):.2f} ms, "
        f"p99 {_pct(block_ms, 0.99):.2f} ms, max {max(block_ms):.2f} ms ({len(block_ms)} blocks)"
    )
    print(
        f"  sample arrival → its revolution's figure: median {statistics.median(figure_ms):.1f}"
        f" ms, p99 {_pct(figure_ms, 0.99):.1f} ms, max {max(figure_ms):.1f} ms "
        f"({len(figure_ms)} revolutions at 600 rpm; target ≤ 200 ms: "
        f"{verdict('figure latency', max(figure_ms) <= 200.0)}); over the whole run with the "
        f"spin-up: max {max(all_figure_ms):.1f} ms"
    )
    print(
        f"  CPU over the steady run (from 1 s to 0.5 s before the end): {100 * steady:.1f} % of "
        f"one core for the whole process (simulated card alone: "
        f"{100 * card_cpu / args.seconds:.1f} %); target ≤ 25 %: "
        f"{verdict('CPU', steady <= 0.25)}; with a 3× margin, ≤ 8.3 %: "
        f"{verdict('CPU with margin', steady <= 0.25 / 3)}"
    )
    print(
        f"  CPU over the whole run, its start and end included: {100 * cpu / wall:.1f} % of one "
        "core"
    )

    trips = []
    for threshold in (2.0, 3.0, 4.0):
        with tempfile.TemporaryDirectory() as tmp:
            s, _, _, _ = run_realtime(4.0, threshold, Path(tmp) / "trip.h5")
        assert s.trip_time is not None and s.started_at is not None
        assert s.interlock.sample_index is not None
        acquired = s.started_at + (s.interlock.sample_index + 1) / s.rate
        trips.append(1e3 * (s.trip_time - acquired))
    print(
        f"  interlock trip after the crossing sample was acquired: median "
        f"{statistics.median(trips):.1f} ms, max {max(trips):.1f} ms over {len(trips)} trips "
        f"(target ≤ 100 ms, one block: {verdict('trip latency', max(trips) <= 100.0)})"
    )
    if missed:
        print(f"MISSED: {', '.join(missed)}")
        sys.exit(1)


if __name__ == "__main__":
    main()
