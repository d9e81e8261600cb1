import csv
import io
import json
from pathlib import Path

import pytest

from rig.cli.main import main
from tests.cli_support import run_cli


def test_sim_json_has_the_contract_keys(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(
        capsys,
        "sim",
        "--rpm",
        "600",
        "--dampers",
        "1R2L",
        "--theta-d",
        "33",
        "--radius",
        "0.25",
        "--duration",
        "10",
        "--json",
    )
    assert code == 0
    figures = json.loads(out)
    for key in (
        "amplitude_x_mm",
        "amplitude_y_mm",
        "mean_x_mm",
        "mean_y_mm",
        "dissipated_energy_j",
        "orbit_repeatability",
        "max_piston_speed_m_s",
    ):
        assert isinstance(figures[key], float), key
    assert 4.0 < figures["amplitude_x_mm"] < 5.0
    assert figures["parameters"]["configuration"] == "1R2L"


def test_sim_readable_summary(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(capsys, "sim", "--duration", "3")
    assert code == 0
    assert "amplitude" in out and "mm" in out and "dissipated" in out


def test_every_parameter_can_be_set_and_a_file_too(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "rig.toml"
    path.write_text(
        "tub_mass_kg = 40.0\nconfiguration = '2R2L'\ntheta_d_deg = 30\n[damper_law]\nc2 = 50.0\n"
    )
    code, out, _ = run_cli(
        capsys,
        "sim",
        "--params",
        str(path),
        "--spring-k",
        "6000",
        "--c0",
        "-10",
        "--c1",
        "30",
        "--unbalance-mass",
        "0.5",
        "--theta-s",
        "12",
        "--mass",
        "41",
        "--duration",
        "2",
        "--json",
    )
    assert code == 0
    p = json.loads(out)["parameters"]
    assert p["tub_mass_kg"] == 41.0 and p["spring_stiffness_n_m"] == 6000.0
    assert p["damper_law"] == {"c0": -10.0, "c1": 30.0, "c2": 50.0, "fit_limit_m_s": None}
    assert p["unbalance_mass_kg"] == 0.5 and p["spring_angle_deg"] == 12.0
    assert p["configuration"] == "2R2L" and p["dampers"][0]["angle_deg"] == 30.0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["sim", "--dampers", "1X2L"], "'1X2L'"),
        (["sim", "--dampers", "0R0L"], "at least one damper"),
        (["sim", "--theta-d", "95"], "95.0°"),
        (["sim", "--theta-d", "0"], "θD"),
        (["sim", "--mass", "nan"], "argument --mass: nan: must be a finite number"),
        (["sim", "--radius", "-0.1"], "unbalance_radius_m = -0.1"),
        (["sim", "--duration", "-1"], "duration"),
        (["sweep", "--dampers", "1R1L,9X"], "9X"),
        (["sweep", "--theta-d", "10:5:1"], "'10:5:1': STOP must not be below START"),
        (["sim", "--rpm", "100000"], "100000: must be <= 5000 rpm"),
        (["sim", "--window", "20"], "no longer than the run"),
        (["sim", "--ramp", "-1"], "argument --ramp: -1: must be > 0 s"),
        (["sweep", "--theta-d", "10:45:0.001"], "at most 20,000"),
        (["sim", "--unbalance-mass", "50"], "less than the tub's mass"),
    ],
)
def test_bad_input_is_one_clear_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's own type errors
        code = int(exit_.code or 0)
    _, err = capsys.readouterr()
    assert code == 2
    assert message in err
    assert "Traceback" not in err


def test_negative_speed_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["sim", "--rpm", "-600"])
    assert exit_.value.code == 2
    assert "-600" in capsys.readouterr().err


