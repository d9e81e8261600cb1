"""Campaign plans: what a plan means, and each broken plan refused in one line before any run."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.campaign.configure import check_plan, run_rig
from rig.campaign.plan import PlanError, parse_plan
from rig.config import load_config
from tests.cli_support import run_cli
from tests.rig.campaign.support import campaign_args, write_plan

HEAD = '[campaign]\nname = "study"\n'


def _plan(body: str) -> str:
    return HEAD + body


def test_runs_then_the_grid_in_order_with_names_for_the_grid() -> None:
    plan = parse_plan(
        _plan(
            '[[run]]\nname = "baseline"\ndampers = "1r2l"\nrpm = 600\nseconds = 20\n'
            '[grid]\ndampers = ["2R4L", "3R3L"]\ntheta_d_deg = [33.0, 40.0]\nrpm = [600, 800]\n'
            "seconds = 20\n"
        )
    )
    assert [r.name for r in plan.runs] == [
        "baseline",
        "2R4L-33deg-600rpm",
        "2R4L-33deg-800rpm",
        "2R4L-40deg-600rpm",
        "2R4L-40deg-800rpm",
        "3R3L-33deg-600rpm",
        "3R3L-33deg-800rpm",
        "3R3L-40deg-600rpm",
        "3R3L-40deg-800rpm",
    ]
    assert plan.runs[0].dampers == "1R2L" and plan.runs[0].theta_d_deg is None
    assert [r.index for r in plan.runs] == list(range(9))


def test_a_list_of_speeds_is_held_in_turn_each_for_its_seconds() -> None:
    run = parse_plan(_plan('[[run]]\nname = "a"\nrpm = [300, 600]\nseconds = 10\n')).runs[0]
    assert run.holds_rpm == (300.0, 600.0)
    profile = run.profile
    # Each speed is held from the end of its ramp to the end of its 10 s, then back to rest.
    assert profile.rpm_at(9.9) == pytest.approx(300.0)
    assert profile.rpm_at(19.9) == pytest.approx(600.0)
    assert profile.rpm[-1] == 0.0 and run.seconds == profile.duration_s > 20.0


def test_a_profile_file_is_read_beside_the_plan(tmp_path: Path) -> None:
    (tmp_path / "spin.csv").write_text("time_s,rpm\n0,0\n5,500\n12,500\n15,0\n", encoding="utf-8")
    plan_file = write_plan(tmp_path, _plan('[[run]]\nname = "a"\nprofile = "spin.csv"\n'))
    from rig.campaign import load_plan

    run = load_plan(plan_file).runs[0]
    assert run.seconds == 15.0 and run.profile.max_rpm == 500.0


def test_the_damper_cells_follow_the_dampers_they_are_on() -> None:
    base = load_config()  # 1R2L: damper_r1 on R1, damper_l1 on L1, damper_l2 on L2
    plan = parse_plan(
        _plan(
            '[[run]]\nname = "a"\ndampers = "3R3L"\nrpm = 600\nseconds = 8\n'
            '[[run]]\nname = "b"\ndampers = "1R1L"\nrpm = 600\nseconds = 8\n'
            '[[run]]\nname = "c"\ndampers = "2R2L"\ninstrumented = "1R1L"\nrpm = 600\n'
            "seconds = 8\n"
        )
    )
    a, b, c = (run_rig(base, run) for run in plan.runs)
    index = {ch.name: ch.damper for ch in a.config.channels if ch.damper is not None}
    assert index == {"damper_r1": 0, "damper_l1": 3, "damper_l2": 4}
    assert [ch.name for ch in b.config.channels if ch.sensor == "damper_cell"] == [
        "damper_r1",
        "damper_l1",
    ]
    assert [x.channel for x in b.cells_left_out] == ["damper_l2"]
    assert [x.label for x in c.cells] == ["R1", "L1"]
    assert b.config.simulated.true_parameters.configuration == "1R1L"


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('[[run]]\nname = "a"\nrmp = 600\n', "run[0].rmp: unknown key (did you mean 'rpm'?)"),
        ("[[run]]\nrpm = 600\nseconds = 8\n", "run[0].name"),
        ('[[run]]\nname = "a"\nrpm = 600\n', "run[0].seconds: missing"),
        (
            '[[run]]\nname = "a"\nrpm = 600\nprofile = "x.csv"\nseconds = 8\n',
            "run[0]: give rpm (one speed or a list) or profile (a file), not both",
        ),
        ('[[run]]\nname = "a"\nrpm = 6000\nseconds = 8\n', "run[0].rpm = 6000"),
        ('[[run]]\nname = "a"\ndampers = "1X"\nrpm = 600\nseconds = 8\n', "run[0].dampers = '1X'"),
        ('[[run]]\nname = "a/b"\nrpm = 600\nseconds = 8\n', "run[0].name = 'a/b': must be"),
        (
            '[[run]]\nname = "A"\nrpm = 600\nseconds = 8\n[[run]]\nname = "a"\nrpm = 600\n'
            "seconds = 8\n",
            "run[1].name = 'a': run[0] has this name already",
        ),
        ('[[run]]\nname = "catalog"\nrpm = 600\nseconds = 8\n', "keeps this name for itself"),
        ('[[run]]\nname = "a"\nrpm = [600]\nseconds = 3\n', "run[0].seconds = 3.0: too short"),
        ("", "the plan has no run"),
        (
            '[[run]]\nname = "a"\ntheta_d_deg = 95\nrpm = 600\nseconds = 8\n',
            "run[0].theta_d_deg = 95",
        ),
    ],
)
def test_a_broken_plan_names_its_key(body: str, message: str) -> None:
    with pytest.raises(PlanError) as error:
        parse_plan(_plan(body), "plan.toml")
    assert str(error.value).startswith("plan.toml: ")
    assert message in str(error.value)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (
            '[[run]]\nname = "fast"\nrpm = 1200\nseconds = 8\n',
            "run[0] 'fast': profile: its top speed 1200 rpm needs 12 V, over "
            "speed_setpoint.max_volts = 10 V",
        ),
        (
            '[[run]]\nname = "a"\ndampers = "2R2L"\ninstrumented = "2R2L"\nrpm = 600\n'
            "seconds = 8\n",
            "run[0].instrumented = '2R2L': more instrumented dampers than damper channels: the "
            "rig file has 1 damper cell on the right (damper_r1)",
        ),
        (
            '[[run]]\nname = "a"\ndampers = "1R1L"\ninstrumented = "1R2L"\nrpm = 600\n'
            "seconds = 8\n",
            "run[0].instrumented = '1R2L': the run fits 1 damper on the left (1R1L)",
        ),
    ],
)
def test_what_the_rig_file_cannot_do_is_refused_before_the_first_run(
    body: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ok = '[[run]]\nname = "first"\nrpm = 600\nseconds = 8\n'
    with pytest.raises(PlanError) as error:
        check_plan(parse_plan(_plan(ok + body.replace("run[0]", "run[1]"))), load_config())
    assert message.replace("run[0]", "run[1]") in str(error.value)
    # Through the command: one line, exit 2, and not even the folder is made.
    plan = write_plan(tmp_path, _plan(ok + body))
    code, _, err = run_cli(capsys, *campaign_args(plan, tmp_path / "out", tmp_path / "cal"))
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("hwm campaign: error: ")
    assert not (tmp_path / "out").exists()


def test_a_missing_plan_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(
        capsys, *campaign_args(tmp_path / "nope.toml", tmp_path / "out", tmp_path / "cal")
    )
    assert code == 2
    assert "nope.toml" in err and len(err.strip().splitlines()) == 1


def test_campaign_check_lists_the_runs_and_runs_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = write_plan(
        tmp_path, _plan('[[run]]\nname = "a"\ndampers = "2R4L"\nrpm = 600\nseconds = 8\n')
    )
    code, out, _ = run_cli(capsys, "campaign", "check", str(plan))
    assert code == 0
    assert "1 run, the plan is valid" in out and "fit 2 right and 4 left dampers" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.toml"]


def test_the_papers_study_in_examples_is_a_valid_plan() -> None:
    from rig.campaign import load_plan

    plan = load_plan(Path(__file__).resolve().parents[3] / "examples/campaigns/damper-study.toml")
    rigs = check_plan(plan, load_config())
    assert [r.configuration for r in rigs[:6]] == ["1R2L", "1R1L", "2R2L", "3R3L", "2R4L", "2R5L"]
    assert sorted({r.theta_d_deg for r in rigs}) == [10.0, 20.0, 30.0, 33.0, 35.0, 40.0, 45.0]
