"""The `hwm` sub-commands, one module each; every module exposes ``register(subparsers)``.

``COMMANDS`` lists every command with the module that registers it and the one line `hwm --help`
shows for it, so `hwm --help` (and any one command) needs no command module imported but the one
that runs: numpy, numba and h5py load only for the commands that use them.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Command:
    name: str
    module: str  # a module of this package whose register(subparsers) adds the command
    summary: str  # the line `hwm --help` shows: what it does, for someone new to the rig
    runs_model: bool = False  # it runs the compiled model (so its first run compiles it)


# The order is the order of `hwm --help`: the rig's main job first.
COMMANDS: tuple[Command, ...] = (
    Command(
        "acquire",
        "acquire",
        "run the rig (or the simulated card) and record it, with the model running beside it",
        runs_model=True,
    ),
    Command(
        "replay",
        "replay",
        "play a recording back through the same comparison with the model as a live run",
        runs_model=True,
    ),
    Command(
        "plot",
        "plot",
        "draw PNG figures of a recording: measured over the model",
        # A recording that stores its run's result is drawn without the model: `hwm plot`
        # compiles it, if it must, only before a replay (rig/cli/commands/plot.py).
    ),
    Command(
        "gui",
        "gui",
        "open the operator's window: live plots, controls and alarms, or a recording replayed",
        # The live window compiles the model itself (rig/cli/commands/gui.py): the replay window's
        # first frame needs no model, and a replay compiles it, if it must, when Play starts.
    ),
    Command(
        "info",
        "recording_files",
        "show a recording's duration, channels, rate, gaps, events and calibration",
    ),
    Command("export", "recording_files", "export a recording (or part of it) to CSV"),
    Command(
        "recover",
        "recover",
        "make a recording whose writer was killed readable by every HDF5 tool",
    ),
    Command(
        "devices",
        "devices",
        "list the NI devices (or say the driver is missing) and the simulated card",
    ),
    Command(
        "selftest",
        "selftest",
        "check the card, driver, rig channels, recorder and loopback wiring before a test day",
    ),
    Command("config", "config_cmd", "check a rig file, or show the configuration in force"),
    Command("calibrate", "calibrate", "calibrate the sensors (tare, two-point, datasheet)"),
    Command(
        "sim",
        "simulate",
        "run the model once and print its steady-state figures",
        runs_model=True,
    ),
    Command(
        "sweep",
        "simulate",
        "run the model over a grid of θD, damper configurations and speeds",
        runs_model=True,
    ),
    Command(
        "fit",
        "fit",
        "fit the model's parameters (unbalance radius, damper law, ...) to recordings",
        runs_model=True,
    ),
    Command(
        "paper",
        "paper",
        "reproduce the paper's studies with the model: a Markdown report with figures",
        runs_model=True,
    ),
)

COMMAND_MODULES: tuple[str, ...] = tuple(dict.fromkeys(c.module for c in COMMANDS))


def command_named(name: str) -> Command | None:
    return next((c for c in COMMANDS if c.name == name), None)


__all__ = ["COMMANDS", "COMMAND_MODULES", "Command", "command_named"]
