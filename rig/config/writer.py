"""The resolved configuration back to TOML (``hwm config show``, a recording's stored rig file).

The output is itself a valid rig file that resolves to the same configuration. Numbers are
printed as a person writes them (the shortest repr at 12 significant digits: ``-15.7355``, not
``-15.735500000000002``), and when the rig file's own text is known its comments are carried
over: the comment lines before a table or key, and a key's trailing comment.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from typing import Any

import tomli_w

from rig.config.objects import ModelFit, RigConfig
from rig.config.profiles import washing_spin_up
from rig.config.schema.model import MODEL_SCALARS
from sim import RigParameters


def _rounded(value: Any) -> Any:
    """Floats at 12 significant digits, so that their repr is the short one a person writes."""
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.12g}")
    if isinstance(value, Mapping):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_rounded(v) for v in value]
    return value


def _model_table(params: RigParameters) -> dict[str, Any]:
    law = params.damper_law
    table: dict[str, Any] = {"configuration": params.configuration}
    table["theta_d_deg"] = params.theta_d_deg
    table.update({name: getattr(params, name) for name in MODEL_SCALARS})
    law_table: dict[str, Any] = {"c0": law.c0, "c1": law.c1, "c2": law.c2}
    if law.fit_limit_m_s is not None:
        law_table["fit_limit_m_s"] = law.fit_limit_m_s
    table["damper_law"] = law_table
    return table


def fitted_table(fit: ModelFit) -> dict[str, Any]:
    """``[model.fitted]``: who fitted the model, when, from what, and its drift figures' noise."""
    table: dict[str, Any] = {
        "by": fit.by,
        "date": fit.date,
        "recordings": list(fit.recordings),
        "parameters": list(fit.parameters),
    }
    for key in ("residual_before_pct", "residual_after_pct"):
        if getattr(fit, key) is not None:
            table[key] = getattr(fit, key)
    if fit.model_digest:
        table["model_digest"] = fit.model_digest
    if fit.drift:
        table["drift"] = {
            name: {"bias_pct": n.bias_pct, "scatter_pct": n.scatter_pct}
            for name, n in fit.drift.items()
        }
    return table


def _channel_table(c: Any) -> dict[str, Any]:
    entry: dict[str, Any] = {
        "physical_channel": c.physical_channel,
        "terminal": c.terminal,
        "range_v": c.range_v,
        "sensor": c.sensor,
    }
    if c.sensor_output_v is not None:
        entry["sensor_output_v"] = c.sensor_output_v
    for key in ("axis", "spring", "damper"):
        if getattr(c, key) is not None:
            entry[key] = getattr(c, key)
    entry.update(
        scale=c.scale,
        units=c.units,
        offset_v=c.offset_v,
        sensor_model=c.sensor_model,
        serial=c.serial,
    )
    return entry


