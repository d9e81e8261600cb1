"""What a card can do: the NI USB-6251's published limits, or the limits a real device reports."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

_T = TypeVar("_T")


def _names(prefix: str, count: int) -> tuple[str, ...]:
    return tuple(f"{prefix}{i}" for i in range(count))


@dataclass(frozen=True, slots=True)
class DeviceSpec:
    """The limits ``validate`` checks a configuration against.

    Physical channels are relative to the device ("ai0", "ao1", "port0/line3", "ctr0").
    Differential input i uses the pair ai<i> / ai<i + n_differential>; so a differential channel
    must be on ai0…ai<n_differential-1> and occupies its partner too.
    """

    product_type: str
    ai_physical_channels: tuple[str, ...]
    n_differential: int
    ai_resolution_bits: int
    ai_max_single_channel_rate_hz: float
    ai_max_multi_channel_rate_hz: float
    ai_min_rate_hz: float
    ai_voltage_ranges_v: tuple[float, ...]
    ao_physical_channels: tuple[str, ...]
    ao_max_volts: float
    do_lines: tuple[str, ...]
    counters: tuple[str, ...]
    counter_bits: int
    source: str = "spec"
    ai_timebase_hz: float = 20e6
    pfi_lines: int = 16
    counter_timebase_hz: float = 80e6
    """The counters' fastest timebase: a generated pulse train's period is whole ticks of it."""

    def coerced_pulse_frequency_hz(self, requested_hz: float) -> float:
        """The frequency a counter output really generates for ``requested_hz``."""
        return self.counter_timebase_hz / max(2, round(self.counter_timebase_hz / requested_hz))

    """The AI sample clock's timebase: the clock runs at this over a whole divisor."""

    def coerced_ai_rate_hz(self, requested_hz: float) -> float:
        """The rate DAQmx really runs the AI sample clock at for ``requested_hz``: the timebase
        over the whole divisor at or below the exact one, so never slower than asked (3000 S/s
        on 20 MHz: divisor 6666, 3000.30 S/s; not 6667, 2999.85 S/s)."""
        exact = self.ai_timebase_hz / requested_hz
        # A rate that divides the timebase exactly must not lose its divisor to rounding.
        divisor = max(1, math.floor(exact * (1 + 1e-12)))
        return self.ai_timebase_hz / divisor

    def differential_partner(self, physical_channel: str) -> str | None:
        """The negative input of a differential channel, None when it cannot be differential."""
        index = self.ai_physical_channels.index(physical_channel)
        if index >= self.n_differential:
            return None
        return self.ai_physical_channels[index + self.n_differential]


USB_6251 = DeviceSpec(
    product_type="USB-6251",
    ai_physical_channels=_names("ai", 16),
    n_differential=8,
    ai_resolution_bits=16,
    ai_max_single_channel_rate_hz=1.25e6,
    ai_max_multi_channel_rate_hz=1.00e6,
    # The slowest AI sample clock: the 20 MHz timebase divided by the largest 32-bit divisor.
    ai_min_rate_hz=20e6 / 2**32,
    ai_voltage_ranges_v=(10.0, 5.0, 2.0, 1.0, 0.5, 0.2, 0.1),
    ao_physical_channels=_names("ao", 2),
    ao_max_volts=10.0,
    # 8 correlated lines on port0, 8 static lines each on port1 and port2 (the PFI lines).
    do_lines=tuple(f"port{port}/line{line}" for port in range(3) for line in range(8)),
    counters=_names("ctr", 2),
    counter_bits=32,
)
"""The NI USB-6251 (M Series) as its specification states it."""


def _relative(names: Any) -> tuple[str, ...]:
    # nidaqmx names physical channels "Dev1/ai0"; configurations name them "ai0".
    relative = tuple(
        str(name).split("/", 1)[1] if "/" in str(name) else str(name) for name in names
    )
    if not relative:
        raise ValueError("no channels")
    return relative


def _rate(value: Any, *, zero_ok: bool = False) -> float:
    rate = float(value)
    if not (math.isfinite(rate) and (rate >= 0 if zero_ok else rate > 0)):
        raise ValueError(f"implausible rate {rate}")
    return rate


def _pairs(pairs: Any) -> list[tuple[float, float]]:
    values = [float(v) for v in pairs]
    return [(values[i], values[i + 1]) for i in range(0, len(values) - 1, 2)]


def _symmetric_ranges(pairs: Any) -> tuple[float, ...]:
    """``ai_voltage_rngs`` is a flat list of (low, high) pairs; keep the symmetric ones as ±high."""
    ranges = {high for low, high in _pairs(pairs) if high > 0 and low == -high}
    if not ranges:
        raise ValueError("no symmetric ranges")
    return tuple(sorted(ranges, reverse=True))


def _max_output(pairs: Any) -> float:
    """``ao_voltage_rngs``, (low, high) pairs too: the largest high end."""
    return _rate(max(high for _, high in _pairs(pairs)))


def _bits(value: Any) -> int:
    bits = int(value)
    if not 0 < bits <= 64:
        raise ValueError(f"implausible counter size {bits}")
    return bits


def spec_from_device(device: Any, fallback: DeviceSpec = USB_6251) -> DeviceSpec:
    """The limits an nidaqmx ``Device`` reports, field by field; a field the device (or driver
    version) cannot tell, or answers implausibly (no channels, a rate ≤ 0), keeps the fallback's
    value, so a partial answer is still used and ``source`` says which it was."""
    changes: dict[str, Any] = {}

    def take(field: str, read: Callable[[], _T]) -> None:
        try:
            changes[field] = read()
        except Exception:  # any driver failure means "cannot tell": keep the spec
            return

    take("product_type", lambda: str(device.product_type))
    take("ai_physical_channels", lambda: _relative(device.ai_physical_chans.channel_names))
    take("ai_max_single_channel_rate_hz", lambda: _rate(device.ai_max_single_chan_rate))
    take("ai_max_multi_channel_rate_hz", lambda: _rate(device.ai_max_multi_chan_rate))
    take("ai_min_rate_hz", lambda: _rate(device.ai_min_rate, zero_ok=True))
    take("ai_voltage_ranges_v", lambda: _symmetric_ranges(device.ai_voltage_rngs))
    take("ao_physical_channels", lambda: _relative(device.ao_physical_chans.channel_names))
    take("ao_max_volts", lambda: _max_output(device.ao_voltage_rngs))
    take("do_lines", lambda: _relative(device.do_lines.channel_names))
    take("counters", lambda: _relative(device.ci_physical_chans.channel_names))
    take("counter_bits", lambda: _bits(device.ci_max_size))
    if "ai_physical_channels" in changes:
        # M Series: input i pairs with i + n/2 (the 6251's ai0/ai8 … ai7/ai15).
        changes["n_differential"] = len(changes["ai_physical_channels"]) // 2
    source = "device" if len(changes) == 12 else ("device+spec" if changes else "spec")
    return dataclasses.replace(fallback, source=source, **changes)
