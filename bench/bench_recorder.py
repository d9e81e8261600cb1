"""Writer CPU cost at the rig's top rate: 7 channels × 142 857 S/s (1 MS/s aggregate).

Run: ``python bench/bench_recorder.py [--seconds 10] [--repeats 3] [--traces 12]``. Blocks of
1/20 s (the session's read size, ``default_block_size``) are submitted in real time, each with
as many model traces as the session records (12 with the bundled rig file: the speed, the
setpoint, the model's seven channels, its x, y, energy and phase); the writer thread's own CPU
clock (and the whole process's) over the wall time gives the fraction of one core it needs. A
second pass submits as fast as the writer takes them, for the headroom. Target: <= 10 %.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from daq.block import Block
from daq.source import default_block_size
from recordings import ChannelInfo, RecordingMetadata, RecordingWriter

RATE = 142_857.0
TARGET_CORE_FRACTION = 0.10
NAMES = ("lvdt_x", "lvdt_y", "spring_l", "spring_r", "damper_1", "damper_2", "damper_3")


def _thread_cpu_s(thread: threading.Thread) -> float:
    assert thread.ident is not None
    return time.clock_gettime(time.pthread_getcpuclockid(thread.ident))


def _written_bytes() -> int | None:
    """Bytes this process has handed to write calls (Linux ``/proc/self/io``), else None."""
    try:
        with open("/proc/self/io", encoding="ascii") as io:
            for line in io:
                if line.startswith("wchar:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def _writer_thread(path: Path) -> threading.Thread:
    for thread in threading.enumerate():
        if thread.name == f"recorder:{path.name}":
            return thread
    raise RuntimeError("writer thread not found")


def run(
    directory: Path, seconds: float, paced: bool, tag: str, n_traces: int
) -> tuple[float, float, float, float]:
    """(writer-thread CPU fraction, process CPU fraction, data seconds per wall second, bytes
    written to the file per byte of data, NaN where the system does not say)."""
    block_size = default_block_size(RATE)
    rng = np.random.default_rng(1)
    # A few distinct blocks of 16-bit codes in volts, reused: generating noise is not the writer's
    # cost.
    pool = [
        (rng.integers(-32768, 32768, (len(NAMES), block_size)) * (20.0 / 65536)).astype(np.float64)
        for _ in range(4)
    ]
    traces = [f"trace_{i}" for i in range(n_traces)]
    trace_values = rng.standard_normal((n_traces, block_size))
    path = directory / f"bench-{tag}.h5"
    channels = [ChannelInfo(n, physical_channel=f"Dev1/ai{i}") for i, n in enumerate(NAMES)]
    writer = RecordingWriter(
        path, channels, RATE, RecordingMetadata(source="bench"), sim_trace_names=traces
    )
    n_blocks = int(seconds * RATE / block_size)
    written0 = _written_bytes()
    with writer:
        thread = _writer_thread(path)
        cpu0, proc0, wall0 = _thread_cpu_s(thread), time.process_time(), time.perf_counter()
        for k in range(n_blocks):
            if paced:
                due = wall0 + (k + 1) * block_size / RATE
                delay = due - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            block = Block(k * block_size, RATE, NAMES, pool[k % len(pool)])
            wait = 0.0 if paced else 30.0
            writer.submit(block, timeout_s=wait)
            if traces:
                values = dict(zip(traces, trace_values, strict=True))
                writer.submit_sim(block.first_index, values, timeout_s=wait)
        writer.flush()
        cpu1, proc1, wall1 = _thread_cpu_s(thread), time.process_time(), time.perf_counter()
    written1 = _written_bytes()
    if writer.error is not None:
        raise writer.error
    path.unlink()
    wall = wall1 - wall0
    data_bytes = n_blocks * block_size * (len(NAMES) + n_traces) * 4  # float32 in the file
    per_byte = (
        (written1 - written0) / data_bytes
        if written0 is not None and written1 is not None
        else float("nan")
    )
    return (
        (cpu1 - cpu0) / wall,
        (proc1 - proc0) / wall,
        n_blocks * block_size / RATE / wall,
        per_byte,
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="data seconds per run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--traces", type=int, default=12, help="model traces a block (12)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="hwm-bench-", dir=Path.cwd()) as tmp:
        directory = Path(tmp)
        paced = [
            run(directory, args.seconds, True, f"p{k}", args.traces) for k in range(args.repeats)
        ]
        fast = [
            run(directory, args.seconds, False, f"f{k}", args.traces) for k in range(args.repeats)
        ]
    writer_cpu = statistics.median(p[0] for p in paced)
    process_cpu = statistics.median(p[1] for p in paced)
    speed = statistics.median(f[2] for f in fast)
    rewrite = statistics.median(p[3] for p in paced)
    print(
        f"writer at {len(NAMES)} x {RATE:.0f} S/s and {args.traces} model traces, "
        f"{default_block_size(RATE)}-sample blocks, {args.repeats} runs of {args.seconds:g} s "
        "(medians):"
    )
    verdict = "ok" if writer_cpu <= TARGET_CORE_FRACTION else "MISSED"
    print(
        f"  writer thread CPU  {100 * writer_cpu:5.1f} % of one core   "
        f"(target <= {100 * TARGET_CORE_FRACTION:.0f} %: {verdict})"
    )
    print(
        f"  whole process CPU  {100 * process_cpu:5.1f} % of one core   (incl. the paced producer)"
    )
    print(
        f"  bytes written to the file per byte of data: {rewrite:.2f} "
        "(1 and a little: each chunk written once, with the overview and the index)"
    )
    print(
        f"  as fast as possible: {speed:5.1f} x real time "
        f"({speed * RATE * len(NAMES) / 1e6:.1f} MS/s aggregate)"
    )
    return 0 if writer_cpu <= TARGET_CORE_FRACTION else 1


if __name__ == "__main__":
    sys.exit(main())
