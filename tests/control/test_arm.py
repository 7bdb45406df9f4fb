import json

import numpy as np
import pytest
from click.testing import CliRunner

from fabkit.actuators.assembly import ArmParams, build_arm
from fabkit.cli.main import cli
from fabkit.control.arm import arm_model


@pytest.fixture(scope="module")
def models():
    return {
        seg: arm_model(build_arm(ArmParams(segment=seg, end_effector="none"), segments=24))
        for seg in ("cylindrical", "ribbed", "pleated")
    }


def test_model_values_come_from_design_and_analysis(models):
    for _seg, m in models.items():
        assert len(m.lengths_m) == 6
        assert m.q_limit_rad > 0 and m.half_width_m > 0 and m.bulge_at_limit_m > 0
        assert "characterize" in m.sources["q_limit_rad"]
        kin = m.kinematics()
        assert kin.q_max[0] == pytest.approx(m.q_limit_rad)
    # the pleated segments bend furthest (thesis 3.2.2.3, advantage 1); the ribbed one reaches
    # the analysis' half-turn stop (pi) too, so the first comparison can only be a tie
    assert models["pleated"].q_limit_rad >= models["ribbed"].q_limit_rad
    assert models["pleated"].q_limit_rad > models["cylindrical"].q_limit_rad


def test_limit_override_keeps_the_bulge_at_full_actuation(models):
    m = models["cylindrical"].with_limit(np.deg2rad(60), "test")
    assert m.sources["q_limit_rad"] == "test"
    assert m.bulge_gain_m_per_rad * m.q_limit_rad == pytest.approx(m.bulge_at_limit_m)


def test_cli_arm_show_and_grasp(tmp_path):
    runner = CliRunner()
    shown = runner.invoke(cli, ["arm", "show", "--json"])
    assert shown.exit_code == 0, shown.output
    data = json.loads(shown.output)
    assert data["arm"]["segments"] == 6 and data["model"]["q_limit_rad"] > 0
    grasp = runner.invoke(
        cli,
        [
            "arm",
            "grasp",
            "--object",
            "15cm,25cm,2cm",
            "--q-limit",
            "60deg",
            "--plot",
            str(tmp_path / "g.png"),
            "--json",
        ],
    )
    assert grasp.exit_code == 0, grasp.output
    result = json.loads(grasp.output)
    assert result["feasible"] and len(result["approach_configurations"]) > 2
    assert (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"
    bad = runner.invoke(cli, ["arm", "grasp", "--object", "1,2"])
    assert bad.exit_code == 2 and "X,Y,R" in bad.output
    bad = runner.invoke(cli, ["arm", "grasp", "--object", "15cm,25cm,-2cm"])
    assert bad.exit_code == 2 and "the radius R must be > 0, not '-2cm'" in bad.output


def test_cli_arm_plan_reports_table_7_1_columns(tmp_path):
    from pathlib import Path

    maze = Path(__file__).resolve().parents[2] / "examples" / "maze.json"
    result = CliRunner().invoke(
        cli,
        [
            "arm",
            "plan",
            "--env",
            str(maze),
            "--goal",
            "1",
            "--plot",
            str(tmp_path / "p.png"),
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["model"]["sources"]["q_limit_rad"].startswith("environment file")
    goal = data["goals"][0]
    assert len(goal["waypoints"]) == 12
    for wp in goal["waypoints"]:
        assert {"solve_time_s", "position_error_m", "rotation_error_rad", "contacts"} <= set(wp)
    assert goal["summary"]["final_position_error_m"] < 1e-4
    assert (tmp_path / "p.png").is_file()


def test_cli_arm_plan_counts_goals_from_one_and_refuses_what_is_not_there(tmp_path):
    from pathlib import Path

    maze = Path(__file__).resolve().parents[2] / "examples" / "maze.json"
    n = len(json.loads(maze.read_text())["goals"])
    result = CliRunner().invoke(cli, ["arm", "plan", "--env", str(maze), "--goal", str(n + 1)])
    assert result.exit_code == 2 and f"has goals 1 to {n}" in result.output
    empty = tmp_path / "empty.json"
    data = json.loads(maze.read_text())
    data["goals"] = []
    empty.write_text(json.dumps(data))
    result = CliRunner().invoke(cli, ["arm", "plan", "--env", str(empty), "--goal", "1"])
    assert result.exit_code == 2 and "has no goals to plan" in result.output


def test_cli_arm_plan_animates_to_a_readable_gif_and_refuses_other_names(tmp_path):
    import stat
    from pathlib import Path

    maze = Path(__file__).resolve().parents[2] / "examples" / "maze.json"
    gif = tmp_path / "plan.gif"
    args = ["arm", "plan", "--env", str(maze), "--goal", "1", "--animate"]
    result = CliRunner().invoke(cli, [*args, str(gif)])
    assert result.exit_code == 0, result.output
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    assert stat.S_IMODE(gif.stat().st_mode) == 0o644  # as every other file fabkit writes
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.gif"]  # no temp file left
    png = tmp_path / "plan.png"
    again = CliRunner().invoke(cli, [*args, str(gif), "--plot", str(png)])
    assert again.exit_code != 0 and "--force" in again.output
    assert not png.exists()  # refused before any work: no new PNG beside the old GIF
    mp4 = tmp_path / "plan.mp4"
    wrong = CliRunner().invoke(cli, [*args, str(mp4)])
    assert wrong.exit_code == 2 and "--animate" in wrong.output and "*.gif" in wrong.output
    assert not mp4.exists()
