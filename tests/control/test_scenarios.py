import numpy as np
import pytest

from fabkit.control.ik import ArmKinematics
from fabkit.control.scenarios import LOCATIONS, Tracking, grasp_and_place_trials

ARM = ArmKinematics.uniform(6, 0.063, np.deg2rad(60), np.pi / 2)


@pytest.fixture(scope="module")
def result():
    return grasp_and_place_trials(ARM, 0.06, seed=1)


def test_twenty_five_trials_at_five_locations(result):
    assert len(result.trials) == 25
    assert {t.location for t in result.trials} == set(LOCATIONS)
    assert {t.diameter_m for t in result.trials} <= {0.02, 0.03, 0.035, 0.04, 0.05}


def test_successful_trials_visit_every_state_in_order(result):
    order = ["wait_settle", "plan_approach", "approach", "grasp", "move_to_bin", "release", "done"]
    for t in result.trials:
        if t.success:
            assert list(t.states) == order
            assert t.capture_error_m <= 0.03 and t.approach_time_s > 0 and t.return_time_s > 0
        else:
            assert t.states[-1] in ("grasp", "wait_settle")


def test_success_rate_is_high_but_friction_matters(result):
    assert result.successes >= 20  # thesis: 23 of 25
    clean = grasp_and_place_trials(ARM, 0.06, tracking=Tracking(dead_band_rad=1e-6), seed=1)
    sticky = grasp_and_place_trials(ARM, 0.06, tracking=Tracking(dead_band_rad=0.06), seed=1)
    assert clean.successes == 25
    assert sticky.successes < clean.successes


def test_seeded_and_reproducible(result):
    again = grasp_and_place_trials(ARM, 0.06, seed=1)
    assert [t.capture_error_m for t in again.trials] == [t.capture_error_m for t in result.trials]


def test_unreachable_location_fails_as_infeasible():
    r = grasp_and_place_trials(ARM, 0.06, locations=[(1.0, 1.0)], repeats=1, seed=0)
    assert not r.trials[0].success and r.trials[0].reason == "infeasible approach"
    assert list(r.trials[0].states) == ["wait_settle", "plan_approach", "wait_settle"]


def test_cli_grasp_trials_json():
    import json

    from click.testing import CliRunner

    from fabkit.cli.main import cli

    result = CliRunner().invoke(cli, ["arm", "grasp-trials", "--repeats", "1", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["trials"] == 5 and data["thesis"] == {"successes": 23, "trials": 25}
    # a reproduction of the rig: its measured 60 deg limit unless told otherwise
    assert data["model"]["q_limit_deg"] == pytest.approx(60.0)
    assert data["model"]["sources"]["q_limit_rad"].startswith("thesis 3.6.6")
    assert data["successes"] >= 3


def test_cli_q_limit_choices():
    import json

    from click.testing import CliRunner

    from fabkit.cli.main import cli

    runner = CliRunner()
    analysed = json.loads(runner.invoke(cli, ["arm", "show", "--json"]).output)["model"]
    default = json.loads(
        runner.invoke(cli, ["arm", "show", "--q-limit", "analysis", "--json"]).output
    )["model"]
    thesis = json.loads(
        runner.invoke(cli, ["arm", "show", "--q-limit", "thesis", "--json"]).output
    )["model"]
    assert default["q_limit_rad"] == analysed["q_limit_rad"]
    assert analysed["sources"]["q_limit_rad"].startswith("characterize(cylindrical)")
    assert thesis["q_limit_deg"] == pytest.approx(60.0)
    bad = runner.invoke(cli, ["arm", "show", "--q-limit", "steep"])
    assert bad.exit_code == 2 and "--q-limit" in bad.output
