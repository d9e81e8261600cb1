"""The rig file: TOML → one frozen ``RigConfig``, validated key by key.

Every error is a ``ConfigError`` whose message starts with the TOML key path
(``channels.lvdt_x.range_v``), gives the value found and says what is allowed, so a user can fix
the file without reading this code. Unknown keys are errors too: a misspelt key that is silently
ignored is a setting the operator believes in and the rig does not have.

Where things are: ``objects`` (what the program sees), ``schema/`` (one pydantic model per
section: a new rig-file key goes there, and into ``objects`` and ``writer`` if the program uses
it), ``loader`` (the rules that join several keys, model parameter files), ``writer``
(``hwm config show``); beside the rig file, the files it names and the checks it allows:
``file_schema`` (the base every file's pydantic model builds on, and how its errors read),
``textfiles`` (reading a text or TOML file as one clear error), ``profiles`` (spin profiles,
in the rig file or their own file), ``model_params`` (model parameter options and files),
``input_ranges`` (whether each input's range suits its sensor).

It may import ``rig.user_input``, ``rig.output_files``, ``daq/`` and ``sim/``; nothing else of
``rig/``: every package above reads its configuration from here.

The bundled ``rig/data/default_rig.toml`` describes the paper's rig (1R2L, θD = 33°) on the
simulated or a real USB-6251; ``hwm config show`` prints the resolved configuration in the same
format, so its output is itself a valid rig file.
"""

from daq import MAX_BLOCK_SIZE, READS_PER_SECOND
from rig.config.loader import (
    default_config_path,
    load_config,
    load_model_file,
    model_parameters,
    parse_config,
    simulated_rig,
)
from rig.config.objects import (
    CALIBRATION_DIR_ENV,
    DERIVED_QUANTITIES,
    MAX_TARE_SECONDS,
    RECORDING_MODES,
    SENSOR_KINDS,
    SENSOR_UNITS,
    AlarmConfig,
    ChannelConfig,
    ConfigError,
    DriveRamp,
    RigConfig,
    SensorKind,
    SessionSettings,
    SimulatedRig,
    default_calibration_dir,
)
from rig.config.writer import as_dict, to_toml

__all__ = [
    "CALIBRATION_DIR_ENV",
    "DERIVED_QUANTITIES",
    "MAX_BLOCK_SIZE",
    "MAX_TARE_SECONDS",
    "READS_PER_SECOND",
    "RECORDING_MODES",
    "SENSOR_KINDS",
    "SENSOR_UNITS",
    "AlarmConfig",
    "ChannelConfig",
    "ConfigError",
    "DriveRamp",
    "RigConfig",
    "SensorKind",
    "SessionSettings",
    "SimulatedRig",
    "as_dict",
    "default_calibration_dir",
    "default_config_path",
    "load_config",
    "load_model_file",
    "model_parameters",
    "parse_config",
    "simulated_rig",
    "to_toml",
]
