"""What ``hwm selftest`` makes of each sensor with the drum at rest and the drive disabled: an
input at the end of its range (railed), one with no noise at all (a dead sensor: flat), one with
large noise or a wandering mean (an unplugged sensor: floating), and a load cell far from the
static load the model says it carries. One verdict per channel, naming what was seen and what
was expected.

The thresholds, against what the inputs show (16-bit converter, one LSB = 2·range / 65 536:
0.15 mV on ±5 V):

- flat: noise below ``FLAT_NOISE_LSB`` = 2 LSB (0.31 mV on ±5 V). A dead sensor or conditioner
  leaves only the card's own input noise, about 0.1 mV rms on the USB-6251's ±5 V range (under
  one LSB; the simulated card's dead input shows none at all), while a live LVDT or bridge
  amplifier shows its own: 2 mV rms (13 LSB) and 3 mV rms (20 LSB) on the simulated card, as
  their datasheets give. The noise is measured on sample-to-sample differences, so a slow drift
  does not pass for noise.
- floating: noise above ``FLOATING_NOISE_V`` = 50 mV rms (17 times the noisiest healthy sensor's
  3 mV), a spread about the mean above the same 50 mV (mains hum on an open input moves little
  from one sample to the next, a noise of 1.6 % of its amplitude at 50 Hz and 10 kS/s, but
  spreads wide: 71 %), or
  the mean wandering by more than ``FLOATING_DRIFT_V`` = 50 mV between tenths of the window (an
  unplugged input picks up hum and drifts by tenths of a volt; a healthy sensor at rest holds its
  mean to its noise over the √(n/10) samples of a tenth: microvolts).
- railed: at least ``RAILED_FRACTION`` = 10 % of the samples at the converter's end codes. At
  rest no sensor of the rig comes near its range's end; a floating input may touch it now and
  then, a railed one sits there.
- static load: see ``rest_load_tolerance_n``.

None of this holds while the drum still turns: a running-down drum makes every sensor swing and
its mean wander (on the simulated card, 300 rpm braking to rest over the window shows the LVDTs
at 90–140 times their noise and the damper cells' means wandering by 0.8–2.5 V: "floating" on
every channel). So ``drum_at_rest`` decides first, and the sensors are judged only at rest:

- by the speed input when the rig file has one: a tach that saw any pulse, or a speed monitor
  whose mean over the window is more than ``REST_MONITOR_RPM`` = 10 rpm (a drive monitor's zero
  is within about 1 rpm);
- else by the sensors: the drum moves when at least ``REST_MOVING_CHANNELS`` = 2 inputs that
  are not railed, flat or floating by their noise spread about their mean by more than
  ``REST_SPREAD_RATIO`` = 4 times their sample-to-sample noise. White noise spreads by exactly
  its noise (ratio 1); a drum braking from 60 rpm already puts the three damper cells at 5–12.
  One input alone is that sensor's own trouble (hum on it: floating), not the drum.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from daq import SpeedInput
from rig.calibration.history import Calibration, rest_loads
from rig.config import RigConfig
from sim import RigParameters

FLAT_NOISE_LSB = 2.0
FLOATING_NOISE_V = 0.05
FLOATING_DRIFT_V = 0.05
RAILED_FRACTION = 0.10
DRIFT_SLICES = 10
REST_SPREAD_RATIO = 4.0
REST_MOVING_CHANNELS = 2
REST_MONITOR_RPM = 10.0


@dataclass(frozen=True, slots=True)
class AtRest:
    """What one input showed: its mean, its noise (rms, from sample-to-sample differences), its
    spread (rms about its mean), how far the mean of a tenth of the window wandered, and the
    fraction of samples at the range's end codes."""

    mean_v: float
    noise_v: float
    spread_v: float
    drift_v: float
    railed_fraction: float
    railed_at_v: float

    @classmethod
    def of(cls, volts: npt.NDArray[np.float64], range_v: float, bits: int = 16) -> AtRest:
        lsb = 2.0 * range_v / 2.0**bits
        steps = np.diff(volts)
        noise = float(np.std(steps) / math.sqrt(2.0)) if steps.size else 0.0
        slices = np.array_split(volts, max(1, min(DRIFT_SLICES, volts.size)))
        means = [float(np.mean(s)) for s in slices if s.size]
        ends = volts >= range_v - 1.5 * lsb, volts <= -range_v + 0.5 * lsb
        high, low = int(np.count_nonzero(ends[0])), int(np.count_nonzero(ends[1]))
        return cls(
            mean_v=float(np.mean(volts)) if volts.size else 0.0,
            noise_v=noise,
            spread_v=float(np.std(volts)) if volts.size else 0.0,
            drift_v=max(means) - min(means) if means else 0.0,
            railed_fraction=(high + low) / volts.size if volts.size else 0.0,
            railed_at_v=range_v if high >= low else -range_v,
        )


