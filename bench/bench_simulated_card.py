"""Benchmark: the simulated USB-6251 at the aggregate limit, paced in real time.

7 differential channels at 142 857 S/s (7 × 142 857 ≈ 1.00 MS/s, the card's aggregate limit) plus
the tach row, read with the SystemClock as a live demo would. Reports, per repeat and as medians,
the CPU the card takes (process_time / wall time: the consumer here only checks indices), the
time to produce one block, and whether every block was contiguous with the last.
Target: ≤ 50 % of one core, no gaps, no repeats.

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
    card.start()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - wall0 < seconds:
        block = card.read_block(timeout_s=1.0)
        assert block is not None
        contiguous &= block.first_index == expected
        expected = block.end_index
        n_blocks += 1
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    card.stop()
    return {
        "cpu_fraction": cpu / wall,
        "block_cpu_ms": 1e3 * cpu / n_blocks,
        "blocks": float(n_blocks),
        "samples_per_s": expected / wall,
        "contiguous": float(contiguous),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    # Warm up: the model's numba kernel compiles on its first call.
    warm = SimulatedCard(config(), realtime=False)
    warm.start()
    warm.read_block()
    warm.stop()
    results = []
    for repeat in range(args.repeats):
        r = run_once(args.seconds, seed=repeat)
        results.append(r)
        print(
            f"repeat {repeat}: CPU {100 * r['cpu_fraction']:.1f} % of one core, "
            f"{r['block_cpu_ms']:.2f} ms CPU per 10 000-sample block, "
            f"{r['samples_per_s']:,.0f} S/s per channel delivered, "
            f"contiguous: {bool(r['contiguous'])}"
        )

    def median(key: str) -> float:
        return statistics.median(r[key] for r in results)

    print(
        f"median: CPU {100 * median('cpu_fraction'):.1f} % of one core (target ≤ 50 %), "
        f"{median('block_cpu_ms'):.2f} ms per block, {median('samples_per_s'):,.0f} S/s per "
        f"channel × 7 channels, every block contiguous: {all(r['contiguous'] for r in results)}"
    )


if __name__ == "__main__":
    main()