def as_dict(config: RigConfig) -> dict[str, Any]:
    """The resolved configuration as plain TOML-able values (``hwm config show``)."""
    device: dict[str, Any] = {"product": config.product, "sample_rate_hz": config.sample_rate_hz}
    if config.serial is not None:
        device["serial"] = f"{config.serial:X}"
    device["block_size"] = config.samples_per_block  # resolved: a replay repeats it
    out: dict[str, Any] = {
        "device": device,
        "channels": {c.name: _channel_table(c) for c in config.channels},
    }
    if config.speed_setpoint is not None:
        out["speed_setpoint"] = dataclasses.asdict(config.speed_setpoint)
    if config.drive_enable is not None:
        enable = dataclasses.asdict(config.drive_enable)
        if not enable["run_without_heartbeat"]:  # said only when the rig file says it
            del enable["run_without_heartbeat"]
        out["drive_enable"] = enable
    if config.heartbeat is not None:
        out["heartbeat"] = dataclasses.asdict(config.heartbeat)
    out["drive"] = dataclasses.asdict(config.drive)
    speed = config.speed_input
    if speed is not None:
        keys = (
            (
                "name",
                "counter",
                "pulses_per_rev",
                "min_frequency_hz",
                "max_frequency_hz",
                "input_terminal",
                "filter_min_pulse_s",
            )
            if speed.kind == "tach"
            else ("name", "physical_channel", "terminal", "range_v", "volts_per_rpm")
        )
        # An unset option (None) has no TOML form: left out, as in the file.
        values = {k: getattr(speed, k) for k in keys if getattr(speed, k) is not None}
        out["speed_input"] = {"kind": speed.kind, **values}
    out["model"] = _model_table(config.model)
    if config.model_fit is not None:
        out["model"]["fitted"] = fitted_table(config.model_fit)
    # The simulated rig's true parameters, absolute (factors 1): the tests and tools that edit
    # this dict (``simulated.parameters.*``) rely on the table being there.
    out["simulated"] = {
        "unbalance_radius_factor": 1.0,
        "damper_law_factor": 1.0,
        "seed": config.simulated.seed,
        "parameters": _model_table(config.simulated.true_parameters),
    }
    if config.simulated.wiring:
        out["simulated"]["wiring"] = dict(config.simulated.wiring)
    if config.simulated.wear:
        out["simulated"]["wear"] = {
            w.name: {"factor": w.factor, "from_s": w.from_s}
            | ({"over_s": w.over_s} if w.over_s else {})
            for w in config.simulated.wear
        }
    if config.profile == washing_spin_up():
        out["profile"] = {"kind": "washing"}  # keeps its name
    else:
        out["profile"] = {
            "kind": "points",
            "times_s": list(config.profile.times_s),
            "rpm": list(config.profile.rpm),
        }
    out["session"] = dataclasses.asdict(config.session)
    calibration: dict[str, Any] = {"tare_seconds": config.tare_seconds}
    if config.calibration_directory:
        calibration["directory"] = config.calibration_directory
    out["calibration"] = calibration
    alarms = [
        {k: v for k, v in dataclasses.asdict(a).items() if v is not None} for a in config.alarms
    ]
    if alarms:
        out["alarms"] = alarms
    return _rounded(out)


def to_toml(data: Mapping[str, Any], comments_from: str = "") -> str:
    """``as_dict``'s output as TOML; ``comments_from`` is a rig file's text whose comments are
    carried over to the same tables and keys."""
    rest = {k: v for k, v in data.items() if k != "alarms"}
    parts = [tomli_w.dumps(_rounded(rest))]
    for alarm in data.get("alarms", []):
        parts.append("[[alarms]]\n" + tomli_w.dumps(_rounded(alarm)))
    text = "\n".join(p.rstrip("\n") + "\n" for p in parts if p.strip())
    return _with_comments(text, comments_from) if comments_from else text


# -- carrying comments over --------------------------------------------------------------------

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-\"'. ]+?)\s*=")


def _comment_start(line: str) -> int:
    """Where a line's trailing comment starts (-1: none), skipping '#' inside strings."""
    quote = ""
    for i, char in enumerate(line):
        if quote:
            if char == "\\" and quote == '"':
                continue
            if char == quote:
                quote = ""
        elif char in "\"'":
            quote = char
        elif char == "#":
            return i
    return -1


class _Walker:
    """Names each header and key line of a TOML text by its table (arrays of tables counted)."""

    def __init__(self) -> None:
        self.table = ""
        self.counts: dict[str, int] = {}

    def name(self, line: str) -> tuple[str, str] | None:
        """("table", "") for a header, ("table", "key") for a key line, None otherwise."""
        header = _HEADER.match(line)
        if header is not None and not line.lstrip().startswith("#"):
            table = header.group(2)
            if header.group(1) == "[[":
                self.counts[table] = self.counts.get(table, -1) + 1
                table = f"{table}[{self.counts[table]}]"
            self.table = table
            return (table, "")
        key = _KEY.match(line)
        if key is not None and not line.lstrip().startswith("#"):
            return (self.table, key.group(1).strip())
        return None