def rest_load_tolerance_n(model: RigParameters, sensor: str) -> float:
    """How far a load cell at rest may read from the static load the model gives it.

    Dampers that stuck as the tub came to rest may hold up to their static friction, C2 each
    (the friction law's capacity at v = 0): a damper cell may read anything within ±C2 (10 %
    more for its zero), and the two springs share what the dampers' vertical components hold,
    besides 10 % of their preload for the tub's real mass and the cells' zero. On the paper's
    rig: ±65 N on a damper cell, 161.8 ± 91 N on a spring cell; a spring unhooked (0 N), a cell
    on the wrong input, or a calibration off by a factor shows far outside."""
    capacity = model.damper_law.c2
    if sensor == "damper_cell":
        return 1.1 * capacity
    held = sum(capacity * math.cos(math.radians(d.angle_deg)) for d in model.dampers)
    return 0.1 * model.spring_preload_n + held / 2.0


@dataclass(frozen=True, slots=True)
class Verdict:
    ok: bool
    value: str
    limit: str
    message: str
    cannot_tell: bool = False
    """Nothing to judge by (too few live sensors): the check is skipped, neither passed nor
    failed."""


def _flat_v(range_v: float, bits: int) -> float:
    return FLAT_NOISE_LSB * 2.0 * range_v / 2.0**bits


def fault_seen(seen: AtRest, n_samples: int, range_v: float, bits: int = 16) -> str:
    """What is wrong with an input at rest, in one phrase naming what was seen and what was
    expected ("" when nothing is: it may still read the wrong value, see ``judge``)."""
    flat_v = _flat_v(range_v, bits)
    if n_samples == 0:
        return "no samples read from it"
    if seen.railed_fraction >= RAILED_FRACTION:
        return (
            f"railed: {seen.railed_fraction:.0%} of its samples at {seen.railed_at_v:+g} V, the "
            f"end of its ±{range_v:g} V range (a sensor at rest reads well inside it)"
        )
    if seen.noise_v < flat_v:
        return (
            f"flat: {seen.noise_v * 1e3:.2f} mV rms of noise, a live sensor shows at least "
            f"{flat_v * 1e3:.2f} mV (a dead sensor or conditioner, or a lead off it)"
        )
    if max(seen.noise_v, seen.spread_v) > FLOATING_NOISE_V or seen.drift_v > FLOATING_DRIFT_V:
        return (
            f"floating: noise {seen.noise_v * 1e3:.0f} mV rms, spread "
            f"{seen.spread_v * 1e3:.0f} mV, its mean wandering {seen.drift_v * 1e3:.0f} mV; a "
            "connected sensor at rest shows a few mV and a steady mean (an unplugged sensor or "
            "an open lead)"
        )
    return ""


