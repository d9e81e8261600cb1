"""Benchmark: the simulated USB-6251 at the aggregate limit, paced in real time.

7 differential channels at 142 857 S/s (7 × 142 857 ≈ 1.00 MS/s, the card's aggregate limit) plus
the tach row, read with the SystemClock as a live demo would. Reports, per repeat and as medians,
the CPU the card takes (process_time / wall time: the consumer here only checks indices), the
time to produce one block, how late a block came after its last sample was due (real-time
keeping), and whether every block was contiguous with the last (no gap, no repeat; an overflow
would raise). Target: ≤ 50 % of one core, every block contiguous; exits 1 when missed.

    python bench/bench_simulated_card.py [--seconds 4] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

from daq import (
    AcquisitionConfig,
    AnalogInputChannel,
    AnalogOutput,
    DigitalOutput,
    SimulatedCard,
    SpeedInput,
    SystemClock,
)

RATE_HZ = 142_857.0
NAMES = ("lvdt_x", "lvdt_y", "spring_right", "spring_left", "damper_0", "damper_1", "damper_2")


def config() -> AcquisitionConfig:
    return AcquisitionConfig(
        channels=tuple(
            AnalogInputChannel(name, f"ai{i}", "differential", 5.0) for i, name in enumerate(NAMES)
        ),
        sample_rate_hz=RATE_HZ,
        speed_input=SpeedInput(kind="tach"),
        speed_setpoint=AnalogOutput("ao0", 0.01),
        drive_enable=DigitalOutput("port0/line0"),
    )


def run_once(seconds: float, seed: int) -> dict[str, float]:
    card = SimulatedCard(config(), clock=SystemClock(), realtime=True, seed=seed)
    card.outputs.set_speed_setpoint_rpm(800.0)
    card.outputs.set_drive_enable(True)
    expected = 0
    contiguous = True
    n_blocks = 0
    lateness_s: list[float] = []
    card.start()
    # The card's own start time, on the same monotonic clock, so lateness is exact.
    t0 = card.clock.now()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - wall0 < seconds:
        block = card.read_block(timeout_s=1.0)
        assert block is not None
        lateness_s.append(card.clock.now() - t0 - block.end_index / block.sample_rate_hz)
        contiguous &= block.first_index == expected
        expected = block.end_index
        n_blocks += 1
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    card.stop()
    return {
        "cpu_fraction": cpu / wall,
        "block_cpu_ms": 1e3 * cpu / n_blocks,
        "blocks": float(n_blocks),
        "samples_per_s": expected / (card.clock.now() - t0),
        "median_late_ms": 1e3 * statistics.median(lateness_s),
        "max_late_ms": 1e3 * max(lateness_s),
        "contiguous": float(contiguous),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    # Warm up: the model's numba kernel compiles on its first call.
    warm = SimulatedCard(config(), realtime=False)
    warm.start()
    warm.read_block()
    warm.stop()
    block = config().samples_per_block
    print(
        f"simulated USB-6251: 7 channels + tach at {RATE_HZ:,.0f} S/s "
        f"({7 * RATE_HZ:,.0f} S/s aggregate), {block:,}-sample blocks, real time"
    )
    results = []
    for repeat in range(args.repeats):
        r = run_once(args.seconds, seed=repeat)
        results.append(r)
        print(
            f"repeat {repeat}: CPU {100 * r['cpu_fraction']:.1f} % of one core, "
            f"{r['block_cpu_ms']:.2f} ms CPU per block, "
            f"{r['samples_per_s']:,.0f} S/s per channel delivered, blocks late by "
            f"{r['median_late_ms']:.2f} ms median / {r['max_late_ms']:.2f} ms max, "
            f"contiguous: {bool(r['contiguous'])}"
        )

    def median(key: str) -> float:
        return statistics.median(r[key] for r in results)

    cpu = median("cpu_fraction")
    contiguous = all(r["contiguous"] for r in results)
    print(
        f"median: CPU {100 * cpu:.1f} % of one core (target ≤ 50 %), "
        f"{median('block_cpu_ms'):.2f} ms per block, {median('samples_per_s'):,.0f} S/s per "
        f"channel × 7 channels, every block contiguous: {contiguous}"
    )
    met = cpu <= 0.5 and contiguous
    print("target met" if met else "TARGET MISSED")
    return 0 if met else 1


if __name__ == "__main__":
    raise SystemExit(main())
