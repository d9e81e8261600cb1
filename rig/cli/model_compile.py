"""The model's first run: it compiles for some seconds, so the command says so before it does."""

from __future__ import annotations

import sys
import time
from typing import TextIO


def compile_model_first(stream: TextIO | None = None) -> bool:
    """Compile the model's kernel now if no compiled copy is at hand, saying what is happening on
    ``stream`` (stderr); returns True if it compiled. With a compiled copy cached, it says
    nothing and the kernel loads with the first run."""
    from sim import KERNEL_CACHE_DIR, compile_kernel, kernel_is_compiled

    if kernel_is_compiled():
        return False
    out = stream or sys.stderr
    where = (
        f"once: it is kept in {KERNEL_CACHE_DIR}"
        if KERNEL_CACHE_DIR is not None
        else "on every run: no folder for the compiled copy can be written (set NUMBA_CACHE_DIR)"
    )
    print(
        f"hwm: compiling the model for its first run (20-60 s, {where}) ...", file=out, flush=True
    )
    started = time.perf_counter()
    compile_kernel()
    print(f"hwm: model compiled in {time.perf_counter() - started:.1f} s", file=out, flush=True)
    return True


__all__ = ["compile_model_first"]