def judge(
    name: str,
    volts: npt.NDArray[np.float64],
    range_v: float,
    config: RigConfig,
    calibration: Calibration,
    bits: int = 16,
) -> Verdict:
    """The verdict on channel ``name`` from its volts with the drum at rest (``range_v`` its
    input range)."""
    seen = AtRest.of(volts, range_v, bits)
    sensor = next((c.sensor for c in config.channels if c.name == name), "voltage")
    value = f"{seen.mean_v:+.4f} V"
    noise = (
        f"noise {seen.noise_v * 1e3:.2f} mV, spread {seen.spread_v * 1e3:.2f} mV, drift "
        f"{seen.drift_v * 1e3:.2f} mV"
    )
    limit = (
        f"noise {_flat_v(range_v, bits) * 1e3:.2f}–{FLOATING_NOISE_V * 1e3:g} mV, spread and "
        f"drift ≤ {FLOATING_DRIFT_V * 1e3:g} mV, inside ±{range_v:g} V"
    )
    message = fault_seen(seen, volts.size, range_v, bits)
    if sensor in ("spring_cell", "damper_cell"):
        channel = calibration.get(name)
        reading = float(channel.to_units(seen.mean_v))
        expected = rest_loads(config, [name])[name]
        tolerance = rest_load_tolerance_n(config.model, sensor)
        value += f" = {reading:.1f} {channel.units}"
        limit += f"; {expected:.1f} ± {tolerance:.0f} {channel.units}"
        if not message and abs(reading - expected) > tolerance:
            message = (
                f"static load {reading:.1f} {channel.units}, expected {expected:.1f} ± "
                f"{tolerance:.0f} {channel.units} from the model with the drum at rest (a spring "
                "unhooked, a cell on the wrong input, or its calibration off)"
            )
    return Verdict(not message, f"{value}, {noise}", limit, message)


def drum_at_rest(
    inputs: Mapping[str, tuple[npt.NDArray[np.float64], float]],
    speed: SpeedInput | None = None,
    speed_row: npt.NDArray[np.float64] | None = None,
    bits: int = 16,
) -> Verdict:
    """Whether the drum is at rest, from the speed input if there is one (its row of the
    blocks: Hz for a tach, volts for a monitor), else from how the sensors' inputs
    (name → (volts, range)) spread against their own noise. The rules are in this module's
    docstring."""
    if speed is not None and speed_row is not None and speed_row.size:
        if speed.kind == "tach":
            top_hz = float(np.max(speed_row))
            rpm = top_hz * 60.0 / speed.pulses_per_rev
            ok = top_hz <= 0.0
            value = f"{speed.name}: up to {top_hz:.3g} Hz ({rpm:.0f} rpm)"
            limit = "no tach pulse"
        else:
            rpm = round(float(np.mean(speed_row)) / speed.volts_per_rpm, 1) + 0.0  # no "-0.0"
            ok = abs(rpm) <= REST_MONITOR_RPM
            value = f"{speed.name}: {rpm:.1f} rpm"
            limit = f"within ±{REST_MONITOR_RPM:g} rpm"
        message = "" if ok else "the drum still turns: wait until it stops, then test again"
        return Verdict(ok, value, limit, message)
    moving: list[str] = []
    judged = 0
    for name, (volts, range_v) in inputs.items():
        seen = AtRest.of(volts, range_v, bits)
        fault = fault_seen(seen, volts.size, range_v, bits)
        if (fault and not fault.startswith("floating")) or seen.noise_v > FLOATING_NOISE_V:
            continue  # a dead, railed or noisy input tells nothing of the drum
        judged += 1
        if seen.spread_v > REST_SPREAD_RATIO * seen.noise_v:
            ratio = seen.spread_v / seen.noise_v
            moving.append(f"{name} spreads {seen.spread_v * 1e3:.0f} mV ({ratio:.0f}× its noise)")
    limit = (
        f"fewer than {REST_MOVING_CHANNELS} inputs spreading over {REST_SPREAD_RATIO:g}× "
        "their noise"
    )
    if judged < REST_MOVING_CHANNELS:
        return Verdict(
            True,
            f"{judged} live input(s), and no speed input",
            limit,
            f"too few live sensors to tell whether the drum is at rest (at least "
            f"{REST_MOVING_CHANNELS}, or a [speed_input])",
            cannot_tell=True,
        )
    if len(moving) >= REST_MOVING_CHANNELS:
        return Verdict(
            False,
            "; ".join(moving),
            limit,
            "the drum still turns or the tub swings: wait until it is still, then test again",
        )
    return Verdict(
        True, f"{len(moving)} of {judged} inputs spreading beyond their noise", limit, ""
    )
