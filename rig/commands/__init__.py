"""The `hwm` sub-commands, one module each; every module exposes ``register(subparsers)``."""

# Each entry is a module of this package with a `register(subparsers)` function. The order is the
# order of `hwm --help`.
COMMAND_MODULES: tuple[str, ...] = (
    "acquire",
    "replay",
    "recording_files",
    "devices",
    "config_cmd",
    "calibrate",
    "simulate",
    "paper",
)
