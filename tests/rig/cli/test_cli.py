"""`hwm` itself: commands registered from one table, loaded only when they run, and the model
compiled with a word to the user the first time."""

from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

import rig.cli.model_compile
import sim
from rig.cli.commands import COMMAND_MODULES, COMMANDS
from rig.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[3]
HEAVY = ("numpy", "numba", "h5py", "scipy", "matplotlib")


def _modules_after(*argv: str) -> dict[str, bool]:
    """Which modules a fresh interpreter has loaded after `hwm ARGV` (its exit ignored)."""
    probe = (
        "import json, sys\n"
        "from rig.cli.main import main\n"
        "try:\n"
        f"    main({list(argv)!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        "loaded = set(sys.modules)\n"
        "commands = sorted(m for m in loaded if m.startswith('rig.cli.commands.'))\n"
        f"heavy = sorted(loaded & set({list(HEAVY)!r}))\n"
        "print(json.dumps({'heavy': heavy, 'commands': commands}))"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT
    )
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_every_command_is_registered_by_the_module_the_table_names() -> None:
    for module_name in COMMAND_MODULES:
        parser = argparse.ArgumentParser()
        subparsers = parser.add_subparsers()
        importlib.import_module(f"rig.cli.commands.{module_name}").register(subparsers)
        registered = set(subparsers.choices)
        assert registered == {c.name for c in COMMANDS if c.module == module_name}, module_name


def test_help_lists_every_command_with_its_summary_and_loads_no_command_module(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(["--help"])
    assert stopped.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for command in COMMANDS:
        assert f"{command.name} {command.summary}" in text
    assert _modules_after("--help") == {"heavy": [], "commands": []}
    assert _modules_after("--version") == {"heavy": [], "commands": []}


def test_a_commands_help_loads_only_its_own_module() -> None:
    assert _modules_after("info", "--help")["commands"] == ["rig.cli.commands.recording_files"]
    assert _modules_after("sweep", "--help")["commands"] == ["rig.cli.commands.simulate"]


def test_the_version_is_the_installed_packages(capsys: pytest.CaptureFixture[str]) -> None:
    from importlib.metadata import version

    with pytest.raises(SystemExit) as stopped:
        main(["--version"])
    assert stopped.value.code == 0
    assert capsys.readouterr().out == f"hwm-rig {version('hwm-rig')}\n"


def test_an_unknown_command_is_refused_with_the_list_of_commands(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(["acquier"])
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'acquier'" in err
    assert all(repr(c.name) in err for c in COMMANDS)


def test_the_full_parser_has_every_command_with_its_own_options() -> None:
    parser = build_parser()
    args = parser.parse_args(["sweep", "--rpm", "600,800", "--no-progress"])
    assert args.rpm == [600.0, 800.0] and args.handler is not None
    with pytest.raises(ValueError, match="no command 'nope'"):
        build_parser("nope")


def test_a_model_command_says_it_compiles_the_model_first_only_when_it_must(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    compiled: list[bool] = []
    monkeypatch.setattr(sim, "kernel_is_compiled", lambda: bool(compiled))
    monkeypatch.setattr(sim, "compile_kernel", lambda: compiled.append(True))
    monkeypatch.setattr(sim, "KERNEL_CACHE_DIR", Path("/somewhere/numba"))
    assert rig.cli.model_compile.compile_model_first() is True
    err = capsys.readouterr().err.splitlines()
    assert err[0] == (
        "hwm: compiling the model for its first run (20-60 s, once: it is kept in "
        "/somewhere/numba) ..."
    )
    assert err[1].startswith("hwm: model compiled in ") and err[1].endswith(" s")
    assert compiled == [True]
    # Compiled (or cached): not a word.
    assert rig.cli.model_compile.compile_model_first() is False
    assert capsys.readouterr().err == ""


def test_with_nowhere_to_cache_the_notice_says_it_compiles_every_run(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sim, "kernel_is_compiled", lambda: False)
    monkeypatch.setattr(sim, "compile_kernel", lambda: None)
    monkeypatch.setattr(sim, "KERNEL_CACHE_DIR", None)
    rig.cli.model_compile.compile_model_first()
    assert "on every run: no folder for the compiled copy can be written" in capsys.readouterr().err


def test_only_commands_that_run_the_model_compile_it(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[str] = []
    monkeypatch.setattr("rig.cli.main.compile_model_first", lambda: calls.append("compile"))
    with pytest.raises(SystemExit):
        main(["config", "show", "--no-such-option"])
    assert main(["config", "check", str(ROOT / "rig" / "data" / "default_rig.toml")]) == 0
    assert calls == []
    assert {c.name for c in COMMANDS if c.runs_model} == {
        "acquire",
        "replay",
        "sim",
        "sweep",
        "fit",
        "campaign",  # its runs run the model beside them
        "catalog",  # it replays a recording it has not indexed yet
        "paper",
    }