def _with_comments(text: str, source: str) -> str:
    before: dict[tuple[str, str], list[str]] = {}
    tail: dict[str, list[str]] = {}  # comments closing a table (a blank line after them)
    trailing: dict[tuple[str, str], tuple[int, str]] = {}
    pending: list[str] = []
    walker = _Walker()
    for line in source.splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            pending.append(line.rstrip())
            continue
        table = walker.table
        name = walker.name(line)
        if name is None:  # inside a multi-line value
            continue
        closing, leading = _split_last_group(pending)
        if name[1]:
            leading = closing + leading
        elif closing:
            tail.setdefault(table, []).extend(closing)
        before.setdefault(name, leading)
        pending = []
        start = _comment_start(line)
        if start >= 0 and name[1]:
            trailing[name] = (start, line[start:].rstrip())
    out: list[str] = []
    walker = _Walker()
    for line in text.splitlines():
        table = walker.table
        name = walker.name(line) if line.strip() else None
        if name is not None:
            if not name[1] and tail.get(table):
                blank = out.pop() if out and not out[-1] else None
                out.extend(tail.pop(table))
                out.append("" if blank is None else blank)
            out.extend(before.get(name, []))
            if name in trailing:
                column, comment = trailing[name]
                padded = line.ljust(column - 1)
                line = f"{padded} {comment}" if len(line) < column else f"{line}  {comment}"
        out.append(line)
    for lines in tail.values():
        out.extend(["", *lines])
    out.extend(["", *_trimmed(pending)])
    return "\n".join(_defaults_in_place(out)).rstrip("\n") + "\n"


_COMMENTED_KEY = re.compile(r"^\s*#\s*([A-Za-z0-9_\-]+)\s*=")


def _defaults_in_place(lines: list[str]) -> list[str]:
    """A key the rig file leaves to its default is shown there as a commented-out line with the
    default's explanation (``# block_size = 500  # default: ...``); resolved, the key is a live
    line of its own. Rather than print both (the live line, then the commented one repeating
    it), the explanation moves onto the live line, with the comment lines continuing it, and
    the commented-out line goes."""
    live: dict[tuple[str, str], int] = {}
    commented: list[tuple[int, tuple[str, str]]] = []
    walker = _Walker()
    for index, line in enumerate(lines):
        if line.lstrip().startswith("#"):
            match = _COMMENTED_KEY.match(line)
            if match is not None and _comment_start(line[line.index("#") + 1 :]) >= 0:
                commented.append((index, (walker.table, match.group(1))))
            continue
        name = walker.name(line) if line.strip() else None
        if name is not None and name[1]:
            live[name] = index
    moves: dict[int, list[str]] = {}  # live line index -> its new line and continuations
    dropped: set[int] = set()
    for index, name in commented:
        target = live.get(name)
        if target is None or _comment_start(lines[target]) >= 0 or target in moves:
            continue
        line = lines[index]
        first = line.index("#")
        column = first + 1 + _comment_start(line[first + 1 :])
        key_line = lines[target]
        merged = (
            f"{key_line.ljust(column)}{line[column:]}"
            if len(key_line) < column
            else f"{key_line}  {line[column:]}"
        )
        block = [merged]
        dropped.add(index)
        following = index + 1
        while following < len(lines) and _continues(lines[following], column):
            block.append(lines[following])
            dropped.add(following)
            following += 1
        moves[target] = block
    out: list[str] = []
    for index, line in enumerate(lines):
        if index in moves:
            out.extend(moves[index])
        elif index not in dropped:
            out.append(line)
    return out


def _continues(line: str, column: int) -> bool:
    """A comment line indented to ``column``: the previous line's trailing comment goes on."""
    return len(line) > column and line[column] == "#" and not line[:column].strip()


def _split_last_group(lines: list[str]) -> tuple[list[str], list[str]]:
    """Comment lines before an item: (the groups a blank line separates from it, the group
    right above it)."""
    lines = _trimmed_end_blank_aware(lines)
    if lines and not lines[-1]:  # a blank line right above the item: nothing is attached to it
        return _trimmed(lines), []
    cut = max((i for i, line in enumerate(lines) if not line), default=-1)
    return _trimmed(lines[: cut + 1]), lines[cut + 1 :]


def _trimmed_end_blank_aware(lines: list[str]) -> list[str]:
    while lines and not lines[0]:
        lines = lines[1:]
    return lines


def _trimmed(lines: list[str]) -> list[str]:
    while lines and not lines[0]:
        lines = lines[1:]
    while lines and not lines[-1]:
        lines = lines[:-1]
    return lines
