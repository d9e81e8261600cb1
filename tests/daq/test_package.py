"""`import daq` for the NI card, and `import recordings` to read a file, load neither the
simulated card nor the model (numba), nor the TDMS reader for an HDF5 file, yet every name of
the packages is there on first use."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import daq
import recordings

ROOT = Path(__file__).resolve().parents[2]
SIMULATION = (
    "numba",
    "sim",
    "daq.simulated.card",
    "daq.simulated.virtual_rig",
    "recordings.replay",
)
TDMS = ("nptdms", "recordings.tdms")


def _loaded_after(code: str, watched: tuple[str, ...] = SIMULATION) -> list[str]:
    """Which of ``watched`` a fresh interpreter has loaded after running ``code``."""
    report = f"print(json.dumps(sorted(set({watched!r}) & set(sys.modules))))"
    probe = f"import json, sys\n{code}\n{report}"
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT
    )
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_the_ni_path_loads_no_simulated_card_and_no_model() -> None:
    code = (
        "import daq, daq.ni_card\n"
        "from daq import AcquisitionConfig, Block, USB_6251, list_devices, open_card, validate\n"
        "from daq.ni_card import NidaqmxCard\n"
        "list_devices()"
    )
    assert _loaded_after(code) == []


def test_reading_a_recording_loads_no_simulated_card_no_model_and_no_tdms_reader() -> None:
    code = "import recordings\nrecordings.Recording, recordings.open_recording"
    assert _loaded_after(code, SIMULATION + TDMS) == []
    assert _loaded_after("import recordings\nrecordings.open_tdms", TDMS) == list(TDMS)


def test_the_simulated_card_loads_on_first_use_and_numba_with_its_first_run() -> None:
    assert _loaded_after("import daq\ndaq.SimulatedCard") == [
        "daq.simulated.card",
        "daq.simulated.virtual_rig",
        "sim",
    ]


def test_every_name_the_packages_export_is_there() -> None:
    for package in (daq, recordings):
        for name in package.__all__:
            assert getattr(package, name) is not None, f"{package.__name__}.{name}"
    assert daq.SimulatedCard.__module__ == "daq.simulated.card"
    assert daq.DEFAULT_WIRING is daq.simulated.virtual_rig.DEFAULT_WIRING  # type: ignore[attr-defined]
