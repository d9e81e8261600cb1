"""With dampers the rig has no load cell on, measured and model E_d cover the same dampers."""

from __future__ import annotations

from typing import Any

from tests.rig.session_helpers import config_with, sim_session


def _model_2r2l(data: dict[str, Any]) -> None:
    data["model"]["configuration"] = "2R2L"
    data["simulated"]["parameters"]["configuration"] = "2R2L"


def test_model_energy_covers_only_the_instrumented_dampers() -> None:
    config = config_with(_model_2r2l)
    assert config.uninstrumented_dampers == (3,)
    session, _, _ = sim_session(config, 14.0, None)
    summary = session.run().summary
    assert summary is not None
    # The simulated truth's dampers are 10 % stronger than the model's: over the same three
    # cells the model's E_d per revolution is a little below the measured one. Summing all four
    # modelled dampers instead would put it about a third above.
    ratio = summary.energy_per_rev_model_j / summary.energy_per_rev_measured_j
    assert 0.8 < ratio < 1.0