def test_parameter_file_errors_name_the_key(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("tub_mas_kg = 3\n")
    code, _, err = run_cli(capsys, "sim", "--params", str(path))
    assert code == 2 and err.strip().endswith(
        f"parameter file {path}: tub_mas_kg: unknown key (did you mean 'tub_mass_kg'?); the "
        "file's top level takes configuration, damper_law, spring_angle_deg, "
        "spring_stiffness_n_m, stick_velocity_m_s, theta_d_deg, tub_mass_kg, unbalance_mass_kg, "
        "unbalance_radius_m"
    )
    code, _, err = run_cli(capsys, "sim", "--params", str(tmp_path / "none.toml"))
    assert code == 2 and "none.toml: no such parameter file" in err
    path.write_text("[[[")
    code, _, err = run_cli(capsys, "sim", "--params", str(path))
    assert code == 2 and "not valid TOML" in err


def test_sweep_csv_and_json(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out_file = tmp_path / "sweep.csv"
    code, _, _ = run_cli(
        capsys,
        "sweep",
        "--theta-d",
        "30:35:5",
        "--dampers",
        "1R1L,1R2L",
        "--rpm",
        "600",
        "--duration",
        "2",
        "--csv",
        str(out_file),
        "--no-progress",
    )
    assert code == 0
    rows = list(csv.DictReader(io.StringIO(out_file.read_text())))
    assert [(r["configuration"], float(r["theta_d_deg"])) for r in rows] == [
        ("1R1L", 30.0),
        ("1R1L", 35.0),
        ("1R2L", 30.0),
        ("1R2L", 35.0),
    ]
    code, out, _ = run_cli(
        capsys, "sweep", "--rpm", "600,800", "--duration", "2", "--json", "--no-progress"
    )
    assert code == 0 and [r["rpm"] for r in json.loads(out)] == [600.0, 800.0]


def test_figures_that_are_not_steady_say_so(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(capsys, "sim", "--ramp", "20", "--duration", "10")
    assert code == 0 and "note: the ramp ends at 20 s" in out and "300 rpm" in out
    code, out, _ = run_cli(capsys, "sim", "--duration", "3", "--json")
    assert code == 0 and any("transient" in n for n in json.loads(out)["notes"])
    code, out, _ = run_cli(capsys, "sim", "--json")
    assert json.loads(out)["notes"] == []


def test_the_sweep_table_names_each_column_with_its_unit_and_agrees_with_json(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, _ = run_cli(capsys, "sweep", "--duration", "3", "--no-progress")
    assert code == 0
    header, row = out.splitlines()
    assert " ".join(header.split()) == (
        "config θD (°) rpm x (mm) y (mm) dissipated (J) repeatability stable"
    )
    code, out, _ = run_cli(capsys, "sweep", "--duration", "3", "--no-progress", "--json")
    (figures,) = json.loads(out)
    # The same run, both ways: the table's energy is the JSON's whole-run dissipated_energy_j.
    assert row.split()[:7] == [
        "1R2L",
        "33.0",
        "600",
        f"{figures['amplitude_x_mm']:.3f}",
        f"{figures['amplitude_y_mm']:.3f}",
        f"{figures['dissipated_energy_j']:.1f}",
        f"{figures['orbit_repeatability']:.2e}",
    ]
    # 3 s of 1R2L at 600 rpm from rest: about 39 W once steady, so a little over 100 J in all.
    assert 100 < figures["dissipated_energy_j"] < 130
    assert "energy_per_rev_j" not in figures


@pytest.mark.parametrize(
    ("option", "default"),
    [
        ("--theta-d", "(default 33)"),
        ("--dampers", "(default 1R2L)"),
        ("--rpm", "(default 600)"),
        ("--duration", "(default 10)"),
        ("--workers", "(default: one per core)"),
        ("--csv", "default: a table on stdout"),
        ("--no-progress", "(default: shown)"),
        ("--radius", "(default 0.25)"),
    ],
)
def test_every_sweep_option_says_its_default(
    option: str, default: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    text = capsys.readouterr().out
    described = " ".join(text[text.index(f"  {option}") :].split("\n  --")[0].split())
    assert default in described


def test_the_help_explains_every_figure(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["sim", "--help"])
    text = capsys.readouterr().out
    for figure in ("amplitude x, y (mm)", "orbit repeatability", "stable", "dissipated (J)"):
        assert f"\n  {figure}" in text
    assert "over the whole run" in text
