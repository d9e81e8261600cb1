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
  3 mV), or the mean wandering by more than ``FLOATING_DRIFT_V`` = 50 mV between tenths of the
  window (an unplugged input picks up hum and drifts by tenths of a volt; a healthy sensor at
  rest holds its mean to its noise over the √(n/10) samples of a tenth: microvolts).
- railed: at least ``RAILED_FRACTION`` = 10 % of the samples at the converter's end codes. At
  rest no sensor of the rig comes near its range's end; a floating input may touch it now and
  then, a railed one sits there.
- static load: see ``rest_load_tolerance_n``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rig.calibration.history import Calibration, rest_loads
from rig.config import RigConfig
from sim import RigParameters

FLAT_NOISE_LSB = 2.0
FLOATING_NOISE_V = 0.05
FLOATING_DRIFT_V = 0.05
RAILED_FRACTION = 0.10
DRIFT_SLICES = 10


@dataclass(frozen=True, slots=True)
class AtRest:
    """What one input showed: its mean, its noise (rms, from sample-to-sample differences), how
    far the mean of a tenth of the window wandered, and the fraction of samples at the range's
    end codes."""

    mean_v: float
    noise_v: float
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


def judge(
    name: str,
    volts: npt.NDArray[np.float64],
    range_v: float,
    config: RigConfig,
    calibration: Calibration,
    bits: int = 16,
) -> Verdict:
    """The verdict on channel ``name`` from its volts at rest (``range_v`` its input range)."""
    seen = AtRest.of(volts, range_v, bits)
    flat_v = FLAT_NOISE_LSB * 2.0 * range_v / 2.0**bits
    sensor = next((c.sensor for c in config.channels if c.name == name), "voltage")
    value = f"{seen.mean_v:+.4f} V"
    noise = f"noise {seen.noise_v * 1e3:.2f} mV, drift {seen.drift_v * 1e3:.2f} mV"
    limit = (
        f"noise {flat_v * 1e3:.2f}–{FLOATING_NOISE_V * 1e3:g} mV, drift ≤ "
        f"{FLOATING_DRIFT_V * 1e3:g} mV, inside ±{range_v:g} V"
    )
    load: tuple[float, float, float, str] | None = None
    if sensor in ("spring_cell", "damper_cell"):
        channel = calibration.get(name)
        reading = float(channel.to_units(seen.mean_v))
        expected = rest_loads(config, [name])[name]
        tolerance = rest_load_tolerance_n(config.model, sensor)
        value += f" = {reading:.1f} {channel.units}"
        limit += f"; {expected:.1f} ± {tolerance:.0f} {channel.units}"
        load = (reading, expected, tolerance, channel.units)
    if volts.size == 0:
        message = "no samples read from it"
    elif seen.railed_fraction >= RAILED_FRACTION:
        message = (
            f"railed: {seen.railed_fraction:.0%} of its samples at {seen.railed_at_v:+g} V, the "
            f"end of its ±{range_v:g} V range (a sensor at rest reads well inside it)"
        )
    elif seen.noise_v < flat_v:
        message = (
            f"flat: {seen.noise_v * 1e3:.2f} mV rms of noise, a live sensor shows at least "
            f"{flat_v * 1e3:.2f} mV (a dead sensor or conditioner, or a lead off it)"
        )
    elif seen.noise_v > FLOATING_NOISE_V or seen.drift_v > FLOATING_DRIFT_V:
        message = (
            f"floating: noise {seen.noise_v * 1e3:.0f} mV rms, its mean wandering "
            f"{seen.drift_v * 1e3:.0f} mV; a connected sensor at rest shows a few mV and a steady "
            "mean (an unplugged sensor or an open lead)"
        )
    elif load is not None and abs(load[0] - load[1]) > load[2]:
        reading, expected, tolerance, units = load
        message = (
            f"static load {reading:.1f} {units}, expected {expected:.1f} ± {tolerance:.0f} "
            f"{units} from the model with the drum at rest (a spring unhooked, a cell on the "
            "wrong input, or its calibration off)"
        )
    else:
        return Verdict(True, f"{value}, {noise}", limit, "")
    return Verdict(False, f"{value}, {noise}", limit, message)
