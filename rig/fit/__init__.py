"""Model identification from recordings: `hwm fit` (docs/fit.md).

``load_recording`` reads what a fit may know of a recording (``FitRecording``: the samples, the
measured speed and the nominal model, never the simulated card's true parameters); ``fit`` adjusts
the chosen parameters by least squares, with a bootstrap uncertainty (rig/fit/uncertainty.py);
``fitted_rig_text`` writes the result as a rig file;
``table2`` fits the radius on one of the paper's speeds and predicts the other.
"""

from rig.fit.data import FitChannel, FitInputError, FitRecording, load_recording, nominal_rig_text
from rig.fit.parameters import (
    DEFAULT_PARAMETERS,
    PARAMETER_NAMES,
    FitParameterError,
    apply_values,
    parse_parameter_list,
)
from rig.fit.revolutions import SegmentRules
from rig.fit.rigfile import base_rig_config, fitted_rig_text
from rig.fit.solver import FitOptions, FitResult, FittedParameter, HoldPrediction, fit

__all__ = [
    "DEFAULT_PARAMETERS",
    "PARAMETER_NAMES",
    "FitChannel",
    "FitInputError",
    "FitOptions",
    "FitParameterError",
    "FitRecording",
    "FitResult",
    "FittedParameter",
    "HoldPrediction",
    "SegmentRules",
    "apply_values",
    "base_rig_config",
    "fit",
    "fitted_rig_text",
    "load_recording",
    "nominal_rig_text",
    "parse_parameter_list",
]
